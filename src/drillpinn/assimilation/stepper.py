"""A batched stepper for an ensemble: the kernel's inputs prepared once, advanced interval by
interval under an open-loop motor torque.

`simulate()` builds one grid per well on every call; a filter that advances wells × members
every Δ = 0.5 s would rebuild it hundreds of times a window. This stepper builds one grid per
*well*, shares it between that well's members, and only rewrites each member's friction
(μs, μk/μs) before an interval. It calls the same kernel (`sim.kernel.run_batch`) with the same
per-well scalars as `simulate()`, so an interval here is the same arithmetic as a `simulate()`
call started from the same state (tests/assimilation/test_stepper.py).

Time convention (the simulator's): a call of `m` outer steps from the state at t_0 applies
τ_m[k] over [t_k, t_k + Δt_out), k = 0 … m−1, records ω_TD(t_k) for k = 0 … m−1 and leaves the
state at t_m.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drillpinn.errors import InputError
from drillpinn.sim import kernel
from drillpinn.sim.grid import build_grid, interpolation_weights
from drillpinn.sim.params import StringParams
from drillpinn.sim.simulate import SimulationDiverged, StringState, _well_scalars
from drillpinn.sim.well import WellProfile, per_well_profiles


@dataclass(frozen=True)
class Interval:
    """What one interval of `EnsembleStepper.advance` returns.

    Attributes:
        omega_td: top-drive speed ω_TD(t_k), k = 0 … m (the last is the end state), (member, m+1)
            [rad/s].
        tau_m: motor torque applied over [t_k, t_k + Δt_out), k = 0 … m−1, (member, m) [N m]
            (the open-loop input, or what the tracking controller applied).
        omega, tau: fields at the requested local steps and the stepper's depths,
            (member, field_time, depth) float32 [rad/s], [N m].
    """

    omega_td: np.ndarray
    tau_m: np.ndarray
    omega: np.ndarray
    tau: np.ndarray


class EnsembleStepper:
    """`n_members` copies of each well, advanced together by the fast kernel.

    Member i·n_members + j is member j of well i. The state is held here (`state`) and
    advanced in place by `advance`; `set_state` and `set_friction` replace it between intervals.

    Args:
        params: the string and numerics (one cell count for every well).
        well: the inclination profile of every well, or one per well.
        lengths: L of each well (well,) [m].
        n_members: members per well.
        omega_c: each well's stick/slip threshold (well,) [rad/s].
        depths: where fields are sampled, (well, depth) [m], or None (no fields).
    """

    def __init__(
        self,
        params: StringParams,
        well: WellProfile | Sequence[WellProfile],
        lengths: np.ndarray,
        n_members: int,
        omega_c: np.ndarray,
        depths: np.ndarray | None = None,
    ) -> None:
        lengths = np.asarray(lengths, dtype=float).reshape(-1)
        omega_c = np.broadcast_to(np.asarray(omega_c, dtype=float), lengths.shape)
        if n_members < 1:
            raise InputError(f"n_members is {n_members}; need at least 1")
        self.params = params
        self.n_members = n_members
        wells = per_well_profiles(well, lengths.size)
        self.grids = [build_grid(params, float(L), w) for L, w in zip(lengths, wells, strict=True)]
        self.n_cells = self.grids[0].n_cells
        rep = n_members
        td = params.top_drive
        # n_steps (W_NSTEPS) and the friction columns are rewritten before every interval
        rows = [
            _well_scalars(params, g, 1.0, 1.0, 1, True, wc, td.kp, td.ki)
            for g, wc in zip(self.grids, omega_c, strict=True)
        ]
        self.wp = np.repeat(np.stack(rows), rep, axis=0)
        self.cp = np.array(
            [
                td.setpoint_time_constant / params.numerics.dt_out,
                params.numerics.dt_out,
                float(params.options.kinetic_friction == "clipped"),
            ]
        )
        self.fs_unit = np.repeat(np.stack([g.fs_unit for g in self.grids]), rep, axis=0)
        self.fs = self.fs_unit.copy()
        self.tau_scale = np.repeat(
            np.stack([g.j * g.shear_modulus / (2 * g.wave_speed) for g in self.grids]), rep, 0
        )
        if depths is None:
            depths = np.zeros((lengths.size, 1))
        depths = np.asarray(depths, dtype=float).reshape(lengths.size, -1)
        stencils = [interpolation_weights(g.x, d) for g, d in zip(self.grids, depths, strict=True)]
        self.x_idx = np.repeat(np.stack([s[0] for s in stencils]), rep, axis=0)
        self.x_w = np.repeat(np.stack([s[1] for s in stencils]), rep, axis=0)
        n = self.n_total
        self._alpha = np.zeros((n, self.n_cells))
        self._beta = np.zeros((n, self.n_cells))
        self._ctrl = np.zeros((n, 3))

    @property
    def n_total(self) -> int:
        """Kernel wells: wells × members."""
        return self.wp.shape[0]

    def set_friction(self, mu_s: np.ndarray, mu_k: np.ndarray) -> None:
        """Each member's friction, (wells × members,), 0 < μk ≤ μs."""
        mu_s = np.asarray(mu_s, dtype=float).reshape(self.n_total)
        mu_k = np.asarray(mu_k, dtype=float).reshape(self.n_total)
        if not (np.all(mu_s > 0) and np.all(mu_k > 0) and np.all(mu_k <= mu_s)):
            raise InputError("every member needs 0 < mu_k <= mu_s")
        self.fs = mu_s[:, None] * self.fs_unit
        self.wp[:, kernel.W_FRAT] = mu_k / mu_s

    def set_state(self, state: StringState) -> None:
        """Replace the state of every member (a copy is kept)."""
        if state.alpha.shape != (self.n_total, self.n_cells):
            raise InputError(
                f"the state holds {state.alpha.shape} invariants; need "
                f"({self.n_total}, {self.n_cells})"
            )
        self._alpha = np.array(state.alpha, dtype=float)
        self._beta = np.array(state.beta, dtype=float)
        self._ctrl = state.controller()

    def get_state(self) -> StringState:
        return StringState.from_arrays(self._alpha.copy(), self._beta.copy(), self._ctrl)

    def advance(self, tau_m: np.ndarray, field_steps: np.ndarray | None = None) -> Interval:
        """Advance every member by m = tau_m.shape[-1] outer steps under the open-loop torque.

        Args:
            tau_m: motor torque per step, (member, m) or (well, m) shared by a well's members [N m].
            field_steps: local steps 0 … m−1 at which fields are sampled (field_time,), or None.
        """
        self.wp[:, kernel.W_OPENLOOP] = 1.0
        return self._run(self._per_member(tau_m), np.zeros((self.n_total, 1)), field_steps)

    def track(
        self, speed: np.ndarray, kp: float, ki: float, field_steps: np.ndarray | None = None
    ) -> Interval:
        """Advance every member by m = speed.shape[-1] outer steps with its top drive made to
        follow `speed` [rad/s] (member, m) or (well, m): the kernel's PI controller with gains
        kp, ki and no set-point lag, whose target at step k is speed[k]. The torque it needed
        comes back as `Interval.tau_m`."""
        self.wp[:, kernel.W_OPENLOOP] = 0.0
        self.wp[:, kernel.W_KP] = kp
        self.wp[:, kernel.W_KI] = ki
        speed = self._per_member(speed)
        cp = self.cp.copy()
        cp[kernel.C_SPDIV] = 1.0  # ω_sp = target at once: the filter's tracking, not a driller
        return self._run(np.zeros((self.n_total, 1)), speed, field_steps, cp)

    def set_integral(self, integral: np.ndarray) -> None:
        """Replace the controller's integral state (member,) [rad]."""
        self._ctrl[:, kernel.S_INTEGRAL] = np.asarray(integral, dtype=float).reshape(self.n_total)

    def _per_member(self, values: np.ndarray) -> np.ndarray:
        values = np.asarray(values, dtype=float)
        if values.shape[0] != self.n_total:
            values = np.repeat(values, self.n_members, axis=0)
        return np.ascontiguousarray(values)

    def _run(self, tau_m, target, field_steps, cp=None) -> Interval:
        m = max(tau_m.shape[-1], target.shape[-1])
        steps = np.zeros(0, np.int64) if field_steps is None else np.asarray(field_steps)
        steps = np.ascontiguousarray(
            np.broadcast_to(steps.astype(np.int64), (self.n_total, steps.size))
        )
        self.wp[:, kernel.W_NSTEPS] = m
        n, nx = self.n_total, self.x_idx.shape[1]
        out_w = np.empty((n, m))
        out_tau = np.empty((n, m))
        out_sp = np.empty((n, m))
        f_w = np.full((n, steps.shape[1], nx), np.nan, dtype=np.float32)
        f_tau = np.full((n, steps.shape[1], nx), np.nan, dtype=np.float32)
        fail = np.full(n, -1, dtype=np.int64)
        kernel.run_batch(
            self.wp,
            self.cp if cp is None else cp,
            self.fs,
            self._alpha,
            self._beta,
            self._ctrl,
            target,
            tau_m,
            steps,
            self.x_idx,
            self.x_w,
            self.tau_scale,
            out_w,
            out_tau,
            out_sp,
            f_w,
            f_tau,
            fail,
        )
        if np.any(fail >= 0):
            raise SimulationDiverged(
                f"ensemble member {int(np.argmax(fail >= 0))} turned non-finite"
            )
        omega_td = np.concatenate([out_w, self._ctrl[:, kernel.S_OMEGA_TD, None]], axis=1)
        return Interval(omega_td, out_tau, f_w, f_tau)

    def sample_fields(self) -> tuple[np.ndarray, np.ndarray]:
        """ω, τ of the current state at the stepper's depths, (member, depth) [rad/s], [N m]."""
        rows = np.arange(self.n_total)[:, None]
        i, w = self.x_idx, self.x_w
        a, b = self._alpha, self._beta
        omega = (1 - w) * 0.5 * (a[rows, i] + b[rows, i]) + w * 0.5 * (
            a[rows, i + 1] + b[rows, i + 1]
        )
        t0 = self.tau_scale[rows, i] * (a[rows, i] - b[rows, i])
        t1 = self.tau_scale[rows, i + 1] * (a[rows, i + 1] - b[rows, i + 1])
        return omega, (1 - w) * t0 + w * t1
