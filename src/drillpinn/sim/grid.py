"""Discretisation of one well: cell split, CFL sub-steps, node grid and friction profile.

The string is two sections: drill pipe (0 ≤ x ≤ Lp) and BHA/collar (Lp ≤ x ≤ L). Cells are
split in proportion to length with Matlab's `round` (half away from zero: L = 4000 m gives
943 pipe cells where Python's banker's rounding gives 942). See simulator-spec §2–3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drillpinn.errors import InputError
from drillpinn.sim.params import StringParams
from drillpinn.sim.well import WellProfile


def round_half_away(value: float) -> int:
    """Matlab `round` for non-negative values: halves go up, not to even."""
    return math.floor(value + 0.5)


@dataclass(frozen=True)
class WellGrid:
    """Everything the scheme needs for one well of length L.

    Per-cell arrays have shape `(cell,)` with the `n_pipe` pipe cells first.

    Attributes:
        length: L [m]. lp, lc: pipe and collar lengths [m].
        n_pipe, n_collar: cells per section (Pp, Pc).
        dx_pipe, dx_collar: cell widths [m] (section length / cells).
        c_pipe, c_collar: wave speeds [m/s]. n_sub: inner steps per outer step. dt: inner step [s].
        x: node depth of each cell [m] (profile and output grid, see `ModelOptions.profile_grid`).
        theta: inclination at x [rad].
        fs_unit: static friction limit per metre for μs = 1, g sinθ ρ A r_o [N m/m].
        j, shear_modulus, wave_speed, dx: per-cell section properties.
        damp: coefficient d of the damping source d·(α+β) [1/s].
    """

    length: float
    lp: float
    lc: float
    n_pipe: int
    n_collar: int
    dx_pipe: float
    dx_collar: float
    c_pipe: float
    c_collar: float
    n_sub: int
    dt: float
    x: np.ndarray
    theta: np.ndarray
    fs_unit: np.ndarray
    j: np.ndarray
    shear_modulus: np.ndarray
    wave_speed: np.ndarray
    dx: np.ndarray
    damp: float
    j_pipe: float
    j_collar: float
    density: float

    @property
    def n_cells(self) -> int:
        return self.n_pipe + self.n_collar

    @property
    def impedance_ratio(self) -> float:
        """Z = (Jc Gc / c_c) / (Jp Gp / c_p); the reference's JcGc/(JpGp) when c_c = c_p."""
        g_p = float(self.shear_modulus[0])
        g_c = float(self.shear_modulus[-1])
        return (self.j_collar * g_c / self.c_collar) / (self.j_pipe * g_p / self.c_pipe)


def build_grid(params: StringParams, length: float, well: WellProfile) -> WellGrid:
    """Discretise a well of measured depth `length` [m] on `well`'s inclination profile."""
    bha_len = params.bha.length
    if not (math.isfinite(length) and length > bha_len):
        raise InputError(f"length {length} m must be finite and longer than the BHA ({bha_len} m)")
    if length > well.max_depth:
        raise InputError(
            f"length {length} m is beyond the survey {well.name!r}, which covers "
            f"0–{well.max_depth:g} m"
        )
    num = params.numerics
    opts = params.options
    mat = params.material
    lc = bha_len
    lp = length - lc
    n_pipe = round_half_away(num.n_cells * lp / length)
    n_collar = num.n_cells - n_pipe
    if n_pipe < 2 or n_collar < 2:
        raise InputError(
            f"n_cells {num.n_cells} leaves {n_pipe} pipe and {n_collar} collar cells for "
            f"L = {length} m; each section needs at least 2"
        )
    dx_pipe, dx_collar = lp / n_pipe, lc / n_collar
    c_pipe, c_collar = params.c_pipe, params.c_collar
    n_sub = math.ceil(num.dt_out / min(num.cfl * dx_pipe / c_pipe, num.cfl * dx_collar / c_collar))
    dt = num.dt_out / n_sub

    if opts.profile_grid == "nodes":
        x = np.concatenate([np.linspace(0.0, lp, n_pipe), lp + np.linspace(0.0, lc, n_collar)])
    else:
        x = np.concatenate(
            [(np.arange(n_pipe) + 0.5) * dx_pipe, lp + (np.arange(n_collar) + 0.5) * dx_collar]
        )
    theta = well.inclination(x)
    pipe = np.arange(num.n_cells) < n_pipe
    area = np.where(pipe, params.pipe.area, params.bha.area)
    r_o = np.where(pipe, params.pipe.outer_radius, params.bha.outer_radius)
    # Reference order of the product: μs·g·sin(θ)·ρ·A·r_o (μs applied by the caller).
    fs_unit = mat.gravity * np.sin(theta) * mat.density * area * r_o
    j_pipe, j_collar = params.j_pipe, params.j_collar
    if opts.damping == "reference":
        damp = dt * num.kt  # source Δt·k_t(α+β): rate 2 k_t Δt, grid dependent (quirk)
    else:
        damp = opts.damping_rate / 2  # source k·ω = (k/2)(α+β)
    return WellGrid(
        length=float(length),
        lp=lp,
        lc=lc,
        n_pipe=n_pipe,
        n_collar=n_collar,
        dx_pipe=dx_pipe,
        dx_collar=dx_collar,
        c_pipe=c_pipe,
        c_collar=c_collar,
        n_sub=n_sub,
        dt=dt,
        x=x,
        theta=theta,
        fs_unit=fs_unit,
        j=np.where(pipe, j_pipe, j_collar),
        shear_modulus=np.where(pipe, mat.shear_modulus_pipe, mat.shear_modulus_collar),
        wave_speed=np.where(pipe, c_pipe, c_collar),
        dx=np.where(pipe, dx_pipe, dx_collar),
        damp=damp,
        j_pipe=j_pipe,
        j_collar=j_collar,
        density=mat.density,
    )


def interpolation_weights(nodes: np.ndarray, depths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear-interpolation stencil of `depths` on a node grid (which may repeat x = Lp).

    Returns `(index, weight)` so that value = (1 − w)·v[index] + w·v[index + 1]; a depth on a
    node gets weight 0 (exact node value), the collar side at the repeated Lp node.
    """
    depths = np.asarray(depths, dtype=float)
    if depths.size and (depths.min() < nodes[0] or depths.max() > nodes[-1]):
        raise InputError(
            f"requested depths span {depths.min():g}–{depths.max():g} m, outside the string "
            f"0–{nodes[-1]:g} m"
        )
    index = np.clip(np.searchsorted(nodes, depths, side="right") - 1, 0, nodes.size - 2)
    span = nodes[index + 1] - nodes[index]
    weight = np.where(span > 0, (depths - nodes[index]) / np.where(span > 0, span, 1.0), 0.0)
    return index.astype(np.int64), weight
