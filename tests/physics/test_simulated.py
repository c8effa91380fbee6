"""The torch residuals vanish on the simulator's own trajectory: sim and loss cannot drift apart.

One stick-slip run (default reference `StringParams`, wellB, L = 3000 m, μs = 0.5, μk = 0.3,
60 RPM, PI top drive) is recorded every Δt_out = 0.01 s at every node over 10–30 s. Derivatives
are central differences of the stored fields: in t over ±0.01 s, in x over ±Δx of the cell's
section (the scheme's cell width; the stored node depths are only used to look coefficients up).
Points are dropped where a stencil crosses the section interface, touches the ends, or mixes
stick (|ω| < ω_c) and slip, because there the fields are not differentiable.

Why the thresholds. Even an exact implementation leaves a residual here: the upwind scheme adds
numerical diffusion D ≈ cΔx(1 − λ)/2 ≈ 300 m²/s to both equations and a wave moves 28 m (≈ 9
cells) per 0.01-s sample, so the time difference smooths fronts that the space difference
resolves. Measured: compatibility ≈ 5 % of its leading term (median), momentum in slip ≈ 1 %, top
drive ≈ 1e-4 of τ_m, bit ≈ 0.2 % of τ_ref (the last stored torque is a cell centre, Δx/2 above the
bit). The bounds below sit 2–3× above that, and every perturbation a drifted simulator or loss
would cause (τ level, a time lag, a wrong μk, the κ = 1 collar) raises its term by far more than 5×.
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
    StringProfile,
    compat_residual,
    momentum_residual,
    physics_loss,
    to_normalised,
)
from drillpinn.physics.analytic import steady_rotation
from drillpinn.sim.grid import WellGrid, build_grid
from drillpinn.sim.params import StringParams
from drillpinn.sim.simulate import simulate
from drillpinn.sim.well import wellB

LENGTH, MU_S, MU_K, RPM = 3000.0, 0.5, 0.3, 60.0
WINDOW = (10.0, 30.0)  # [s]; stick-slip is fully developed after ~10 s
MU = torch.tensor([[MU_K, MU_S]], dtype=torch.float64)


@dataclasses.dataclass(frozen=True)
class Run:
    params: StringParams
    grid: WellGrid
    profile: StringProfile
    scales: Scales
    omega: np.ndarray  # (time, cell) [rad/s]
    tau: np.ndarray  # (time, cell) [N m]
    omega_td: np.ndarray  # (time,) ω at x = 0
    tau_m: np.ndarray  # (time,) applied over [t_k, t_k + Δt_out)
    tau_m_prev: np.ndarray  # (time,) τ_m of the step before


@pytest.fixture(scope="module")
def run() -> Run:
    params = StringParams()
    dt = params.numerics.dt_out
    k0, k1 = (round(t / dt) for t in WINDOW)
    res = simulate(
        params,
        wellB(),
        LENGTH,
        MU_S,
        MU_K,
        RPM,
        duration=WINDOW[1],
        t_field=np.arange(k0, k1 + 1) * dt,
    )
    profile = StringProfile.from_params(params, LENGTH, wellB())
    return Run(
        params=params,
        grid=build_grid(params, LENGTH, wellB()),
        profile=profile,
        scales=Scales.for_profile(profile, duration=WINDOW[1] - WINDOW[0], rpm=RPM),
        omega=res.omega[0].astype(float),
        tau=res.tau[0].astype(float),
        omega_td=res.omega_td[0, k0 : k1 + 1],
        tau_m=res.tau_m[0, k0 : k1 + 1],
        tau_m_prev=res.tau_m[0, k0 - 1 : k1],
    )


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


def _interior(run: Run, omega: np.ndarray, tau: np.ndarray, mu=MU, profile=None) -> dict:
    """Dimensionless interior residuals (time, cell), their leading terms and the valid mask."""
    profile = profile or run.profile
    f = _fields(run, omega, tau)
    x = torch.as_tensor(np.broadcast_to(run.grid.x, omega.shape).copy()).reshape(1, -1)
    coef = profile.at(x)
    s = run.scales
    shape = omega.shape
    rc = compat_residual(f, coef, s).reshape(shape).numpy()
    rm = momentum_residual(f, coef, mu, profile.omega_c, s).reshape(shape).numpy()
    compat_term = (f.tau_t / (coef.jg * (s.omega_ref / s.length)[:, None])).reshape(shape)
    grad_term = (coef.kappa * f.tau_x / s.momentum[:, None]).reshape(shape)
    slip = np.abs(run.omega) >= run.params.omega_c  # the regime of the unperturbed run
    valid = _one_regime(slip) & np.isfinite(rc) & np.isfinite(rm)
    return {
        "compat": rc,
        "momentum": rm,
        "compat_term": compat_term.numpy(),
        "grad_term": grad_term.numpy(),
        "valid": valid,
        "slip": valid & slip,
        "stick": valid & ~slip,
        "collar_slip": valid & slip & (np.arange(shape[1]) >= run.grid.n_pipe),
    }


def _top(run: Run, tau: np.ndarray) -> np.ndarray:
    """(I_TD ω_TD' − (τ_m − τ(0)))/τ_ref with τ_m averaged over the ±Δt_out stencil."""
    dt = run.params.numerics.dt_out
    omega_t = _d_dt(run.omega_td, dt)
    tau_m = 0.5 * (run.tau_m_prev + run.tau_m)
    r = run.params.top_drive.inertia * omega_t - (tau_m - tau[:, 0])
    return r[1:-1] / run.scales.tau_ref.item()


def _median(a: np.ndarray, mask: np.ndarray | None = None) -> float:
    return float(np.median(np.abs(a if mask is None else a[mask])))


def test_mask_keeps_most_points(run):
    r = _interior(run, run.omega, run.tau)
    assert r["valid"].mean() > 0.95
    assert 0.05 < r["stick"].sum() / r["valid"].sum() < 0.5  # both regimes are exercised


def test_compatibility_small_on_simulation(run):
    r = _interior(run, run.omega, run.tau)
    ratio = _median(r["compat"], r["valid"]) / _median(r["compat_term"], r["valid"])
    assert ratio < 0.12  # measured 0.05


def test_momentum_small_on_simulation(run):
    r = _interior(run, run.omega, run.tau)
    slip_ratio = _median(r["momentum"], r["slip"]) / _median(r["grad_term"], r["slip"])
    assert slip_ratio < 0.03  # measured 0.009
    collar = _median(r["momentum"], r["collar_slip"]) / _median(r["grad_term"], r["collar_slip"])
    assert collar < 0.05  # measured 0.016: the stiff, heavy collar sees the most diffusion
    # Inside the friction cone: almost every stuck point has no excess at all.
    assert np.mean(r["momentum"][r["stick"]] > 0.02) < 0.03


def test_boundaries_small_on_simulation(run):
    tau_m_size = np.median(np.abs(run.tau_m)) / run.scales.tau_ref.item()
    assert _median(_top(run, run.tau)) < 1e-3 * tau_m_size  # measured 8e-5
    assert _median(run.tau[:, -1]) / run.scales.tau_ref.item() < 0.005  # measured 0.0017


@pytest.mark.parametrize(
    ("name", "term", "mask"),
    [
        ("tau_x1.2", "momentum", "slip"),
        ("omega_lag_0.05s", "compat", "valid"),
        ("omega_lag_0.05s", "momentum", "slip"),
        ("mu_k_x2", "momentum", "slip"),
        ("kappa_1", "momentum", "collar_slip"),
    ],
)
def test_interior_perturbations_are_detected(run, name, term, mask):
    omega, tau, mu, profile = run.omega, run.tau, MU, run.profile
    if name == "tau_x1.2":
        tau = 1.2 * tau
    elif name == "omega_lag_0.05s":
        omega = np.roll(omega, 5, axis=0)  # the first 5 rows are invalid anyway
    elif name == "mu_k_x2":
        mu = MU * torch.tensor([2.0, 1.0], dtype=torch.float64)
    else:  # the physical collar equation instead of the one the reference code solves
        profile = dataclasses.replace(
            profile, c_collar=torch.sqrt(profile.g_collar / profile.density)
        )
    base = _interior(run, run.omega, run.tau)
    bad = _interior(run, omega, tau, mu, profile)
    ratio = _median(bad[term], base[mask]) / _median(base[term], base[mask])
    assert ratio > 5  # measured 20, 25, 32, 107, 6.1


def test_boundary_perturbations_are_detected(run):
    base = _median(_top(run, run.tau))
    assert _median(_top(run, 1.2 * run.tau)) > 100 * base  # measured 2500×
    offset = run.tau + 0.02 * run.scales.tau_ref.item()
    assert _median(offset[:, -1]) > 5 * _median(run.tau[:, -1])  # measured 12×


def _losses(run: Run, omega: np.ndarray, tau: np.ndarray, mu=MU) -> dict[str, float]:
    """physics_loss through the normalised path, on the valid interior points."""
    r = _interior(run, run.omega, run.tau)
    keep = torch.as_tensor(r["valid"].reshape(-1))
    f = _fields(run, omega, tau)
    f = PhysicalFields(**{k: v[:, keep] for k, v in dataclasses.asdict(f).items()})
    s = run.scales
    x_hat = torch.as_tensor(np.broadcast_to(run.grid.x / LENGTH, omega.shape).reshape(1, -1))
    values, d_dt, d_dx = to_normalised(f, s)
    dt = run.params.numerics.dt_out
    top = PhysicalFields(
        omega=torch.as_tensor(run.omega_td[None, 1:-1]),
        tau=torch.as_tensor(tau[None, 1:-1, 0]),
        omega_t=torch.as_tensor(_d_dt(run.omega_td, dt)[None, 1:-1]),
        tau_t=torch.zeros(1, omega.shape[0] - 2, dtype=torch.float64),
    )
    bit = PhysicalFields(
        omega=torch.as_tensor(omega[None, :, -1]), tau=torch.as_tensor(tau[None, :, -1])
    )
    tv, tt, _ = to_normalised(top, s)
    bv, _, _ = to_normalised(bit, s)
    losses = physics_loss(
        run.profile,
        s,
        mu,
        FieldSample(x_hat[:, keep], values, d_dt, d_dx),
        top=FieldSample(torch.zeros_like(top.tau), tv, tt),
        tau_m_top=torch.as_tensor(0.5 * (run.tau_m_prev + run.tau_m)[None, 1:-1]),
        bit=FieldSample(torch.ones_like(bit.tau), bv),
    )
    return {k: v.item() for k, v in losses.items()}


def test_physics_loss_separates_simulated_from_perturbed(run):
    """Mean squares are front-dominated, yet each term still jumps by > 10× on its defect."""
    base = _losses(run, run.omega, run.tau)
    assert base["bc_top"] < 1e-6 and base["bc_bit"] < 1e-4
    lag = _losses(run, np.roll(run.omega, 5, axis=0), run.tau)
    assert lag["pde_compat"] > 10 * base["pde_compat"]  # measured ≈ 70×
    assert lag["pde_momentum"] > 10 * base["pde_momentum"]
    wrong_mu = _losses(run, run.omega, run.tau, MU * torch.tensor([2.0, 1.0], dtype=torch.float64))
    assert wrong_mu["pde_momentum"] > 10 * base["pde_momentum"]  # measured ≈ 50×
    scaled = _losses(run, run.omega, 1.2 * run.tau)
    assert scaled["bc_top"] > 10 * base["bc_top"]
    offset = _losses(run, run.omega, run.tau + 0.02 * run.scales.tau_ref.item())
    assert offset["bc_bit"] > 10 * base["bc_bit"]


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
    assert np.max(np.abs(tau_sim - tau_kappa_1)) / scale > 0.04  # measured 0.05
