r"""The measured boundary of the local state head: ω_TD, τ_m and dω_TD/dt from noisy samples.

The head imposes ω(t, 0) = ω_TD and τ(t, 0) = τ_m − J_TD·dω_TD/dt exactly (``local.py``). With
J_TD = 2900 kg m² a central difference of a noisy 20-Hz ω_TD is a noisy torque at every depth the
lift reaches: white noise of 10 % of the speed's std gave a surface torque 43 % off on
validation wells (docs/state_head.md). ``"adaptive"`` smoothing picks, per well, a
Savitzky–Golay filter (the least-squares polynomial over a sliding window, its value and slope;
Savitzky & Golay 1964) by the noise it measures in that well's ω_TD:

    σ̂ = median |ω[i+1] − 2ω[i] + ω[i−1]| / (0.6745 · √6)

the noise std of white noise from its second differences (a smooth signal's second differences
at 20 Hz are far smaller: 0.03 % of the speed's std on clean validation wells, against
0.5–10 % under 0.5–10 % noise). The table below maps σ̂ (as a fraction of the training wells'
ω_TD std, the normaliser's) to the filter with the smallest surface-torque error on 100
validation wells at each noise level (``python experiments/boundary_smoothing.py``). A clean
record gets the cubic 5-point filter (0.68 % against the central difference's 0.80 %); the
wider filters trade the sharp torque steps of stick-slip for noise.
``"central"`` is the central difference of the raw samples (the estimators saved before this
existed).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import torch
from torch import Tensor

SMOOTHING = ("central", "adaptive")

# (upper bound of σ̂ / ω_TD std, polynomial order, window in samples); the bounds are the
# geometric midpoints between the validation noise levels 0, 0.5, 1, 2, 5, 10 % each row won at
ADAPTIVE_FILTERS = (
    (0.0022, 3, 5),
    (0.007, 2, 5),
    (0.014, 2, 7),
    (0.032, 2, 11),
    (0.07, 2, 21),
    (math.inf, 2, 33),
)
_MAD_TO_STD = 0.6745 * math.sqrt(6.0)  # second differences of white noise: variance 6σ²


def noise_level(x: Tensor) -> Tensor:
    """(batch,) robust estimate of the white-noise std of each row of x (batch, time)."""
    d2 = x[:, 2:] - 2 * x[:, 1:-1] + x[:, :-2]
    return d2.abs().median(dim=1).values / _MAD_TO_STD


@lru_cache(maxsize=64)
def _weights(n: int, order: int, window: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Savitzky–Golay weights on n samples (unit spacing): the centred kernel (2, window) for
    (value, slope), and the rows of the first and last window//2 samples (2, h, window), fitted
    on the first / last `window` samples (no padding)."""
    window = min(window, n if n % 2 else n - 1)
    order = min(order, window - 1)
    h = window // 2

    def rows(at: np.ndarray) -> np.ndarray:  # (2, len(at), window) at offsets from the window
        out = np.empty((2, at.size, window))
        for i, a in enumerate(at):
            basis = np.vander(np.arange(window) - a, order + 1, increasing=True)
            pinv = np.linalg.pinv(basis)  # row 0: value at a, row 1: slope at a
            out[0, i], out[1, i] = pinv[0], pinv[1]
        return out

    centre = rows(np.array([float(h)]))[:, 0]
    return centre, rows(np.arange(h, dtype=float)), rows(np.arange(window - h, window, dtype=float))


def savgol(x: Tensor, order: int, window: int) -> tuple[Tensor, Tensor]:
    """(value, slope per sample) of each row of x (batch, n) by a Savitzky–Golay filter."""
    n = x.shape[1]
    centre, lo, hi = (
        torch.as_tensor(w, dtype=x.dtype, device=x.device) for w in _weights(n, order, window)
    )
    width = centre.shape[1]
    mid = torch.nn.functional.conv1d(x[:, None, :], centre[:, None, :])  # (batch, 2, n − w + 1)
    first = torch.einsum("bw,khw->bkh", x[:, :width], lo)
    last = torch.einsum("bw,khw->bkh", x[:, n - width :], hi)
    both = torch.cat([first, mid, last], dim=2)
    return both[:, 0], both[:, 1]


def boundary_signals(
    omega_td: Tensor, tau_m: Tensor, dt: float, smoothing: str, omega_std: float
) -> tuple[Tensor, Tensor, Tensor]:
    """(ω_TD, τ_m, dω_TD/dt), each (batch, n), as the lift uses them.

    Args:
        omega_td, tau_m: (batch, n) physical samples [rad/s], [N m], spacing dt [s].
        smoothing: "central" (raw samples, central differences) or "adaptive" (above).
        omega_std: the training wells' ω_TD std [rad/s] (the scale of the noise table).
    """
    if smoothing == "central":
        return omega_td, tau_m, torch.gradient(omega_td, spacing=dt, dim=1)[0]
    if smoothing != "adaptive":
        raise ValueError(f"smoothing must be one of {', '.join(SMOOTHING)}, got {smoothing!r}")
    bounds = torch.tensor([b for b, _, _ in ADAPTIVE_FILTERS[:-1]], dtype=omega_td.dtype)
    pick = torch.bucketize(noise_level(omega_td) / omega_std, bounds.to(omega_td.device))
    out_w, out_tau, out_dw = (torch.empty_like(omega_td) for _ in range(3))
    for k, (_, order, window) in enumerate(ADAPTIVE_FILTERS):
        rows = (pick == k).nonzero().flatten()
        if rows.numel() == 0:
            continue
        w, dw = savgol(omega_td[rows], order, window)
        tau, _ = savgol(tau_m[rows], order, window)
        out_w[rows], out_tau[rows], out_dw[rows] = w, tau, dw / dt
    return out_w, out_tau, out_dw


def measured_boundary(
    omega_td: Tensor,
    tau_m: Tensor,
    dt: float,
    smoothing: str,
    omega_std: float,
    top_inertia: float,
) -> tuple[Tensor, Tensor]:
    """(ω(t, 0), τ(t, 0)), each (batch, n): the measured speed and what the top drive transmits,
    τ_m − J_TD·dω_TD/dt (its equation of motion), read as `boundary_signals` reads them.

    The one place that forms the surface torque: the local head's lift, the networks' extra
    input channel and the sideways march all take it from here. top_inertia: J_TD [kg m²].
    """
    omega, tau, d_omega = boundary_signals(omega_td, tau_m, dt, smoothing, omega_std)
    return omega, tau - top_inertia * d_omega
