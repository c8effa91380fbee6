"""Batched simulation: many wells (different L, μs, μk, RPM targets or schedules, ω_c, PI gains,
durations, start states) in one call."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from drillpinn.errors import InputError
from drillpinn.sim import kernel
from drillpinn.sim.grid import WellGrid, build_grid, interpolation_weights
from drillpinn.sim.params import StringParams
from drillpinn.sim.well import WellProfile, per_well_profiles


class SimulationDiverged(RuntimeError):
    """A well's state turned non-finite."""


@dataclass(frozen=True)
class StringState:
    """The state of a batch of strings and their top drives, where a run starts or ends.

    Attributes:
        alpha, beta: Riemann invariants per cell (well, cell) [rad/s].
        omega_td: top-drive speed (well,) [rad/s].
        omega_sp: the PI controller's set-point (well,) [rad/s].
        integral: the integral of its speed error (well,) [rad].
    """

    alpha: np.ndarray
    beta: np.ndarray
    omega_td: np.ndarray
    omega_sp: np.ndarray
    integral: np.ndarray

    @classmethod
    def at_rest(cls, n_wells: int, n_cells: int) -> StringState:
        """Every string at rest and untwisted, the controller reset (the reference's start)."""
        zeros = np.zeros(n_wells)
        return cls(np.zeros((n_wells, n_cells)), np.zeros((n_wells, n_cells)), zeros, zeros, zeros)

    @property
    def n_wells(self) -> int:
        return int(self.alpha.shape[0])

    def controller(self) -> np.ndarray:
        """(well, 3) ω_TD, ω_sp, integral in the kernel's column order."""
        out = np.empty((self.n_wells, 3))
        out[:, kernel.S_OMEGA_TD] = self.omega_td
        out[:, kernel.S_OMEGA_SP] = self.omega_sp
        out[:, kernel.S_INTEGRAL] = self.integral
        return out

    @classmethod
    def from_arrays(cls, alpha: np.ndarray, beta: np.ndarray, ctrl: np.ndarray) -> StringState:
        return cls(
            alpha,
            beta,
            ctrl[:, kernel.S_OMEGA_TD].copy(),
            ctrl[:, kernel.S_OMEGA_SP].copy(),
            ctrl[:, kernel.S_INTEGRAL].copy(),
        )


@dataclass(frozen=True)
class SimulationResult:
    """Output of `simulate`. Times beyond a well's own duration are NaN.

    Attributes:
        t: outer-step times (time,) [s], t_k = k Δt_out.
        omega_td: top-drive speed at t_k (well, time) [rad/s].
        tau_m: motor torque computed at t_k, applied over [t_k, t_k + Δt_out) (well, time) [N m].
        omega_sp: PI set-point (well, time) [rad/s].
        t_field: field sample times (field_time,) [s], or (well, field_time) when each well was
            sampled at its own times.
        x: field sample depths (well, depth) [m].
        omega, tau: fields (well, field_time, depth), float32 [rad/s], [N m].
        n_sub: inner steps per outer step (well,).
        n_cells: cells of every well's grid.
        final: each well's state after its last step (a start state for a next run).
    """

    t: np.ndarray
    omega_td: np.ndarray
    tau_m: np.ndarray
    omega_sp: np.ndarray
    t_field: np.ndarray
    x: np.ndarray
    omega: np.ndarray
    tau: np.ndarray
    n_sub: np.ndarray
    n_cells: int
    final: StringState

    @property
    def cell_updates(self) -> int:
        """Cells × inner steps advanced, summed over wells (the work measure of benchmarks)."""
        steps = np.sum(np.isfinite(self.omega_td), axis=1)
        return int(np.sum(steps * self.n_sub)) * self.n_cells


def _as_batch(name: str, value: float | np.ndarray, n: int) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    if not np.all(np.isfinite(arr)):
        bad = int(np.argmax(~np.isfinite(arr)))
        raise InputError(f"{name} of well {bad} is {arr[bad]}; must be finite")
    return arr


def steps_for(duration: float, dt_out: float) -> int:
    """Number of outer samples t_0 … t_end for a duration that is a multiple of Δt_out."""
    n = round(duration / dt_out)
    if not math.isclose(n * dt_out, duration, rel_tol=1e-9, abs_tol=1e-12):
        raise InputError(f"duration {duration} s must be a multiple of dt_out = {dt_out} s")
    return n + 1


def validate_wells(lengths, mu_s, mu_k, rpm, duration) -> None:
    """Raise InputError naming the first bad value (arrays of one entry per well; `rpm` may
    be a schedule (well, time), checked at every step)."""
    rpm = np.min(np.asarray(rpm).reshape(len(lengths), -1), axis=1)
    for name, arr, low in (
        ("mu_s", mu_s, 0.0),
        ("mu_k", mu_k, 0.0),
        ("rpm", rpm, 0.0),
        ("duration", duration, 0.0),
        ("length", lengths, 0.0),
    ):
        if np.any(arr <= low):
            bad = int(np.argmax(arr <= low))
            raise InputError(f"{name} of well {bad} is {arr[bad]}; must be > {low:g}")
    if np.any(mu_k > mu_s):
        bad = int(np.argmax(mu_k > mu_s))
        raise InputError(
            f"mu_k {mu_k[bad]} of well {bad} exceeds mu_s {mu_s[bad]}; need mu_k <= mu_s"
        )


def simulate(
    params: StringParams,
    well: WellProfile | Sequence[WellProfile],
    lengths: float | np.ndarray,
    mu_s: float | np.ndarray,
    mu_k: float | np.ndarray,
    rpm: float | np.ndarray = 60.0,
    duration: float | np.ndarray = 100.0,
    t_field: np.ndarray | None = None,
    depths: np.ndarray | None = None,
    motor_torque: np.ndarray | None = None,
    chunk_size: int = 64,
    on_progress: Callable[[int], None] | None = None,
    *,
    omega_c: float | np.ndarray | None = None,
    kp: float | np.ndarray | None = None,
    ki: float | np.ndarray | None = None,
    initial: StringState | None = None,
) -> SimulationResult:
    """Simulate a batch of wells with the fast kernel, from rest unless `initial` is given.

    Args:
        well: the inclination profile of every well, or one per well.
        lengths, mu_s, mu_k, duration: per well (scalars broadcast). L [m], duration [s]
            (a multiple of Δt_out).
        rpm: RPM target per well (scalar or (well,)), or a set-point schedule (well, time) of
            one target per outer step, its last value held beyond its end.
        t_field: field sample times [s], multiples of Δt_out, shared (field_time,) or per well
            (well, field_time); default every 0.1 s.
        depths: field sample depths (well, depth) [m]; default every cell node (needs equal
            cell counts, always true for one `StringParams`).
        motor_torque: prescribed τ_m (well, time) [N m] instead of the PI controller.
        chunk_size: wells per kernel call; `on_progress(n)` is called after each chunk.
        omega_c, kp, ki: each well's stick/slip threshold [rad/s] and PI gains [N m s/rad],
            [N m/rad] (scalar or (well,)); default those of `params`.
        initial: the state each well starts from (default `StringState.at_rest`).
    """
    rpm_arr = np.asarray(rpm, dtype=float)
    schedule = rpm_arr.ndim == 2
    td = params.top_drive
    per_well = {
        "length": lengths,
        "mu_s": mu_s,
        "mu_k": mu_k,
        "duration": duration,
        "omega_c": params.omega_c if omega_c is None else omega_c,
        "kp": td.kp if kp is None else kp,
        "ki": td.ki if ki is None else ki,
    }
    sizes = [int(np.size(v)) for v in per_well.values()]
    n = max([*sizes, rpm_arr.shape[0] if schedule else int(np.size(rpm_arr))])
    batch = {name: _as_batch(name, v, n) for name, v in per_well.items()}
    lengths, mu_s, mu_k, duration = (batch[k] for k in ("length", "mu_s", "mu_k", "duration"))
    if schedule:
        if rpm_arr.shape[0] != n or not np.all(np.isfinite(rpm_arr)):
            raise InputError(f"an rpm schedule must be finite and of shape ({n}, time)")
        targets = rpm_arr * 2 * np.pi / 60
    else:
        rpm_arr = _as_batch("rpm", rpm_arr, n)
        targets = (rpm_arr * 2 * np.pi / 60)[:, None]
    validate_wells(lengths, mu_s, mu_k, rpm_arr, duration)
    for name in ("omega_c", "kp", "ki"):
        if np.any(batch[name] <= 0):
            bad = int(np.argmax(batch[name] <= 0))
            raise InputError(f"{name} of well {bad} is {batch[name][bad]}; must be > 0")
    dt_out = params.numerics.dt_out
    n_steps = np.array([steps_for(d, dt_out) for d in duration])
    n_max = int(n_steps.max())
    wells = per_well_profiles(well, n)
    grids = [build_grid(params, float(L), w) for L, w in zip(lengths, wells, strict=True)]
    t = np.arange(n_max) * dt_out
    if t_field is None:
        t_field = np.arange(0, n_max, round(0.1 / dt_out)) * dt_out
    t_field = np.asarray(t_field, dtype=float)
    field_steps = np.rint(t_field / dt_out).astype(np.int64)
    if np.any(np.abs(field_steps * dt_out - t_field) > 1e-9) or np.any(
        np.diff(field_steps, axis=-1) <= 0
    ):
        raise InputError(f"t_field must be increasing multiples of dt_out = {dt_out} s")
    if field_steps.ndim == 2:
        if field_steps.shape[0] != n:
            raise InputError(f"per-well t_field needs one row per well ({n}), got {len(t_field)}")
        if field_steps.size and (
            np.any(field_steps[:, 0] < 0) or np.any(field_steps[:, -1] >= n_steps)
        ):
            raise InputError("each well's t_field must lie within its own duration")
    else:
        if field_steps.size and (field_steps[0] < 0 or field_steps[-1] >= n_max):
            raise InputError(f"t_field must lie in [0, {t[-1]:g}] s")
        field_steps = np.broadcast_to(field_steps, (n, field_steps.size))
    n_field = field_steps.shape[1]
    if initial is None:
        initial = StringState.at_rest(n, grids[0].n_cells)
    if initial.n_wells != n or initial.alpha.shape != (n, grids[0].n_cells):
        raise InputError(
            f"the initial state holds {initial.alpha.shape} invariants; need ({n}, "
            f"{grids[0].n_cells}) for {n} wells of {grids[0].n_cells} cells"
        )
    alpha = np.array(initial.alpha, dtype=float)
    beta = np.array(initial.beta, dtype=float)
    ctrl = initial.controller()
    if depths is None:
        depths = np.stack([g.x for g in grids])
        x_idx = np.tile(np.arange(grids[0].n_cells - 1), (n, 1))
        x_idx = np.concatenate([x_idx, x_idx[:, -1:]], axis=1)
        x_w = np.zeros(x_idx.shape)
        x_w[:, -1] = 1.0  # last node = right end of the last stencil
    else:
        depths = np.asarray(depths, dtype=float).reshape(n, -1)
        stencils = [interpolation_weights(g.x, d) for g, d in zip(grids, depths, strict=True)]
        x_idx = np.stack([s[0] for s in stencils])
        x_w = np.stack([s[1] for s in stencils])
    if motor_torque is not None:
        motor_torque = np.asarray(motor_torque, dtype=float).reshape(n, -1)
        if motor_torque.shape[1] < n_max or not np.all(np.isfinite(motor_torque[:, :n_max])):
            raise InputError(f"motor_torque must be finite with at least {n_max} samples a well")

    wp = np.stack(
        [
            _well_scalars(params, g, s, k, ns, motor_torque is not None, wc, p, i)
            for g, s, k, ns, wc, p, i in zip(
                grids,
                mu_s,
                mu_k,
                n_steps,
                batch["omega_c"],
                batch["kp"],
                batch["ki"],
                strict=True,
            )
        ]
    )
    cp = np.array(
        [
            td.setpoint_time_constant / dt_out,
            dt_out,
            float(params.options.kinetic_friction == "clipped"),
        ]
    )
    fs = np.stack([s * g.fs_unit for g, s in zip(grids, mu_s, strict=True)])
    tau_scale = np.stack([g.j * g.shear_modulus / (2 * g.wave_speed) for g in grids])
    tau_open = motor_torque[:, :n_max].copy() if motor_torque is not None else np.zeros((n, 1))

    out_w = np.full((n, n_max), np.nan)
    out_tau = np.full((n, n_max), np.nan)
    out_sp = np.full((n, n_max), np.nan)
    n_x = x_idx.shape[1]
    f_w = np.full((n, n_field, n_x), np.nan, dtype=np.float32)
    f_tau = np.full((n, n_field, n_x), np.nan, dtype=np.float32)
    fail = np.full(n, -1, dtype=np.int64)
    for lo in range(0, n, chunk_size):
        sl = slice(lo, min(lo + chunk_size, n))
        kernel.run_batch(
            wp[sl],
            cp,
            fs[sl],
            alpha[sl],
            beta[sl],
            ctrl[sl],
            targets[sl],
            tau_open[sl] if motor_torque is not None else tau_open[:1].repeat(sl.stop - lo, 0),
            np.ascontiguousarray(field_steps[sl]),
            x_idx[sl],
            x_w[sl],
            tau_scale[sl],
            out_w[sl],
            out_tau[sl],
            out_sp[sl],
            f_w[sl],
            f_tau[sl],
            fail[sl],
        )
        bad = np.flatnonzero(fail[sl] >= 0)
        if bad.size:
            i = lo + int(bad[0])
            raise SimulationDiverged(
                f"well {i} (L={lengths[i]:g} m, mu_s={mu_s[i]:g}, mu_k={mu_k[i]:g}, "
                f"rpm={np.max(rpm_arr[i]):g}) turned non-finite at t = {fail[i] * dt_out:.2f} s"
            )
        if on_progress is not None:
            on_progress(sl.stop - lo)
    return SimulationResult(
        t,
        out_w,
        out_tau,
        out_sp,
        t_field,
        depths,
        f_w,
        f_tau,
        np.array([g.n_sub for g in grids]),
        params.numerics.n_cells,
        StringState.from_arrays(alpha, beta, ctrl),
    )


def _well_scalars(
    params: StringParams,
    g: WellGrid,
    mu_s: float,
    mu_k: float,
    n_steps: int,
    open_loop: bool,
    omega_c: float,
    kp: float,
    ki: float,
) -> np.ndarray:
    row = np.zeros(kernel.N_WELL_SCALARS)
    row[kernel.W_NPIPE] = g.n_pipe
    row[kernel.W_NSUB] = g.n_sub
    row[kernel.W_DT] = g.dt
    row[kernel.W_LAMP] = g.c_pipe * g.dt / g.dx_pipe
    row[kernel.W_LAMC] = g.c_collar * g.dt / g.dx_collar
    row[kernel.W_DAMP] = g.damp
    row[kernel.W_JRHOP] = g.j_pipe * g.density
    row[kernel.W_JRHOC] = g.j_collar * g.density
    row[kernel.W_Z] = g.impedance_ratio
    row[kernel.W_TAUP] = g.j_pipe * g.shear_modulus[0] / (2 * g.c_pipe)
    row[kernel.W_TAUC] = g.j_collar * g.shear_modulus[-1] / (2 * g.c_collar)
    row[kernel.W_TDGAIN] = g.dt / params.top_drive.inertia
    row[kernel.W_FRAT] = mu_k / mu_s
    row[kernel.W_NSTEPS] = n_steps
    row[kernel.W_OPENLOOP] = float(open_loop)
    row[kernel.W_OMEGA_C] = omega_c
    row[kernel.W_KP] = kp
    row[kernel.W_KI] = ki
    return row
