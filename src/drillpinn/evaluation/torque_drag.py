r"""The drilling engineer's baseline: soft-string torque-and-drag back-calculation.

Johancsik, Friesen & Dawson (1984): a string turning as a whole carries at the surface the
friction of every metre, τ = μ·T₁ with T₁ = ∫ F_s/μs dx the friction torque per unit μ. So

    μk_raw = mean surface torque while rotating / T₁,   μs_raw = peak (break-away) torque / T₁,

then one linear calibration μ ≈ a·μ_raw + b per coefficient, fitted on training wells only.

T₁ is taken as the simulator applies friction: per cell, F_j·Δx_j, divided by the section's κ
(`drillpinn.physics.profile`). The reference collar carries 1/κ = G_c/G_p ≈ 1.098 more torque
per metre of friction than ∫ fs_unit dx, 3.3–5.1 % of T₁ for L = 4000–2500 m; so
`StringProfile.breakaway_torque(1.0)` (plain trapezoid, the reference's torque scale) is not T₁.

The raw values are biased and the calibration exists to remove what it can: the mean torque also
carries viscous damping, k·ω·∫Jρ/κ dx (≈ 0.011·T₁ at 60 rpm on the 1000-cell grid), and the
record contains stick-slip. At the dataset's 60 rpm nearly every well stick-slips; the peak is
read when the stuck lower string breaks free while the upper string already slides at μk: it
under-reads μs when μk/μs is small and over-reads it near μk/μs = 1 (PI overshoot, wave
impedance). No single line removes a bias that depends on μk/μs, hence ≈ 10 % left on μs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from drillpinn.metrics import MU_NAMES
from drillpinn.physics.profile import StringProfile
from drillpinn.startup import STARTUP_S

if TYPE_CHECKING:  # annotations only: `drillpinn estimate`'s checks import this module
    from drillpinn.config import SimulateConfig
    from drillpinn.data.dataset import Dataset

OMEGA_C = 1.5  # the reference's stick/slip threshold [rad/s]


def unit_friction_torque(profile: StringProfile) -> np.ndarray:
    """Surface torque per unit μ of a string sliding as a whole, Σ_j fs_unit_j Δx_j / κ_j [N m].

    Returns:
        (well,) float64.
    """
    nodes, fs = profile.nodes.cpu().numpy(), profile.fs_unit.cpu().numpy()
    lp, length = profile.lp.cpu().numpy()[:, None], profile.length.cpu().numpy()[:, None]
    # The first n_pipe nodes are the pipe's cells. The reference node grid ends the pipe and
    # starts the collar both at x = Lp (Lp appears twice); cell centres never sit on Lp.
    n_pipe = (nodes < lp).sum(1) + (nodes == lp).sum(1) // 2
    n_pipe = n_pipe[:, None]
    pipe = np.arange(nodes.shape[1])[None, :] < n_pipe
    width = np.where(pipe, lp / n_pipe, (length - lp) / (nodes.shape[1] - n_pipe))
    kappa = np.where(
        pipe,
        profile.kappa_pipe.cpu().numpy()[:, None],
        profile.kappa_collar.cpu().numpy()[:, None],
    )
    return np.sum(fs * width / kappa, axis=1)


def rotating_torque(
    surface: np.ndarray,
    t_surface: np.ndarray,
    startup_s: float = STARTUP_S,
    omega_c: float = OMEGA_C,
) -> np.ndarray:
    """Mean motor torque while the top drive turns, after start-up [N m], (well,).

    Only samples with t ≥ `startup_s` (the set-point lag and the first wind-up are over) and
    ω_TD ≥ `omega_c` count: with the top drive stopped the log shows static, not kinetic, torque.
    The set-point is not in the surface signals, so "near the set-point" cannot be asked for.

    Args:
        surface: (well, time, 2): ω_TD [rad/s], τ_m [N m]. t_surface: (time,) [s].
    """
    omega, tau = surface[..., 0], surface[..., 1]
    turning = (np.asarray(t_surface)[None, :] >= startup_s) & (omega >= omega_c)
    count = turning.sum(axis=1)
    if np.any(count == 0):
        bad = int(np.argmax(count == 0))
        raise ValueError(
            f"well {bad} has no sample with t >= {startup_s} s and omega_td >= {omega_c} rad/s"
        )
    return np.where(turning, tau, 0.0).sum(axis=1) / count


def peak_torque(surface: np.ndarray) -> np.ndarray:
    """Highest motor torque of the record [N m], (well,); surface as in `rotating_torque`.

    What a driller reads as break-away torque off a stick-slip log: every stick phase ends in a
    break-away, and the record's maximum is the largest one. The first peak alone is not
    identifiable from the surface (wave reflections make the wind-up a staircase of dips).
    """
    return np.nanmax(surface[..., 1], axis=1)


def raw_estimates(
    surface: np.ndarray,
    t_surface: np.ndarray,
    unit_torque: np.ndarray,
    startup_s: float = STARTUP_S,
    omega_c: float = OMEGA_C,
) -> np.ndarray:
    """(μk_raw, μs_raw) per well, (well, 2): rotating and peak torque over T₁ (`unit_torque`,
    (well,) [N m]); `surface` (well, time, 2) physical, `t_surface` (time,) [s]."""
    unit = np.asarray(unit_torque, dtype=float)
    kinetic = rotating_torque(surface, t_surface, startup_s, omega_c)
    return np.stack([kinetic / unit, peak_torque(surface) / unit], axis=-1)


def dataset_raw_estimates(ds: Dataset, ids: Sequence[int], sim_cfg: SimulateConfig) -> np.ndarray:
    """`raw_estimates` of the wells `ids` of `ds`, which was simulated with `sim_cfg`."""
    ids = np.asarray(ids, dtype=np.int64)
    lengths = ds.manifest["length_m"].to_numpy()[ids]
    # each well's own survey (surveys.json; the configured well for older datasets)
    profile = StringProfile.from_params(sim_cfg.string_params(), lengths, ds.wells(ids))
    surface = np.asarray(ds.surface[ids], dtype=np.float64)
    t = np.asarray(ds.t_surface)
    # a record shorter than twice the start-up (a shrunk test config) keeps its second half
    startup = min(STARTUP_S, 0.5 * float(t[-1]))
    return raw_estimates(
        surface, t, unit_friction_torque(profile), startup_s=startup, omega_c=sim_cfg.omega_c
    )


@dataclass(frozen=True)
class TorqueDragBaseline:
    """Linear calibration μ = slope·μ_raw + intercept, per coefficient in (μk, μs) order."""

    slope: tuple[float, float]
    intercept: tuple[float, float]

    @classmethod
    def fit(cls, raw: np.ndarray, mu_true: np.ndarray) -> TorqueDragBaseline:
        """Least squares per coefficient; raw, mu_true (well, 2) in (μk, μs) order."""
        raw, mu_true = np.asarray(raw, dtype=float), np.asarray(mu_true, dtype=float)
        if raw.ndim != 2 or raw.shape[1] != 2 or raw.shape != mu_true.shape:
            raise ValueError(f"raw {raw.shape} and mu_true {mu_true.shape} must both be (well, 2)")
        if raw.shape[0] < 2:
            raise ValueError(f"calibration needs at least 2 wells, got {raw.shape[0]}")
        if not (np.all(np.isfinite(raw)) and np.all(np.isfinite(mu_true))):
            raise ValueError("raw and mu_true must be finite")
        slope, intercept = [], []
        for c, name in enumerate(MU_NAMES):
            x, y = raw[:, c], mu_true[:, c]
            spread = float(np.ptp(x))
            if spread <= 1e-12 * max(float(np.abs(x).max()), 1.0):
                raise ValueError(f"raw {name} is the same in every well ({x[0]:g}); cannot fit")
            # centred normal equations: exact for a line, no Vandermonde conditioning issue
            a = float(np.sum((x - x.mean()) * (y - y.mean())) / np.sum((x - x.mean()) ** 2))
            slope.append(a)
            intercept.append(float(y.mean() - a * x.mean()))
        return cls((slope[0], slope[1]), (intercept[0], intercept[1]))

    def predict(self, raw: np.ndarray) -> np.ndarray:
        """Calibrated (μk, μs) (well, 2) from raw (well, 2)."""
        return np.asarray(raw, dtype=float) * np.array(self.slope) + np.array(self.intercept)

    @classmethod
    def from_dataset(
        cls, ds: Dataset, train_ids: Sequence[int], sim_cfg: SimulateConfig
    ) -> TorqueDragBaseline:
        """Fit on the wells `train_ids` of `ds` against their manifest μk, μs."""
        raw = dataset_raw_estimates(ds, train_ids, sim_cfg)
        mu_true = ds.manifest[list(MU_NAMES)].to_numpy()[np.asarray(train_ids, dtype=np.int64)]
        return cls.fit(raw, mu_true)

    def estimate(self, ds: Dataset, ids: Sequence[int], sim_cfg: SimulateConfig) -> np.ndarray:
        """Calibrated (μk, μs) (well, 2) of the wells `ids` of any dataset simulated like `ds`."""
        return self.predict(dataset_raw_estimates(ds, ids, sim_cfg))

    def to_dict(self) -> dict[str, dict[str, float]]:
        """JSON-ready: {"mu_k": {"slope": a, "intercept": b}, "mu_s": {...}}."""
        return {
            name: {"slope": self.slope[c], "intercept": self.intercept[c]}
            for c, name in enumerate(MU_NAMES)
        }

    @classmethod
    def from_dict(cls, data: dict[str, dict[str, float]]) -> TorqueDragBaseline:
        """Inverse of `to_dict`."""
        k, s = (data[name] for name in MU_NAMES)
        return cls(
            (float(k["slope"]), float(s["slope"])), (float(k["intercept"]), float(s["intercept"]))
        )
