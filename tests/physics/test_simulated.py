"""The torch residuals vanish on the simulator's own trajectory: sim and loss cannot drift apart.

One stick-slip run (default reference `StringParams`, wellB, L = 3000 m, μs = 0.5, μk = 0.3,
60 RPM, PI top drive) is recorded every Δt_out = 0.01 s at every node over 10–20 s. Derivatives
are central differences of the stored fields: in t over ±0.01 s, in x over ±Δx of the cell's
section (the scheme's cell width; the stored node depths only look coefficients up). Points are
dropped where a stencil crosses the section interface, touches the ends, or mixes stick
(|ω| < ω_c) and slip, because there the fields are not differentiable.

Why the thresholds. Even an exact restatement leaves a residual: the upwind scheme adds numerical
diffusion D ≈ cΔx(1 − λ)/2 ≈ 300 m²/s, and a wave moves 28 m (≈ 9 cells) per 0.01-s sample, so
the time difference smears fronts that the space difference resolves. Measured (median |r| over
the median of the term's leading part): compatibility 0.048, momentum in slip 0.011 (collar
0.019); top drive 6e-5 of τ_m; bit 0.0017 τ_ref (the last stored torque is a cell centre, Δx/2
above the bit). Sampling at 1 ms instead shrinks the mean squares ~100× (`test_finer_sampling_
shrinks_residuals`), so what remains is differencing, not a model mismatch. Bounds sit 2–3× above
the measured values; each defect a drifted simulator or loss would carry (torque level, a time
lag, a wrong μk, the κ = 1 collar) raises its term by well over 5×.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from drillpinn.physics import (
    FieldSample,
    PhysicalFields,
    Scales,
    SectionCoefficients,
    StringProfile,
    compat_residual,
    momentum_residual,
    physics_loss,
    to_normalised,
)
from drillpinn.physics.analytic import steady_rotation
from drillpinn.sim.grid import WellGrid, build_grid
from drillpinn.sim.params import NumericsParams, StringParams
from drillpinn.sim.simulate import simulate
from drillpinn.sim.well import wellB

LENGTH, MU_S, MU_K, RPM = 3000.0, 0.5, 0.3, 60.0
WINDOW = (10.0, 20.0)  # [s]; stick-slip is developed after ~10 s
MU = torch.tensor([[MU_K, MU_S]], dtype=torch.float64)
TWICE_MU_K = MU * torch.tensor([2.0, 1.0], dtype=torch.float64)
LAG = 5  # samples of the "ω late by 0.05 s" perturbation


@dataclasses.dataclass(frozen=True)
class Run:
    """One simulated window; fields are (time, cell), signals (time,)."""

    params: StringParams
    grid: WellGrid
    profile: StringProfile
    scales: Scales
    coef: SectionCoefficients  # at every stored (time, node), flattened to (1, time·cell)
    omega: np.ndarray  # [rad/s]
    tau: np.ndarray  # [N m]
    omega_td: np.ndarray  # ω at x = 0
    tau_m: np.ndarray  # applied over [t_k, t_k + Δt_out)
    tau_m_prev: np.ndarray  # τ_m of the step before


def _simulate(params: StringParams, window: tuple[float, float]) -> Run:
    dt = params.numerics.dt_out
    k0, k1 = (round(t / dt) for t in window)
    t_field = np.arange(k0, k1 + 1) * dt
    res = simulate(params, wellB(), LENGTH, MU_S, MU_K, RPM, duration=window[1], t_field=t_field)
    profile = StringProfile.from_params(params, LENGTH, wellB())
    grid = build_grid(params, LENGTH, wellB())
    x = torch.as_tensor(np.tile(grid.x, (t_field.size, 1))).reshape(1, -1)
    return Run(
        params=params,
        grid=grid,
        profile=profile,
        scales=Scales.for_profile(profile, duration=window[1] - window[0], rpm=RPM),
        coef=profile.at(x),
        omega=res.omega[0].astype(float),
        tau=res.tau[0].astype(float),
        omega_td=res.omega_td[0, k0 : k1 + 1],
        tau_m=res.tau_m[0, k0 : k1 + 1],
        tau_m_prev=res.tau_m[0, k0 - 1 : k1],
    )


@pytest.fixture(scope="module")
def run() -> Run:
    return _simulate(StringParams(), WINDOW)


@pytest.fixture(scope="module")
def base(run: Run) -> dict:
    """Residuals of the unperturbed run."""
    return _interior(run, run.omega, run.tau)


def _d_dt(a: np.ndarray, dt: float) -> np.ndarray:
    out = np.full_like(a, np.nan)
    out[1:-1] = (a[2:] - a[:-2]) / (2 * dt)
    return out


def _d_dx(a: np.ndarray, grid: WellGrid) -> np.ndarray:
    out = np.full_like(a, np.nan)
    out[:, 1:-1] = (a[:, 2:] - a[:, :-2]) / (2 * grid.dx[1:-1])
    out[:, grid.n_pipe - 1 : grid.n_pipe + 1] = np.nan  # stencils across x = Lp
    return out


def _one_regime(slip: np.ndarray) -> np.ndarray:
    """True where the 5-point (t ± 1, x ± 1) stencil is all stick or all slip."""
    ok = np.zeros_like(slip)
    c = slip[1:-1, 1:-1]
    ok[1:-1, 1:-1] = (
        (c == slip[:-2, 1:-1])
        & (c == slip[2:, 1:-1])
        & (c == slip[1:-1, :-2])
        & (c == slip[1:-1, 2:])
    )
    return ok


def _fields(run: Run, omega: np.ndarray, tau: np.ndarray) -> PhysicalFields:
    """Finite-difference fields flattened to (1, time·cell)."""
    dt = run.params.numerics.dt_out

    def flat(a: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(a).reshape(1, -1)

    return PhysicalFields(
        omega=flat(omega),
        tau=flat(tau),
        omega_t=flat(_d_dt(omega, dt)),
        tau_t=flat(_d_dt(tau, dt)),
        omega_x=flat(_d_dx(omega, run.grid)),
        tau_x=flat(_d_dx(tau, run.grid)),
    )


def _interior(run: Run, omega: np.ndarray, tau: np.ndarray, mu=MU, kappa=None) -> dict:
    """Dimensionless interior residuals (time, cell), their leading terms and point masks.

    `kappa` (1, time·cell) replaces the torque-gradient coefficient (the κ = 1 perturbation).
    """
    f = _fields(run, omega, tau)
    coef = run.coef if kappa is None else dataclasses.replace(run.coef, kappa=kappa)
    s, shape = run.scales, omega.shape
    rc = compat_residual(f, coef, s).reshape(shape).numpy()
    rm = momentum_residual(f, coef, mu, run.profile.omega_c, s).reshape(shape).numpy()
    compat_term = f.tau_t / (coef.jg * (s.omega_ref / s.length)[:, None])
    grad_term = coef.kappa * f.tau_x / s.momentum[:, None]
    slip = np.abs(run.omega) >= run.params.omega_c  # the regime of the unperturbed run
    valid = _one_regime(slip) & np.isfinite(rc) & np.isfinite(rm)
    return {
        "compat": rc,
        "momentum": rm,
        "compat_term": compat_term.reshape(shape).numpy(),
        "grad_term": grad_term.reshape(shape).numpy(),
        "valid": valid,
        "slip": valid & slip,
        "stick": valid & ~slip,
        "collar_slip": valid & slip & (np.arange(shape[1]) >= run.grid.n_pipe),
    }


def _top(run: Run, tau: np.ndarray) -> np.ndarray:
    """(I_TD ω_TD' − (τ_m − τ(0)))/τ_ref, τ_m averaged over the ±Δt_out stencil, (time − 2,)."""
    omega_t = _d_dt(run.omega_td, run.params.numerics.dt_out)
    tau_m = 0.5 * (run.tau_m_prev + run.tau_m)
    r = run.params.top_drive.inertia * omega_t - (tau_m - tau[:, 0])
    return r[1:-1] / run.scales.tau_ref.item()


def _lagged(a: np.ndarray) -> np.ndarray:
    """The field 0.05 s late; its first LAG rows wrap around and are masked by `_after_lag`."""
    return np.roll(a, LAG, axis=0)


def _after_lag(mask: np.ndarray) -> np.ndarray:
    """`mask` without the rows whose time stencil reaches the wrapped rows of `_lagged`."""
    out = mask.copy()
    out[: LAG + 1] = False
    return out


def _median(a: np.ndarray, mask: np.ndarray | None = None) -> float:
    return float(np.median(np.abs(a if mask is None else a[mask])))


def test_mask_keeps_most_points(base):
    assert base["valid"].mean() > 0.95  # measured 0.98
    assert 0.1 < base["stick"].sum() / base["valid"].sum() < 0.5  # both regimes: measured 0.23


def test_compatibility_small_on_simulation(base):
    ratio = _median(base["compat"], base["valid"]) / _median(base["compat_term"], base["valid"])
    assert ratio < 0.12  # measured 0.048


def test_momentum_small_on_simulation(base):
    slip, collar = base["slip"], base["collar_slip"]
    assert _median(base["momentum"], slip) / _median(base["grad_term"], slip) < 0.03  # 0.011
    # The heavy, stiff collar sees the most diffusion: measured 0.019.
    assert _median(base["momentum"], collar) / _median(base["grad_term"], collar) < 0.05
    # Inside the friction cone nearly every stuck point has no excess at all (measured 2.3 %).
    assert np.mean(base["momentum"][base["stick"]] > 0.02) < 0.05


def test_boundaries_small_on_simulation(run):
    tau_m_size = np.median(np.abs(run.tau_m)) / run.scales.tau_ref.item()
    assert _median(_top(run, run.tau)) < 1e-3 * tau_m_size  # measured 6e-5
    assert _median(run.tau[:, -1]) / run.scales.tau_ref.item() < 0.005  # measured 0.0017


@pytest.mark.parametrize(
    ("name", "term", "mask", "factor"),
    [
        ("tau_x1.2", "momentum", "slip", 10),  # measured 19×
        ("omega_lag_0.05s", "compat", "valid", 10),  # 23×
        ("omega_lag_0.05s", "momentum", "slip", 10),  # 33×
        ("mu_k_x2", "momentum", "slip", 30),  # 98×
    ],
)
def test_interior_perturbations_are_detected(run, base, name, term, mask, factor):
    omega, tau, mu = run.omega, run.tau, MU
    if name == "tau_x1.2":
        tau = 1.2 * tau
    elif name == "omega_lag_0.05s":
        omega = _lagged(omega)
    else:
        mu = TWICE_MU_K
    bad = _interior(run, omega, tau, mu)
    keep = base[mask] & _after_lag(base[mask])
    ratio = _median(bad[term], keep) / _median(base[term], keep)
    assert ratio > factor


def test_collar_needs_the_simulators_kappa(run, base):
    """κ = 1 (the physical collar) is a 10 % bias on the collar's torque gradient.

    The bias is systematic while the differencing error is not, so the signed mean of
    sign(ω)·r over the collar's slip points separates them: measured 5e-4 against −0.38.
    """
    mask = base["collar_slip"]
    sign = np.sign(run.omega[mask])
    unit = _interior(run, run.omega, run.tau, kappa=torch.ones_like(run.coef.kappa))
    bias = float(np.mean(base["momentum"][mask] * sign))
    wrong = float(np.mean(unit["momentum"][mask] * sign))
    assert abs(bias) < 0.005 * _median(base["grad_term"], mask)
    assert abs(wrong) > 100 * abs(bias)


def test_boundary_perturbations_are_detected(run):
    base = _median(_top(run, run.tau))
    assert _median(_top(run, 1.2 * run.tau)) > 100 * base  # measured 3000×
    offset = run.tau + 0.02 * run.scales.tau_ref.item()
    assert _median(offset[:, -1]) > 5 * _median(run.tau[:, -1])  # measured 12×


def _rows(run: Run, rows: slice) -> Run:
    """The run restricted to the stored times `rows` (a shorter window)."""
    n_t, n_x = run.omega.shape
    coef = SectionCoefficients(
        **{
            k.name: getattr(run.coef, k.name).reshape(n_t, n_x)[rows].reshape(1, -1)
            for k in dataclasses.fields(run.coef)
        }
    )
    return dataclasses.replace(
        run,
        coef=coef,
        omega=run.omega[rows],
        tau=run.tau[rows],
        omega_td=run.omega_td[rows],
        tau_m=run.tau_m[rows],
        tau_m_prev=run.tau_m_prev[rows],
    )


def _losses(run: Run, keep: torch.Tensor, omega: np.ndarray, tau: np.ndarray, mu=MU) -> dict:
    """physics_loss through the normalised path, on interior points `keep` (flat indices)."""
    f = _fields(run, omega, tau)
    f = PhysicalFields(**{k.name: getattr(f, k.name)[:, keep] for k in dataclasses.fields(f)})
    s, dt = run.scales, run.params.numerics.dt_out
    x_hat = torch.as_tensor(np.tile(run.grid.x / LENGTH, (omega.shape[0], 1))).reshape(1, -1)
    top = PhysicalFields(
        omega=torch.as_tensor(run.omega_td[None, 1:-1]),
        tau=torch.as_tensor(tau[None, 1:-1, 0]),
        omega_t=torch.as_tensor(_d_dt(run.omega_td, dt)[None, 1:-1]),
        tau_t=torch.zeros(1, omega.shape[0] - 2, dtype=torch.float64),
    )
    bit = PhysicalFields(
        omega=torch.as_tensor(omega[None, :, -1]), tau=torch.as_tensor(tau[None, :, -1])
    )
    values, d_dt, d_dx = to_normalised(f, s)
    top_values, top_d_dt, _ = to_normalised(top, s)
    bit_values, _, _ = to_normalised(bit, s)
    losses = physics_loss(
        run.profile,
        s,
        mu,
        FieldSample(x_hat[:, keep], values, d_dt, d_dx),
        top=FieldSample(torch.zeros_like(top.tau), top_values, top_d_dt),
        tau_m_top=torch.as_tensor(0.5 * (run.tau_m_prev + run.tau_m)[None, 1:-1]),
        bit=FieldSample(torch.ones_like(bit.tau), bit_values),
    )
    return {k: v.item() for k, v in losses.items()}


def test_physics_loss_separates_simulated_from_perturbed(run):
    """Mean squares are dominated by fronts, yet each term still jumps > 10× on its defect.

    On the first 4 s of the window (a break-away and slip), every 4th valid interior point.
    """
    sub = _rows(run, slice(0, 401))
    valid = _interior(sub, sub.omega, sub.tau)["valid"]
    keep = torch.as_tensor(np.flatnonzero(_after_lag(valid))[::4])
    sim = _losses(sub, keep, sub.omega, sub.tau)
    # measured here: pde_compat 1.5, pde_momentum 0.040, bc_top 1.4e-6, bc_bit 1.5e-5 (the
    # window opens with a break-away; over all of 10–20 s: 0.91, 0.017, 8e-7, 7e-6)
    assert sim["pde_momentum"] < 0.1 and sim["bc_top"] < 1e-5 and sim["bc_bit"] < 1e-4
    lag = _losses(sub, keep, _lagged(sub.omega), sub.tau)
    assert lag["pde_compat"] > 10 * sim["pde_compat"]  # measured 65×
    assert lag["pde_momentum"] > 10 * sim["pde_momentum"]  # 40×
    wrong_mu = _losses(sub, keep, sub.omega, sub.tau, TWICE_MU_K)
    assert wrong_mu["pde_momentum"] > 10 * sim["pde_momentum"]  # 17×
    scaled = _losses(sub, keep, sub.omega, 1.2 * sub.tau)
    assert scaled["bc_top"] > 100 * sim["bc_top"]  # 24000×
    offset = _losses(sub, keep, sub.omega, sub.tau + 0.02 * sub.scales.tau_ref.item())
    assert offset["bc_bit"] > 10 * sim["bc_bit"]  # 36×


def test_finer_sampling_shrinks_residuals(base):
    """Sampled every 1 ms (same inner step: n_sub 10 → 1), the mean squares drop ~100×.

    Shows the residual left at 10 ms is differencing error, not a mismatch between the model the
    simulator solves and the one the loss states.
    """
    params = StringParams(numerics=NumericsParams(dt_out=0.001))
    fine = _simulate(params, (18.0, 19.0))
    assert fine.grid.dt == build_grid(StringParams(), LENGTH, wellB()).dt
    r = _interior(fine, fine.omega, fine.tau)
    valid, slip = r["valid"], r["slip"]
    assert np.mean(r["compat"][valid] ** 2) < 0.1 * np.mean(base["compat"][base["valid"]] ** 2)
    coarse_momentum = np.mean(base["momentum"][base["slip"]] ** 2)
    assert np.mean(r["momentum"][slip] ** 2) < 0.1 * coarse_momentum


def test_steady_rotation_matches_simulator():
    """Above stick-slip (300 RPM) the simulated torque is the κ-corrected ∫(F_k + Jρkω)/κ."""
    params = StringParams()
    t_field = np.arange(5000, 6001) * params.numerics.dt_out  # last 10 s of 60 s
    res = simulate(params, wellB(), LENGTH, MU_S, MU_K, 300.0, duration=60.0, t_field=t_field)
    tau_sim = res.tau[0].mean(axis=0)
    omega = float(res.omega[0].mean())
    profile = StringProfile.from_params(params, LENGTH, wellB())
    x = torch.as_tensor(res.x)
    tau = steady_rotation(x, profile, MU, omega).tau[0].numpy()
    physical = dataclasses.replace(profile, c_collar=torch.sqrt(profile.g_collar / profile.density))
    tau_kappa_1 = steady_rotation(x, physical, MU, omega).tau[0].numpy()
    scale = tau_sim[0]
    assert np.max(np.abs(tau_sim - tau)) / scale < 0.015  # measured 0.0066 (still settling)
    assert np.max(np.abs(tau_sim - tau_kappa_1)) / scale > 0.04  # measured 0.050
