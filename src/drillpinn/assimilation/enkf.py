"""Joint state and friction estimation by an ensemble Kalman filter on the project's simulator.

Model: every ensemble member is one kernel well (`EnsembleStepper`) with its own friction.
Augmented state of a member:

    z = (α(x), β(x), ω_TD, log μs, logit(μk/μs))

so 0 < μk < μs holds for every member by construction. Two formulations (docs/assimilation.md):

- "speed_input" (default): each member's top drive follows the measured ω_TD (interpolated to
  the simulator's 100 Hz) through a stiff PI without set-point lag; the observation is the
  torque each member needed, averaged over each surface interval, against the measured τ_m.
  Turning its top as the rig did, a member's torque differs from the rig's by the difference
  of the string's surface torque τ(t, 0), which carries the friction.
- "torque_input": the measured τ_m drives every member open loop; the observation is ω_TD at
  each surface sample (I_TD dω_TD/dt = τ_m − τ(t, 0) again ties it to the surface torque).

Either way the observations of a whole interval Δ are regressed on the state at its end (an
asynchronous EnKF, Sakov, Evensen & Bertino 2010).

Analysis every Δ (stochastic EnKF with perturbed observations, Evensen 2009): the forecast
anomalies are inflated by `inflation`, the gain K = C_zy (C_yy + R)⁻¹ with R = σ²I, each member
moves by K (d + ε − y_j), ε ~ N(0, R); then the parameters take a random-walk step of
`param_jitter` (the model error that keeps their spread from collapsing).
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields, replace

import numpy as np

from drillpinn.assimilation.stepper import EnsembleStepper
from drillpinn.config import SimulateConfig
from drillpinn.errors import InputError
from drillpinn.sim.simulate import StringState
from drillpinn.sim.well import WellProfile, resolve_well

# bounds of the transformed parameters after an update: μs ∈ [0.01, 3], μk/μs ∈ [0.0025, 0.9975]
_LOG_MU_S = (np.log(0.01), np.log(3.0))
_LOGIT_RATIO = (-6.0, 6.0)


@dataclass(frozen=True)
class EnKFSettings:
    """The filter's settings (defaults: the choice of docs/assimilation.md).

    Attributes:
        n_members: ensemble size per well.
        update_s: time between analyses Δ [s], a multiple of the surface sample interval.
        formulation: "speed_input" (each member's top drive follows the measured ω_TD; the
            observation is the torque that needed, against the measured τ_m, averaged over each
            surface interval) or "torque_input" (the measured τ_m drives every member open loop;
            the observation is ω_TD at each surface sample).
        obs_std: "torque_input": std of the ω_TD observation error σ [rad/s] (it also absorbs
            the torque's interpolation and the model's errors).
        torque_obs_std: "speed_input": std of the torque observation error [N m].
        track_gain: "speed_input": the tracking controller's kp as a fraction of I_TD/Δt_out
            (1 would close the speed error in one 0.01-s step).
        track_ti_s: "speed_input": its integral time kp/ki [s].
        inflation: multiplicative inflation of the forecast anomalies (≥ 1).
        param_jitter: random-walk std of (log μs, logit μk/μs) per analysis.
        prior_mu_s, prior_log_mu_s_std: prior median of μs and std of log μs.
        prior_ratio, prior_logit_ratio_std: prior median of μk/μs and std of its logit.
        twist_std: relative spread of the initial twist (the steady-rotation profile scaled to
            the first measured torque).
        speed_std: spread of the initial speed deviation at the bit, relative to the first
            measured speed (it grows linearly with depth from zero at the top).
        update_string: whether the analysis corrects α, β along the string (else only ω_TD and
            the friction).
        n_cells: the filter model's cell count (None: that of the simulate config).
        localise_mu_s: update μs only in a well where a member has a stuck cell (|ω| < ω_c)
            at the start or the end of the interval: elsewhere μs does not act on the
            observations, so its sampled correlation with them is noise (a localisation of the
            gain in the sense of covariance localisation); its random walk pauses there too.
    """

    n_members: int = 32
    update_s: float = 0.5
    formulation: str = "speed_input"
    obs_std: float = 0.05
    torque_obs_std: float = 3000.0
    track_gain: float = 0.5
    track_ti_s: float = 0.05
    inflation: float = 1.02
    param_jitter: float = 0.01
    prior_mu_s: float = 0.4
    prior_log_mu_s_std: float = 0.35
    prior_ratio: float = 0.6
    prior_logit_ratio_std: float = 0.7
    twist_std: float = 0.2
    speed_std: float = 0.5
    update_string: bool = True
    n_cells: int | None = None
    localise_mu_s: bool = True

    def __post_init__(self) -> None:
        if self.n_members < 2:
            raise InputError(f"n_members is {self.n_members}; an ensemble needs at least 2")
        if self.n_cells is not None and self.n_cells < 10:
            raise InputError(f"n_cells is {self.n_cells}; need at least 10")
        if self.inflation < 1.0:
            raise InputError(f"inflation is {self.inflation}; must be >= 1")
        if self.formulation not in ("speed_input", "torque_input"):
            raise InputError(
                f"formulation is {self.formulation!r}; allowed: speed_input, torque_input"
            )
        if not 0 < self.prior_ratio < 1:
            raise InputError(f"prior_ratio is {self.prior_ratio}; must lie in (0, 1)")
        for f in fields(self):
            value = getattr(self, f.name)
            positive = ("update_s", "obs_std", "torque_obs_std", "track_gain", "track_ti_s")
            if f.name in (*positive, "prior_mu_s") and not value > 0:
                raise InputError(f"{f.name} is {value}; must be > 0")
            if isinstance(value, float) and not (np.isfinite(value) and value >= 0):
                raise InputError(f"{f.name} is {value}; must be finite and >= 0")


@dataclass(frozen=True)
class MuPrior:
    """A per-well prior of the friction (e.g. a network's estimate): mean and std of (μk, μs),
    each (well, 2)."""

    mean: np.ndarray
    std: np.ndarray


@dataclass(frozen=True)
class AssimilationResult:
    """Output of `assimilate`.

    Attributes:
        mu, mu_std: ensemble mean and std of (μk, μs) after the last analysis, (well, 2).
        t_update: analysis times (update,) [s], relative to the window's start.
        mu_history: ensemble mean of (μk, μs) after each analysis, (well, update, 2).
        omega, tau: ensemble-mean fields at the label times and depths,
            (well, label_time, depth) float32 [rad/s], [N m]: the analysis at analysis times,
            the forecast in between (the filter's causal estimate).
        t_label: (label_time,) [s]. x_label: (well, depth) [m].
        cost_s: wall time of the call [s].
    """

    mu: np.ndarray
    mu_std: np.ndarray
    t_update: np.ndarray
    mu_history: np.ndarray
    omega: np.ndarray
    tau: np.ndarray
    t_label: np.ndarray
    x_label: np.ndarray
    cost_s: float


def to_physical(theta: np.ndarray) -> np.ndarray:
    """(…, 2) (log μs, logit μk/μs) → (…, 2) (μk, μs)."""
    mu_s = np.exp(theta[..., 0])
    ratio = 1.0 / (1.0 + np.exp(-theta[..., 1]))
    return np.stack([ratio * mu_s, mu_s], axis=-1)


def to_transformed(mu: np.ndarray) -> np.ndarray:
    """(…, 2) (μk, μs), 0 < μk < μs → (…, 2) (log μs, logit μk/μs)."""
    ratio = mu[..., 0] / mu[..., 1]
    return np.stack([np.log(mu[..., 1]), np.log(ratio / (1.0 - ratio))], axis=-1)


def prior_ensemble(
    settings: EnKFSettings, n_wells: int, rng: np.random.Generator, prior: MuPrior | None = None
) -> np.ndarray:
    """(well, member, 2) transformed parameters drawn from the prior (Gaussian in log μs and
    logit μk/μs; a `MuPrior`'s std is carried over to that space to first order)."""
    shape = (n_wells, settings.n_members)
    if prior is None:
        mean = np.array([np.log(settings.prior_mu_s), _logit(settings.prior_ratio)])
        std = np.array([settings.prior_log_mu_s_std, settings.prior_logit_ratio_std])
        mean, std = np.broadcast_to(mean, (n_wells, 2)), np.broadcast_to(std, (n_wells, 2))
    else:
        mean, std = _prior_moments(prior, n_wells)
    return mean[:, None, :] + std[:, None, :] * rng.standard_normal((*shape, 2))


def _logit(p: float) -> float:
    return float(np.log(p / (1.0 - p)))


def _prior_moments(prior: MuPrior, n_wells: int) -> tuple[np.ndarray, np.ndarray]:
    mean = np.asarray(prior.mean, dtype=float).reshape(n_wells, 2)
    std = np.asarray(prior.std, dtype=float).reshape(n_wells, 2)
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(std)) and np.all(std >= 0)):
        raise InputError("the prior's mean and std must be finite, the std >= 0")
    mean_k, mean_s = mean[:, 0], mean[:, 1]
    if not (np.all(mean_k > 0) and np.all(mean_k < mean_s)):
        raise InputError("the prior mean needs 0 < mu_k < mu_s for every well")
    ratio = mean_k / mean_s
    rel = np.sqrt((std[:, 0] / mean_k) ** 2 + (std[:, 1] / mean_s) ** 2)  # of μk/μs
    theta_std = np.stack([std[:, 1] / mean_s, rel / (1.0 - ratio)], axis=-1)
    return to_transformed(mean), theta_std


def initial_strings(
    stepper: EnsembleStepper,
    omega0: np.ndarray,
    tau0: np.ndarray,
    settings: EnKFSettings,
    rng: np.random.Generator,
) -> StringState:
    """Members' start state for a window that need not start from rest.

    Each string turns at the first measured speed ω0 plus a deviation that grows linearly to
    ω0·u at the bit (u ~ N(0, speed_std)), twisted by the steady-rotation torque profile (the
    friction integral from the bit up, whose shape does not depend on μ) scaled to the first
    measured motor torque τ0 (I_TD ω̇_TD ≈ 0) times s ~ N(1, twist_std). From rest (ω0 = τ0 = 0)
    every member is at rest and untwisted.
    """
    n_m = stepper.n_members
    alpha = np.empty((stepper.n_total, stepper.n_cells))
    beta = np.empty_like(alpha)
    omega_td = np.repeat(np.asarray(omega0, dtype=float), n_m)
    for i, g in enumerate(stepper.grids):
        load = np.cumsum((g.fs_unit * g.dx)[::-1])[::-1]  # friction from each cell to the bit
        shape = load / load[0]
        depth = g.x / g.length
        u = settings.speed_std * rng.standard_normal(n_m)
        s = 1.0 + settings.twist_std * rng.standard_normal(n_m)
        omega = omega0[i] * (1.0 + u[:, None] * depth[None, :])
        tau = tau0[i] * s[:, None] * shape[None, :]
        half_f = tau / (2.0 * stepper.tau_scale[i * n_m])  # α − β = τ / tau_scale
        rows = slice(i * n_m, (i + 1) * n_m)
        alpha[rows], beta[rows] = omega + half_f, omega - half_f
    zeros = np.zeros(stepper.n_total)
    return StringState(alpha, beta, omega_td, zeros, zeros.copy())


def analyse(
    z: np.ndarray,
    y: np.ndarray,
    d: np.ndarray,
    obs_std: float,
    inflation: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """One stochastic EnKF analysis per well.

    Args:
        z: forecast augmented states (well, member, state).
        y: predicted observations (well, member, obs).
        d: measurements (well, obs).
        obs_std: observation error std σ (R = σ² I).
        inflation: factor on the forecast anomalies of z and y.
        rng: draws the observation perturbations.

    Returns:
        the analysis states (well, member, state).
    """
    n_m = z.shape[1]
    z_mean = z.mean(axis=1, keepdims=True)
    y_mean = y.mean(axis=1, keepdims=True)
    a = inflation * (z - z_mean)  # (well, member, state)
    b = inflation * (y - y_mean)  # (well, member, obs)
    z_f = z_mean + a
    y_f = y_mean + b
    c_yy = np.einsum("wmi,wmj->wij", b, b) / (n_m - 1)
    c_yy += obs_std**2 * np.eye(y.shape[2])
    innovation = d[:, None, :] + obs_std * rng.standard_normal(y.shape) - y_f  # (w, m, obs)
    # z_a = z_f + C_zy C_yy⁻¹ (d + ε − y) with C_zy = aᵀb/(N−1): solve first, the state is long
    weights = np.linalg.solve(c_yy, np.swapaxes(innovation, 1, 2))  # (well, obs, member)
    coef = np.einsum("wmo,wok->wmk", b, weights) / (n_m - 1)  # (well, member_a, member_k)
    return z_f + np.einsum("wmk,wms->wks", coef, a)


def _check_inputs(surface, t_surface, lengths, dt_out, update_s) -> tuple[int, int]:
    """Return (steps per surface sample, surface samples per analysis); raise InputError."""
    if surface.ndim != 3 or surface.shape[2] != 2:
        raise InputError(f"surface must be (well, time, 2), got shape {surface.shape}")
    if surface.shape[0] != lengths.size:
        raise InputError(f"surface holds {surface.shape[0]} wells but lengths {lengths.size}")
    if surface.shape[1] < 2 or t_surface.shape != (surface.shape[1],):
        raise InputError(f"t_surface must be (time,) = ({surface.shape[1]},) with time >= 2")
    if not np.all(np.isfinite(surface)):
        raise InputError("surface holds non-finite values")
    dt_s = np.diff(t_surface)
    stride = round(float(dt_s[0]) / dt_out)
    if stride < 1 or np.any(np.abs(dt_s - stride * dt_out) > 1e-9):
        raise InputError(f"t_surface must be evenly spaced by a multiple of {dt_out} s")
    per_update = round(update_s / (stride * dt_out))
    if per_update < 1 or abs(per_update * stride * dt_out - update_s) > 1e-9:
        raise InputError(
            f"update_s = {update_s} must be a multiple of the surface interval {stride * dt_out} s"
        )
    return stride, per_update


def assimilate(
    surface: np.ndarray,
    t_surface: np.ndarray,
    lengths: np.ndarray,
    sim_cfg: SimulateConfig,
    settings: EnKFSettings,
    seed: int,
    *,
    t_label: np.ndarray | None = None,
    x_label: np.ndarray | None = None,
    prior: MuPrior | None = None,
    omega_c: float | np.ndarray | None = None,
    wells: WellProfile | Sequence[WellProfile] | None = None,
    on_progress: Callable[[float], None] | None = None,
) -> AssimilationResult:
    """Estimate (μk, μs) and the fields of each well from its surface record by the EnKF.

    Args:
        surface: (well, time, 2) ω_TD [rad/s], τ_m [N m] at evenly spaced times.
        t_surface: (time,) [s]; the window may start anywhere (times are taken relative to its
            first sample) and need not start from rest.
        lengths: L per well (well,) [m].
        sim_cfg: the simulator's configuration (string, well survey, variant, ω_c, cells).
        settings: the filter's settings.
        seed: seeds every draw (prior, initial strings, observation perturbations, jitter).
        t_label: field times [s] relative to the window's start, multiples of 0.01 s within it
            (default: none).
        x_label: field depths (well, depth) [m] (default: none).
        prior: per-well friction prior (a network's estimate for the hybrid); default the
            settings' prior.
        omega_c: each well's stick/slip threshold [rad/s] if known; default `sim_cfg.omega_c`.
        wells: each well's survey (or one for all); default `sim_cfg.well`.
        on_progress: called after every analysis with the fraction of the window done (a
            progress bar's hook).
    """
    start = time.perf_counter()
    surface = np.asarray(surface, dtype=float)
    t_surface = np.asarray(t_surface, dtype=float)
    lengths = np.asarray(lengths, dtype=float).reshape(-1)
    params = sim_cfg.string_params()
    if settings.n_cells is not None:
        params = replace(params, numerics=replace(params.numerics, n_cells=settings.n_cells))
    dt_out = params.numerics.dt_out
    stride, per_update = _check_inputs(surface, t_surface, lengths, dt_out, settings.update_s)
    n_w, n_s = surface.shape[:2]
    t_rel = t_surface - t_surface[0]
    t_label = np.zeros(0) if t_label is None else np.asarray(t_label, dtype=float)
    label_steps = np.rint(t_label / dt_out).astype(np.int64)
    n_steps = (n_s - 1) * stride
    if t_label.size and (
        np.any(np.abs(label_steps * dt_out - t_label) > 1e-9)
        or label_steps.min() < 0
        or label_steps.max() > n_steps
    ):
        raise InputError(f"t_label must be multiples of {dt_out} s within the window")
    if x_label is None:
        x_label = np.zeros((n_w, 0))
    x_label = np.asarray(x_label, dtype=float).reshape(n_w, -1)
    wc = np.broadcast_to(np.asarray(sim_cfg.omega_c if omega_c is None else omega_c), (n_w,))
    if not np.all(np.asarray(wc) > 0):
        raise InputError("omega_c must be > 0")
    stepper = EnsembleStepper(
        params,
        resolve_well(sim_cfg.well) if wells is None else wells,
        lengths,
        settings.n_members,
        wc,
        x_label if x_label.shape[1] else None,
    )
    rng = np.random.default_rng(seed)
    theta = prior_ensemble(settings, n_w, rng, prior)
    stepper.set_state(initial_strings(stepper, surface[:, 0, 0], surface[:, 0, 1], settings, rng))
    t_steps = np.arange(n_steps + 1) * dt_out
    torque = np.stack([np.interp(t_steps, t_rel, surface[i, :, 1]) for i in range(n_w)])
    n_m, n_x = settings.n_members, max(x_label.shape[1], 1)
    omega = np.full((n_w, t_label.size, x_label.shape[1]), np.nan, dtype=np.float32)
    tau = np.full_like(omega, np.nan)
    speed = np.stack([np.interp(t_steps, t_rel, surface[i, :, 0]) for i in range(n_w)])
    tracking = settings.formulation == "speed_input"
    kp = settings.track_gain * params.top_drive.inertia / dt_out
    ki = kp / settings.track_ti_s
    if tracking:  # the controller starts from the measured torque
        stepper.set_integral(np.repeat(surface[:, 0, 1], settings.n_members) / ki)
    bounds = [*range(0, n_s - 1, per_update), n_s - 1]
    history = []
    stuck_start = _stuck(stepper, wc)
    for a, b in itertools.pairwise(bounds):
        k0, k1 = a * stride, b * stride
        mu = to_physical(theta).reshape(-1, 2)
        stepper.set_friction(mu[:, 1], mu[:, 0])
        inside = np.flatnonzero((label_steps >= k0) & (label_steps < k1))
        if tracking:  # the torque at step k aims at the measured speed of step k + 1
            out = stepper.track(speed[:, k0 + 1 : k1 + 1], kp, ki, label_steps[inside] - k0)
            y = out.tau_m.reshape(n_w, n_m, -1, stride).mean(axis=-1)
            d = torque[:, k0:k1].reshape(n_w, -1, stride).mean(axis=-1)
            obs_std = settings.torque_obs_std
        else:
            out = stepper.advance(torque[:, k0:k1], label_steps[inside] - k0)
            y = out.omega_td[:, stride::stride].reshape(n_w, n_m, -1)
            d = surface[:, a + 1 : b + 1, 0]
            obs_std = settings.obs_std
        if inside.size and x_label.shape[1]:
            shape = (n_w, n_m, inside.size, n_x)
            omega[:, inside] = out.omega.reshape(shape).mean(axis=1)
            tau[:, inside] = out.tau.reshape(shape).mean(axis=1)
        stuck_end = _stuck(stepper, wc)
        theta = _update(stepper, theta, y, d, obs_std, settings, rng, stuck_start | stuck_end)
        stuck_start = _stuck(stepper, wc)
        history.append(to_physical(theta).mean(axis=1))
        if on_progress is not None:
            on_progress(b / (n_s - 1))
    last = np.flatnonzero(label_steps == n_steps)
    if last.size and x_label.shape[1]:
        w_end, t_end = stepper.sample_fields()
        omega[:, last] = w_end.reshape(n_w, n_m, 1, n_x).mean(axis=1)
        tau[:, last] = t_end.reshape(n_w, n_m, 1, n_x).mean(axis=1)
    mu_members = to_physical(theta)
    return AssimilationResult(
        mu=mu_members.mean(axis=1),
        mu_std=mu_members.std(axis=1, ddof=1),
        t_update=t_rel[bounds[1:]],
        mu_history=np.stack(history, axis=1),
        omega=omega,
        tau=tau,
        t_label=t_label,
        x_label=x_label,
        cost_s=time.perf_counter() - start,
    )


def _stuck(stepper: EnsembleStepper, omega_c: np.ndarray) -> np.ndarray:
    """(well,) whether any member of the well has a cell turning slower than ω_c now."""
    state = stepper.get_state()
    speed = 0.5 * np.abs(state.alpha + state.beta)  # cell speeds (member, cell) [rad/s]
    slow = (speed < np.repeat(np.asarray(omega_c, dtype=float), stepper.n_members)[:, None]).any(
        axis=1
    )
    return slow.reshape(-1, stepper.n_members).any(axis=1)


def _update(
    stepper: EnsembleStepper,
    theta: np.ndarray,
    y: np.ndarray,
    d: np.ndarray,
    obs_std: float,
    settings: EnKFSettings,
    rng: np.random.Generator,
    stuck: np.ndarray | None = None,
) -> np.ndarray:
    """Analyse the stepper's state and the parameters `theta` (well, member, 2) in place of the
    stepper's state; return the updated parameters after their random-walk step. With
    `settings.localise_mu_s`, log μs keeps its forecast in the wells where `stuck` (well,) is
    False."""
    n_w, n_m = theta.shape[:2]
    state = stepper.get_state()
    n_c = stepper.n_cells
    parts = [state.omega_td.reshape(n_w, n_m, 1), theta]
    if settings.update_string:
        parts = [state.alpha.reshape(n_w, n_m, n_c), state.beta.reshape(n_w, n_m, n_c), *parts]
    z = analyse(np.concatenate(parts, axis=2), y, d, obs_std, settings.inflation, rng)
    forecast = theta
    theta = z[..., -2:] + settings.param_jitter * rng.standard_normal(theta.shape)
    if settings.localise_mu_s and stuck is not None and not stuck.all():
        # where no member sticks, μs keeps its forecast and μk its analysis: the ratio is
        # re-expressed for the kept μs (clipped below to μk < μs)
        free = ~stuck
        mu_k = to_physical(theta[free])[..., 0]
        log_mu_s = forecast[free][..., 0]
        ratio = np.clip(mu_k / np.exp(log_mu_s), 1e-6, 1 - 1e-6)
        theta[free] = np.stack([log_mu_s, np.log(ratio / (1 - ratio))], axis=-1)
    theta[..., 0] = np.clip(theta[..., 0], *_LOG_MU_S)
    theta[..., 1] = np.clip(theta[..., 1], *_LOGIT_RATIO)
    alpha, beta = state.alpha, state.beta
    if settings.update_string:
        alpha = z[..., :n_c].reshape(-1, n_c)
        beta = z[..., n_c : 2 * n_c].reshape(-1, n_c)
    omega_td = z[..., -3].reshape(-1)
    stepper.set_state(StringState(alpha, beta, omega_td, state.omega_sp, state.integral))
    return theta
