r"""The string of each well as the residuals see it, built from the simulator's own objects.

`StringProfile` restates, for a batch of wells, exactly the coefficients the simulator applies
(`drillpinn.sim.grid.build_grid` from one `StringParams`): section-wise J, G, ρ and wave speed c,
the damping rate, the friction limit per unit μs on the node grid, the top-drive inertia and ω_c.
Nothing is re-derived from the raw geometry, so a quirk of the `reference` variant (π in J_c,
damping 2·k_t·Δt_inner, c_pipe in the collar) reaches the loss the same way it reaches the data.

Effective torque-gradient coefficient κ. The scheme advects α = ω + c f, β = ω − c f with the
section's own c and converts torque as τ = J G f, so per section it solves

    ∂f/∂t + ∂ω/∂x = 0                  ⇔  ∂τ/∂t + J G ∂ω/∂x = 0
    ∂ω/∂t + c² ∂f/∂x = −k ω − F/(Jρ)   ⇔  J ρ ∂ω/∂t + κ ∂τ/∂x + J ρ k ω + F = 0,  κ = ρ c²/G.

κ = 1 wherever c = √(G/ρ) (the pipe, and the collar of the `corrected` variant); the reference
collar uses c_pipe, so there κ = G_p/G_c = 61/67 ≈ 0.910. `SectionCoefficients.kappa` carries it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

import numpy as np
import torch
from torch import Tensor

from drillpinn.sim.grid import WellGrid, build_grid
from drillpinn.sim.params import StringParams
from drillpinn.sim.well import WellProfile, per_well_profiles

# Depths this far outside [0, L] (relative to L) are rounding, not a caller error.
_DEPTH_SLACK = 1e-6


@dataclass(frozen=True)
class SectionCoefficients:
    """Coefficients of the PDE at requested depths; every field is `(batch, point)`.

    Attributes:
        j: polar moment J [m⁴]. shear_modulus: G [Pa]. density: ρ [kg/m³].
        kappa: effective torque-gradient coefficient ρc²/G [-] (see module docstring).
        k_damp: damping rate k [1/s], acceleration −k·ω.
        fs_unit: static friction limit per metre for μs = 1 [N m/m]; F_s = μs·fs_unit,
            F_k = μk·fs_unit.
    """

    j: Tensor
    shear_modulus: Tensor
    density: Tensor
    kappa: Tensor
    k_damp: Tensor
    fs_unit: Tensor

    @property
    def jrho(self) -> Tensor:
        """J ρ [kg m], rotational inertia per metre."""
        return self.j * self.density

    @property
    def jg(self) -> Tensor:
        """J G [N m²], torsional stiffness."""
        return self.j * self.shear_modulus


@dataclass(frozen=True)
class StringProfile:
    """Per-well string coefficients as tensors, stacked over a batch of wells.

    Scalars are `(batch,)`; the friction profile is `(batch, node)` on the simulator's node grid
    (`WellGrid.x`, which repeats x = Lp: the first collar node). Build with `from_params` or
    `from_grids`; select wells with `select`, move with `to`.

    Attributes:
        length: L [m]. lp: pipe length, the section interface [m].
        j_pipe, j_collar: J per section [m⁴]. g_pipe, g_collar: G per section [Pa].
        c_pipe, c_collar: wave speed per section as the scheme uses it [m/s].
        density: ρ [kg/m³]. k_damp: damping rate k = 2·grid.damp [1/s].
        top_inertia: I_TD [kg m²]. omega_c: stick/slip threshold [rad/s].
        nodes: node depths (batch, node) [m]. fs_unit: F_s per unit μs at nodes [N m/m].
    """

    length: Tensor
    lp: Tensor
    j_pipe: Tensor
    j_collar: Tensor
    g_pipe: Tensor
    g_collar: Tensor
    c_pipe: Tensor
    c_collar: Tensor
    density: Tensor
    k_damp: Tensor
    top_inertia: Tensor
    omega_c: Tensor
    nodes: Tensor
    fs_unit: Tensor

    @classmethod
    def from_grids(
        cls,
        params: StringParams,
        grids: Sequence[WellGrid],
        dtype: torch.dtype = torch.float64,
        device: torch.device | str | None = None,
        omega_c: Sequence[float] | np.ndarray | None = None,
    ) -> StringProfile:
        """Stack the grids of several wells (all with the same cell count); `omega_c` gives each
        well its own stick/slip threshold (default `params.omega_c` for all)."""
        if not grids:
            raise ValueError("need at least one WellGrid")
        n_nodes = {g.x.size for g in grids}
        if len(n_nodes) != 1:
            raise ValueError(f"all wells need the same number of nodes, got {sorted(n_nodes)}")

        def col(values: Sequence[float]) -> Tensor:
            return torch.as_tensor(np.asarray(values, dtype=float), dtype=dtype, device=device)

        return cls(
            length=col([g.length for g in grids]),
            lp=col([g.lp for g in grids]),
            j_pipe=col([g.j_pipe for g in grids]),
            j_collar=col([g.j_collar for g in grids]),
            g_pipe=col([g.shear_modulus[0] for g in grids]),
            g_collar=col([g.shear_modulus[-1] for g in grids]),
            c_pipe=col([g.c_pipe for g in grids]),
            c_collar=col([g.c_collar for g in grids]),
            density=col([g.density for g in grids]),
            # The scheme's source is damp·(α+β) = 2·damp·ω, so the rate is 2·damp (reference:
            # 2·k_t·Δt_inner, grid dependent; "rate" option: damping_rate).
            k_damp=col([2.0 * g.damp for g in grids]),
            top_inertia=col([params.top_drive.inertia] * len(grids)),
            omega_c=col([params.omega_c] * len(grids) if omega_c is None else omega_c),
            nodes=col(np.stack([g.x for g in grids])),
            fs_unit=col(np.stack([g.fs_unit for g in grids])),
        )

    @classmethod
    def from_params(
        cls,
        params: StringParams,
        lengths: float | Sequence[float] | np.ndarray,
        well: WellProfile | Sequence[WellProfile],
        dtype: torch.dtype = torch.float64,
        device: torch.device | str | None = None,
        omega_c: Sequence[float] | np.ndarray | None = None,
    ) -> StringProfile:
        """Profiles of wells of measured depths `lengths` [m] on one inclination profile or one
        per well (each with its own stick/slip threshold `omega_c` when given)."""
        lengths = np.atleast_1d(np.asarray(lengths, dtype=float))
        wells = per_well_profiles(well, lengths.size)
        grids = [build_grid(params, float(L), w) for L, w in zip(lengths, wells, strict=True)]
        return cls.from_grids(params, grids, dtype=dtype, device=device, omega_c=omega_c)

    def __len__(self) -> int:
        return int(self.length.shape[0])

    def select(self, index: Tensor | Sequence[int] | slice) -> StringProfile:
        """The wells at `index` (a batch of a larger dataset profile)."""
        if not isinstance(index, slice):
            index = torch.as_tensor(index, dtype=torch.long, device=self.length.device)
        return replace(self, **{f.name: getattr(self, f.name)[index] for f in fields(self)})

    def to(
        self, device: torch.device | str | None = None, dtype: torch.dtype | None = None
    ) -> StringProfile:
        """Copy onto `device` and/or cast to floating `dtype`."""
        moved = {f.name: getattr(self, f.name).to(device=device, dtype=dtype) for f in fields(self)}
        return replace(self, **moved)

    @property
    def kappa_pipe(self) -> Tensor:
        """ρ c_p² / G_p (1 unless the wave speed was decoupled from G), (batch,)."""
        return self.density * self.c_pipe**2 / self.g_pipe

    @property
    def kappa_collar(self) -> Tensor:
        """ρ c_c² / G_c; G_p/G_c ≈ 0.910 in the reference (c_pipe in the collar), (batch,)."""
        return self.density * self.c_collar**2 / self.g_collar

    def at(self, x: Tensor) -> SectionCoefficients:
        """Coefficients at depths `x` (batch, point) [m] within [0, L].

        Section properties are piecewise constant: pipe for x < Lp, collar for x ≥ Lp.
        F_s per unit μs is linearly interpolated on the node grid (at x = Lp the collar value,
        like `drillpinn.sim.grid.interpolation_weights`).
        """
        if x.ndim != 2 or x.shape[0] != len(self):
            raise ValueError(f"depths must be (batch={len(self)}, point), got {tuple(x.shape)}")
        length = self.length[:, None]
        if bool(((x < -_DEPTH_SLACK * length) | (x > (1 + _DEPTH_SLACK) * length)).any()):
            raise ValueError(
                f"depths span {float(x.min()):g}–{float(x.max()):g} m, outside [0, L] of a well"
            )
        collar = x >= self.lp[:, None]

        def pick(pipe: Tensor, coll: Tensor) -> Tensor:
            return torch.where(collar, coll[:, None], pipe[:, None])

        return SectionCoefficients(
            j=pick(self.j_pipe, self.j_collar),
            shear_modulus=pick(self.g_pipe, self.g_collar),
            density=self.density[:, None].expand_as(x),
            kappa=pick(self.kappa_pipe, self.kappa_collar),
            k_damp=self.k_damp[:, None].expand_as(x),
            fs_unit=self.interpolate_nodes(self.fs_unit, x),
        )

    def interpolate_nodes(self, values: Tensor, x: Tensor) -> Tensor:
        """Linear interpolation of node `values` (batch, node) at depths `x` (batch, point)."""
        x = x.contiguous()
        index = torch.searchsorted(self.nodes, x, right=True) - 1
        index = index.clamp(0, self.nodes.shape[1] - 2)
        left = torch.gather(self.nodes, 1, index)
        span = torch.gather(self.nodes, 1, index + 1) - left
        # A zero span is the repeated Lp node: take its right (collar) value with weight 0.
        safe = torch.where(span > 0, span, torch.ones_like(span))
        weight = torch.where(span > 0, (x - left) / safe, torch.zeros_like(x)).clamp(0.0, 1.0)
        v0 = torch.gather(values, 1, index)
        v1 = torch.gather(values, 1, index + 1)
        return (1 - weight) * v0 + weight * v1

    def breakaway_torque(self, mu_s: Tensor | float = 1.0) -> Tensor:
        """τ̄(0) = ∫_0^L μs·fs_unit dx by the trapezoid rule on the node grid [N m], (batch,).

        This is the reference's "break-off torque" analytic (MAIN.m), used as a torque scale.
        """
        mu_s = torch.as_tensor(mu_s, dtype=self.fs_unit.dtype, device=self.fs_unit.device)
        return torch.trapezoid(self.fs_unit, self.nodes, dim=1) * mu_s
