r"""Physics-normalised inputs: the surface torque as the friction it implies (issues 15 and 16).

A soft string turning as a whole carries at the surface τ = μ·T₁, with T₁ the friction torque
per unit μ (Johancsik, Friesen & Dawson 1984; ``evaluation.torque_drag``):

    T₁(L, survey) = ∫₀^L w(x) sin θ(x) dx,     w = g ρ A r_o / κ of the section at x,

so τ_m / T₁ reads directly as an apparent μ, whatever the length and the well's shape. With
``train.physics_inputs`` the networks get, besides the raw normalised (ω_TD, τ_m):

    channel 3   τ_m / T₁                       (the apparent friction of the motor torque)
    channel 4   (τ_m − J_TD·dω_TD/dt) / T₁     (of the torque the string feels at the top;
                                                dω_TD/dt read as the local head reads it)
    scalar 2    log T₁, normalised             (the geometry, not a well id)

each standardised by constants of the training wells. T₁ is computed here from the survey with
the string's per-metre coefficients (stored in the config, so an estimator needs no
`StringParams`): the same function at training and at inference, for any survey.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from drillpinn.models.boundary import SMOOTHING, measured_boundary
from drillpinn.models.validation import require_float, require_int
from drillpinn.sim.well import WellProfile

N_EXTRA_CHANNELS = 2  # τ_m/T₁, (τ_m − J_TD·dω_TD/dt)/T₁
N_GEOMETRY_SCALARS = 1  # log T₁
_STEPS = 2000  # trapezoid intervals per section for T₁
T1_FLOOR = 0.01  # fraction of a horizontal string's T₁ below which log T₁ is held


@dataclass(frozen=True)
class PhysicsInputs:
    """Constants of the physics-normalised inputs (fitted on the training wells).

    Attributes:
        w_pipe, w_collar: friction torque per metre per unit μ of a horizontal section,
            g ρ A r_o / κ [N m/m].
        bha_length: [m]. top_inertia: J_TD [kg m²]. duration: window T [s].
        surface_mean, surface_std: (ω_TD, τ_m) of the surface normaliser.
        log_t1_mean, log_t1_std: of log T₁ [log N m] over the training wells.
        ratio_mean, ratio_std: of τ_m / T₁ and (τ_m − J_TD·dω_TD/dt) / T₁ (2 each).
        smoothing: how dω_TD/dt is read (``boundary.py``: central | adaptive).
        log_t1_range: (min, max) log T₁ of the training wells: the geometry envelope
            (`plausibility.survey_check` warns outside it).
    """

    w_pipe: float
    w_collar: float
    bha_length: float
    top_inertia: float
    duration: float
    surface_mean: tuple[float, float]
    surface_std: tuple[float, float]
    log_t1_mean: float
    log_t1_std: float
    ratio_mean: tuple[float, float]
    ratio_std: tuple[float, float]
    smoothing: str = "central"
    log_t1_range: tuple[float, float] = (-math.inf, math.inf)
    n_profile: int = 0

    @property
    def n_geometry(self) -> int:
        """Geometry scalars after L̂: log T₁, then the sampled inclination profile."""
        return N_GEOMETRY_SCALARS + self.n_profile

    def __post_init__(self) -> None:
        low, high = (float(v) for v in self.log_t1_range)
        if not low <= high:
            raise ValueError(f"PhysicsInputs.log_t1_range must be (low, high), got {(low, high)}")
        object.__setattr__(self, "log_t1_range", (low, high))
        if self.smoothing not in SMOOTHING:
            raise ValueError(
                f"PhysicsInputs.smoothing must be one of {', '.join(SMOOTHING)}, "
                f"got {self.smoothing!r}"
            )
        for name in ("surface_mean", "surface_std", "ratio_mean", "ratio_std"):
            value = tuple(float(v) for v in getattr(self, name))
            if len(value) != 2 or not all(math.isfinite(v) for v in value):
                raise ValueError(f"PhysicsInputs.{name} must be 2 finite numbers, got {value!r}")
            object.__setattr__(self, name, value)
        if min(self.surface_std + self.ratio_std) <= 0:
            raise ValueError("PhysicsInputs.surface_std and ratio_std must be positive")
        for name in ("w_pipe", "w_collar", "bha_length", "top_inertia", "duration", "log_t1_std"):
            require_float(self, name, getattr(self, name), 0.0, math.inf, open_low=True)
        require_float(self, "log_t1_mean", self.log_t1_mean, -math.inf, math.inf)
        require_int(self, "n_profile", self.n_profile, 0)

    def t1(self, lengths: Sequence[float], wells: Sequence[WellProfile]) -> np.ndarray:
        """(well,) T₁ [N m] of strings of `lengths` [m] in `wells` (one profile each)."""
        return unit_friction_torque(self.w_pipe, self.w_collar, self.bha_length, lengths, wells)

    def geometry_scalars(
        self, lengths: Sequence[float], wells: Sequence[WellProfile]
    ) -> np.ndarray:
        """(well, N_GEOMETRY_SCALARS) the normalised log T₁ the networks get after L̂.

        T₁ is floored at T1_FLOOR of a horizontal string of the same L: a (near-)vertical
        string has no Coulomb friction to estimate μ from (`drillpinn estimate` warns about its
        survey); the floor only keeps its input finite.
        """
        log_t1 = floored_log_t1(self.w_pipe, self.w_collar, self.bha_length, lengths, wells)
        out = ((log_t1 - self.log_t1_mean) / self.log_t1_std)[:, None]
        if self.n_profile:
            out = np.concatenate([out, self.profile(lengths, wells)], axis=1)
        return out

    def profile(self, lengths: Sequence[float], wells: Sequence[WellProfile]) -> np.ndarray:
        """(well, n_profile) 2·sin θ − 1 at the depths x̂ = (j + ½)/n_profile of each string:
        where along it the friction sits."""
        x_hat = (np.arange(self.n_profile) + 0.5) / self.n_profile
        rows = [
            2 * np.sin(w.inclination(np.minimum(x_hat * float(n), w.max_depth))) - 1
            for n, w in zip(lengths, wells, strict=True)
        ]
        return np.asarray(rows, dtype=np.float64).reshape(len(rows), self.n_profile)

    def channels(self, surface: Tensor, scalars: Tensor) -> Tensor:
        """(batch, time, 2 + N_EXTRA_CHANNELS): the normalised surface (batch, time, 2) and its
        standardised friction ratios; scalars (batch, ≥ 2) with log T₁ normalised at index 1."""
        mean = surface.new_tensor(self.surface_mean)
        std = surface.new_tensor(self.surface_std)
        physical = surface * std + mean
        dt = self.duration / (surface.shape[1] - 1)
        _, tau_top = measured_boundary(
            physical[..., 0],
            physical[..., 1],
            dt,
            self.smoothing,
            self.surface_std[0],
            self.top_inertia,
        )
        t1 = torch.exp(scalars[:, 1:2] * self.log_t1_std + self.log_t1_mean)  # (batch, 1)
        ratios = torch.stack([physical[..., 1], tau_top], dim=-1)
        ratios = ratios / t1[:, :, None]
        ratios = (ratios - surface.new_tensor(self.ratio_mean)) / surface.new_tensor(self.ratio_std)
        return torch.cat([surface, ratios], dim=-1)


def floored_log_t1(
    w_pipe: float,
    w_collar: float,
    bha_length: float,
    lengths: Sequence[float],
    wells: Sequence[WellProfile],
) -> np.ndarray:
    """(well,) log T₁ with T₁ held at T1_FLOOR of a horizontal pipe string's (w_pipe · L): what
    the networks get, and what their normalisation is fitted on."""
    lengths = np.asarray(lengths, dtype=float)
    t1 = unit_friction_torque(w_pipe, w_collar, bha_length, lengths, wells)
    return np.log(np.maximum(t1, T1_FLOOR * w_pipe * lengths))


def unit_friction_torque(
    w_pipe: float,
    w_collar: float,
    bha_length: float,
    lengths: Sequence[float],
    wells: Sequence[WellProfile],
) -> np.ndarray:
    """(well,) T₁ = ∫₀^L w(x) sin θ(x) dx [N m] by the trapezoid rule on each section."""
    out = np.empty(len(lengths))
    for i, (length, well) in enumerate(zip(lengths, wells, strict=True)):
        lp = float(length) - bha_length
        total = 0.0
        for w, a, b in ((w_pipe, 0.0, lp), (w_collar, lp, float(length))):
            x = np.linspace(a, b, _STEPS + 1)
            total += w * np.trapezoid(np.sin(well.inclination(x)), x)
        out[i] = total
    return out
