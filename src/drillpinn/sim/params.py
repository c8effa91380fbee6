"""Typed parameters of the Aarsnes–Shor torsional model, defaults = the reference code.

Every default below is the value of `parameters_WellB.m` / `MAIN.m` of the public Matlab model
(Aarsnes & Shor 2018, MIT licence, © 2021 Open Drilling Project) as transcribed in
`shared/reference/simulator-spec.md` §5. SI units throughout.

The reference code has a handful of quirks (spec §7). `ModelOptions` names each one; the
`reference` variant keeps them all (the paper's data came from that code), `corrected` fixes all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

from drillpinn.errors import InputError

VARIANTS = ("reference", "corrected")


@dataclass(frozen=True)
class PipeParams:
    """Drill pipe cross-section [m] (the Matlab comment swaps inner/outer; these are right)."""

    outer_radius: float = 0.146529 / 2
    inner_radius: float = 0.123024 / 2

    @property
    def polar_moment(self) -> float:
        """J_p = π/2 (r_o⁴ − r_i⁴) [m⁴]."""
        return math.pi / 2 * (self.outer_radius**4 - self.inner_radius**4)

    @property
    def area(self) -> float:
        """A_p = π (r_o² − r_i²) [m²]."""
        return math.pi * (self.outer_radius**2 - self.inner_radius**2)


# (length, outer diameter, inner diameter) [m] of the well-B field BHA.
WELLB_BHA = (
    (48.700, 0.150473, 0.096207),
    (114.800, 0.187322, 0.098912),
    (56.700, 0.209550, 0.071438),
    (38.880, 0.247280, 0.123391),
)


@dataclass(frozen=True)
class BHAParams:
    """Bottom-hole assembly ("collar") section, averaged over its components.

    The component lengths sum to 259.08 m but the reference hard-codes Lc = 230 m; the
    components only weight the averages.
    """

    components: tuple[tuple[float, float, float], ...] = WELLB_BHA
    length: float = 230.0

    def _mean(self, values: list[float]) -> float:
        lengths = [c[0] for c in self.components]
        return sum(v * w for v, w in zip(values, lengths, strict=True)) / sum(lengths)

    @property
    def area(self) -> float:
        """Length-weighted mean of π(OD² − ID²)/4 [m²]."""
        return self._mean([math.pi * (od**2 - idm**2) / 4 for _, od, idm in self.components])

    @property
    def outer_radius(self) -> float:
        """Length-weighted mean OD / 2 [m]."""
        return self._mean([od for _, od, _ in self.components]) / 2

    def polar_moment(self, extra_pi: bool) -> float:
        """Length-weighted mean of π(OD⁴ − ID⁴)/32 [m⁴], times π when `extra_pi` (reference bug)."""
        j = self._mean([math.pi * (od**4 - idm**4) / 32 for _, od, idm in self.components])
        return math.pi * j if extra_pi else j


@dataclass(frozen=True)
class MaterialParams:
    """Steel in air: no buoyancy (the reference's normal force is gravity only)."""

    density: float = 7850.0
    shear_modulus_pipe: float = 61e9
    shear_modulus_collar: float = 67e9
    gravity: float = 9.81


@dataclass(frozen=True)
class TopDriveParams:
    """Top drive and its PI speed controller (MAIN.m)."""

    inertia: float = 2900.0  # I_TD [kg m²]
    kp: float = 38e3  # [N m s/rad]
    ki: float = 100e3  # [N m/rad]
    # The set-point follows the RPM target through ω_sp += Δt_out (ω_target − ω_sp) / T_sp,
    # a discrete first-order lag (MAIN.m writes the division as /(1/p.dt), i.e. T_sp = 1 s).
    setpoint_time_constant: float = 1.0  # [s]


@dataclass(frozen=True)
class NumericsParams:
    """Grid and time stepping (torsionalWaveStep.m)."""

    n_cells: int = 1000  # Pt, split pipe/collar in proportion to length
    dt_out: float = 0.01  # outer (controller / output) step [s]
    cfl: float = 0.99  # inner step = dt_out / ceil(dt_out / (cfl · Δx / c))
    # Reference damping coefficient: the code subtracts Δt·(Δt·k_t(α+β)), an effective linear
    # damping rate 2·k_t·Δt_inner that depends on the grid (spec §7 item 1).
    kt: float = 50.0


@dataclass(frozen=True)
class ModelOptions:
    """One named switch per reference quirk (spec §7–8). Defaults reproduce the reference."""

    # "reference": rate 2·k_t·Δt_inner (Δt² in the update); "rate": a fixed rate `damping_rate`.
    damping: Literal["reference", "rate"] = "reference"
    damping_rate: float = 0.1  # [1/s], used when damping == "rate" (reference value at L=3000 m)
    # "pipe": c = √(Gp/ρ) in both sections (reference); "collar": √(Gc/ρ) in the collar.
    collar_wave_speed: Literal["pipe", "collar"] = "pipe"
    jc_extra_pi: bool = True  # reference multiplies the BHA polar moment by π
    # "unclipped": sign(ω)·F_k (reference); "clipped": sign(F̃)·min(|F̃|, F_k) (paper eq. 22).
    kinetic_friction: Literal["unclipped", "clipped"] = "unclipped"
    # "nodes": θ(x) and outputs on linspace(0, Lp, Pp) ∪ Lp + linspace(0, Lc, Pc) (reference);
    # "centres": on the cell centres implied by Δx.
    profile_grid: Literal["nodes", "centres"] = "nodes"

    @classmethod
    def for_variant(cls, variant: str) -> ModelOptions:
        """All quirks kept (`reference`) or all fixed (`corrected`)."""
        if variant not in VARIANTS:
            raise InputError(f"unknown variant {variant!r}; allowed: {', '.join(VARIANTS)}")
        if variant == "reference":
            return cls()
        return cls(
            damping="rate",
            collar_wave_speed="collar",
            jc_extra_pi=False,
            kinetic_friction="clipped",
            profile_grid="centres",
        )


@dataclass(frozen=True)
class StringParams:
    """Everything about the string and rig that is fixed across a dataset."""

    pipe: PipeParams = field(default_factory=PipeParams)
    bha: BHAParams = field(default_factory=BHAParams)
    material: MaterialParams = field(default_factory=MaterialParams)
    top_drive: TopDriveParams = field(default_factory=TopDriveParams)
    numerics: NumericsParams = field(default_factory=NumericsParams)
    options: ModelOptions = field(default_factory=ModelOptions)
    omega_c: float = 1.5  # stick/slip velocity threshold [rad/s]

    @classmethod
    def for_variant(cls, variant: str, **overrides: object) -> StringParams:
        """Default string with the options of `variant`, then any field overridden."""
        return replace(cls(options=ModelOptions.for_variant(variant)), **overrides)

    # Section properties that the simulator and the torch residuals both use.
    @property
    def j_pipe(self) -> float:
        return self.pipe.polar_moment

    @property
    def j_collar(self) -> float:
        return self.bha.polar_moment(self.options.jc_extra_pi)

    @property
    def c_pipe(self) -> float:
        return math.sqrt(self.material.shear_modulus_pipe / self.material.density)

    @property
    def c_collar(self) -> float:
        if self.options.collar_wave_speed == "pipe":
            return self.c_pipe
        return math.sqrt(self.material.shear_modulus_collar / self.material.density)
