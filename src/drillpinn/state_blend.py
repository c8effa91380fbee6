r"""The exported field: the state network's and the sideways march's, weighted by depth (issue 13).

Two estimates of the same field read the same surface record: the dual PINN's state network
(learned) and the sideways march (``physics/sideways.py``: d'Alembert from the measured
surface, the steady torque profile with the dual PINN's μk; no training). Their errors are
nearly uncorrelated (pointwise correlation of the τ errors 0.11 on validation wells), so a
weighted mean beats either (the ensemble argument). Per channel,

    f(t, x) = (1 − w(x̂)) · f_net(t, x) + w(x̂) · f_march(t, x),

with w(x̂) = c₀(1 − x̂) + c₁x̂ for ω and (1 − x̂)·[c₀(1 − x̂) + c₁x̂] for τ (`basis`), each in
[0, 1] at every depth, fitted by least squares on the validation wells when the estimator is
exported (`train.state_blend: sideways`; ``pipeline/train.py``). The march is exact where its
domain of dependence is short (near the surface) and misses the time-varying part of the
friction lower down, where a string sticks; the network learns that part but not the wave
fronts' detail, hence a weight that falls with depth (docs/state_blend.md).

What a blend keeps and gives up:
- the surface: both fields equal the measured boundary there (ω_TD and τ_m − J_TD·dω_TD/dt,
  read through the same filter), so any blend does too;
- the bit: the network's τ(t, L) = 0 exactly and the march's is not (its error at the bit);
  τ's weight vanishes at x̂ = 1, so the blend keeps τ(t, L) = 0 exactly;
- the PDE: the torsional model is linear in (ω, τ) except for friction, so a convex
  combination of two fields that nearly satisfy it nearly satisfies it too.

The string the march is built on is the simulated one of the training data
(`StringParams.for_variant(variant)` with its `n_cells`), the same string the lift's constants
(J_TD, wave speeds) come from.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drillpinn.sim.well import WellProfile

if TYPE_CHECKING:
    from drillpinn.physics.profile import StringProfile
    from drillpinn.sim.params import StringParams

CHANNELS = ("omega", "tau")
MU_K_FLOOR = 1e-3  # the march's steady friction needs μk > 0 (as `intervals.MU_FLOOR`)
# depths per section of the march's source integral: the evaluate stage's `sideways` row takes
# 129; 33 stays within 0.1 % of the surface torque in steady rotation
# (tests/physics/test_sideways.py) and saves about a third of the march's time
N_INTEGRATION = 33


def basis(channel: str, x_hat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two functions (φ₀, φ₁) of x̂ whose combination w = c₀φ₀ + c₁φ₁ is `channel`'s weight.

    ω: linear from the surface to the bit, (1 − x̂, x̂) (the bit's speed is free). τ: the same
    times the distance to the bit, ((1 − x̂)², x̂(1 − x̂)), so w(1) = 0 and the blend keeps the
    network's τ(t, L) = 0 exactly (Sukumar & Srivastava 2022's construction, here on the
    weight). In both, c₀ = w(0) is the march's weight at the surface.
    """
    x = np.asarray(x_hat, dtype=np.float64)
    if channel == "omega":
        return 1 - x, x
    if channel == "tau":
        return (1 - x) ** 2, x * (1 - x)
    raise ValueError(f"channel must be one of {CHANNELS}, got {channel!r}")


_CHECK = np.linspace(0.0, 1.0, 201)  # depths on which a weight is checked to lie in [0, 1]


def _weights_ok(channel: str, c: np.ndarray) -> np.ndarray:
    """Whether each coefficient pair (..., 2) gives a weight in [0, 1] at every depth."""
    f0, f1 = basis(channel, _CHECK)
    w = c[..., :1] * f0 + c[..., 1:] * f1
    return np.all((w >= -1e-12) & (w <= 1 + 1e-12), axis=-1) & np.all(np.isfinite(c), axis=-1)


@dataclass(frozen=True)
class StateBlend:
    """The march's weight in the exported field, per channel w(x̂) = c₀φ₀(x̂) + c₁φ₁(x̂) (`basis`).

    Attributes:
        omega, tau: (c₀, c₁) of each channel; c₀ = w(0). Every weight lies in [0, 1].
        variant: the simulator variant of the string the march is built on ("reference" |
            "corrected"); n_cells: its grid (the friction profile's nodes).
        n_wells: the validation wells the weights were fitted on (a record).
    """

    omega: tuple[float, float]
    tau: tuple[float, float]
    variant: str = "reference"
    n_cells: int = 1000
    n_wells: int = 0

    def __post_init__(self) -> None:
        for name in CHANNELS:
            value = tuple(float(v) for v in getattr(self, name))
            if len(value) != 2 or not _weights_ok(name, np.array(value)):
                raise ValueError(
                    f"StateBlend.{name} must be 2 coefficients whose weight lies in [0, 1] at "
                    f"every depth, got {value!r}"
                )
            object.__setattr__(self, name, value)

    def weight(self, channel: str, x_hat: np.ndarray) -> np.ndarray:
        """w(x̂) of `channel` at normalised depths x_hat (any shape)."""
        c0, c1 = getattr(self, channel)
        f0, f1 = basis(channel, x_hat)
        return c0 * f0 + c1 * f1

    def apply(
        self,
        net: tuple[np.ndarray, np.ndarray],
        march: tuple[np.ndarray, np.ndarray],
        x_hat: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(ω, τ) (well, time, depth) blended from the network's and the march's (each a
        (ω, τ) pair of that shape); x_hat: (depth,) or (well, depth) normalised depths."""
        xh = np.asarray(x_hat, dtype=np.float64)
        xh = xh[None, None, :] if xh.ndim == 1 else xh[:, None, :]
        return tuple(  # type: ignore[return-value]
            a + self.weight(c, xh) * (b - a) for c, a, b in zip(CHANNELS, net, march, strict=True)
        )

    def string_params(self) -> StringParams:
        from drillpinn.sim.params import NumericsParams, StringParams

        return StringParams.for_variant(self.variant, numerics=NumericsParams(n_cells=self.n_cells))

    def to_dict(self) -> dict[str, Any]:
        return {
            "omega": list(self.omega),
            "tau": list(self.tau),
            "variant": self.variant,
            "n_cells": self.n_cells,
            "n_wells": self.n_wells,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> StateBlend:
        return cls(
            omega=tuple(d["omega"]),
            tau=tuple(d["tau"]),
            variant=str(d["variant"]),
            n_cells=int(d["n_cells"]),
            n_wells=int(d.get("n_wells", 0)),
        )


# where the coefficients are searched when the unconstrained optimum gives a weight outside
# [0, 1]: (c₀ range, c₁ range); τ's c₁ up to 4 reaches w = 1 at mid-depth (4·x̂(1 − x̂))
_SEARCH = {"omega": ((0.0, 1.0), (0.0, 1.0)), "tau": ((0.0, 1.0), (0.0, 4.0))}
_SEARCH_STEP = 0.005


class NormalEquations:
    """Running sums of the least-squares problem for one channel's (c₀, c₁), well by well.

    Minimises Σ (a + w(x̂)(b − a) − y)² over (c₀, c₁), w = c₀φ₀ + c₁φ₁ (`basis`): with
    d = b − a, r = y − a and the features dφ₀, dφ₁, the sums AᵀA (2 × 2), Aᵀr and rᵀr are all
    that is needed.
    """

    def __init__(self, channel: str) -> None:
        basis(channel, np.zeros(1))  # refuses an unknown channel
        self.channel = channel
        self.ata = np.zeros((2, 2))
        self.atr = np.zeros(2)
        self.rtr = 0.0

    def add(self, y: np.ndarray, a: np.ndarray, b: np.ndarray, x_hat: np.ndarray) -> None:
        """y (truth), a (network), b (march): (well, time, depth); x_hat: (well, depth)."""
        xh = np.asarray(x_hat, dtype=np.float64)[:, None, :]
        d, r = b - a, y - a
        f = tuple(d * phi for phi in basis(self.channel, xh))
        for i in range(2):
            self.atr[i] += float((f[i] * r).sum())
            for j in range(2):
                self.ata[i, j] += float((f[i] * f[j]).sum())
        self.rtr += float((r * r).sum())

    def sse(self, c: np.ndarray) -> np.ndarray:
        """The squared error at coefficients c (..., 2)."""
        c = np.asarray(c, dtype=np.float64)
        return self.rtr - 2 * c @ self.atr + np.einsum("...i,ij,...j->...", c, self.ata, c)

    def solve(self) -> tuple[float, float]:
        """The (c₀, c₁) of least squared error whose weight lies in [0, 1] at every depth: the
        unconstrained optimum if it does, else the best point of a 0.005 grid of `_SEARCH`."""
        try:
            best = np.linalg.solve(self.ata, self.atr)
        except np.linalg.LinAlgError:
            best = np.array([np.nan, np.nan])
        if not _weights_ok(self.channel, best):
            (lo0, hi0), (lo1, hi1) = _SEARCH[self.channel]
            n0 = round((hi0 - lo0) / _SEARCH_STEP) + 1
            n1 = round((hi1 - lo1) / _SEARCH_STEP) + 1
            grid = np.stack(
                np.meshgrid(np.linspace(lo0, hi0, n0), np.linspace(lo1, hi1, n1), indexing="ij"),
                axis=-1,
            ).reshape(-1, 2)
            grid = grid[_weights_ok(self.channel, grid)]
            best = grid[int(np.argmin(self.sse(grid)))]
        return float(best[0]), float(best[1])


def march_field(
    surface: np.ndarray,
    dt: float,
    profile: StringProfile,
    mu_k: np.ndarray,
    t: np.ndarray,
    x: np.ndarray,
    omega_std: float,
    top_inertia: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The sideways march's (ω, τ) (well, time, depth) float64 [rad/s], [N m].

    Args:
        surface: (well, n, 2) ω_TD [rad/s], τ_m [N m], every dt [s] from t = 0.
        profile: the wells' strings; mu_k: (well,) for the steady friction profile (floored
            at MU_K_FLOOR).
        t: (time,) [s]; x: (well, depth) [m].
        omega_std: the scale of the adaptive filter's noise estimate (the training wells' ω_TD
            std, as the dual PINN's lift reads it); top_inertia: J_TD [kg m²].
    """
    import torch

    from drillpinn.models.boundary import measured_boundary
    from drillpinn.physics.sideways import sideways_field

    s = torch.as_tensor(np.asarray(surface, dtype=np.float64))
    w, tau_top = measured_boundary(s[..., 0], s[..., 1], dt, "adaptive", omega_std, top_inertia)
    out = sideways_field(
        w,
        tau_top,
        dt,
        profile,
        torch.as_tensor(np.maximum(np.asarray(mu_k, dtype=np.float64), MU_K_FLOOR)),
        torch.as_tensor(np.asarray(t, dtype=np.float64)),
        torch.as_tensor(np.asarray(x, dtype=np.float64)),
        n_integration=N_INTEGRATION,
    )
    return out.omega.numpy(), out.tau.numpy()


def estimator_march(
    estimator: Any,  # an `Estimator` (a layer above: not imported)
    blend: StateBlend,
    surface: np.ndarray,
    length: np.ndarray,
    wells: Sequence[WellProfile],
    mu_k: np.ndarray,
    t_hat: np.ndarray,
    x_hat: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The march on an estimator's grid: t_hat (time,) and x_hat (depth,) or (well, depth)
    normalised, the surface read on the estimator's window and ω_TD scale (`march_field`)."""
    from drillpinn.physics.profile import StringProfile

    params = blend.string_params()
    length = np.asarray(length, dtype=np.float64)
    profile = StringProfile.from_params(params, length, list(wells))
    dt = estimator.duration / (estimator.seq_len - 1)
    t = np.asarray(t_hat, dtype=np.float64) * estimator.duration
    xh = np.asarray(x_hat, dtype=np.float64)
    x = (xh[None, :] if xh.ndim == 1 else xh) * length[:, None]
    return march_field(
        surface,
        dt,
        profile,
        mu_k,
        t,
        x,
        float(estimator.norm.surface_std[0]),
        params.top_drive.inertia,
    )


def fit_blend(
    estimator: Any,  # an `Estimator` (a layer above: not imported)
    surface: np.ndarray,
    length: np.ndarray,
    wells: Sequence[WellProfile],
    truth: tuple[np.ndarray, np.ndarray],
    x_label: np.ndarray,
    string: tuple[str, int],
    chunk: int = 16,
    progress: bool = False,
) -> StateBlend:
    """The weights of least squared error on labelled wells (the validation wells).

    Args:
        estimator: a dual PINN estimator (its field is taken without any blend it holds).
        surface: (well, seq_len, 2) physical; length: (well,) [m]; wells: their surveys.
        truth: the true (ω, τ), each (well, label_time, depth), on the estimator's label times
            and the wells' label depths x_label (well, depth) [m] (arrays or memory maps).
        string: (variant, n_cells) of the simulated string the march is built on.
    """
    from dataclasses import replace

    from tqdm import tqdm

    bare = replace(estimator, blend=None)
    record = StateBlend((0.0, 0.0), (0.0, 0.0), string[0], int(string[1]))
    sums = {c: NormalEquations(c) for c in CHANNELS}
    t_hat = bare.label_times().numpy().astype(np.float64)
    length = np.asarray(length, dtype=np.float64)
    for i in tqdm(range(0, len(length), chunk), desc="state blend fit", disable=not progress):
        sl = slice(i, i + chunk)
        x_hat = np.asarray(x_label[sl], dtype=np.float64) / length[sl, None]
        s, w = np.asarray(surface[sl]), list(wells[sl])
        if np.allclose(x_hat, x_hat[:1]):  # the datasets' even label depths: one batch
            net = [bare.field(s, length[sl], None, x_hat[0], w)]
        else:  # each well on its own label depths
            net = [
                bare.field(s[j : j + 1], length[sl][j : j + 1], None, x_hat[j], w[j : j + 1])
                for j in range(len(w))
            ]
        mu_k = np.concatenate([f.mu[:, 0] for f in net])
        march = estimator_march(bare, record, s, length[sl], w, mu_k, t_hat, x_hat)
        for c, channel in enumerate(CHANNELS):
            a = np.concatenate([getattr(f, channel) for f in net])
            sums[channel].add(np.asarray(truth[c][sl], np.float64), a, march[c], x_hat)
    return replace(
        record, omega=sums["omega"].solve(), tau=sums["tau"].solve(), n_wells=len(length)
    )
