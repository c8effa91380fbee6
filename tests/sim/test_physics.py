"""The scheme against the mathematics of the torsional wave equation, on small grids.

A "uniform string" below gives the BHA section the pipe's cross-section and material (Z = 1,
one wave speed), so the two-section model reduces to one wave equation with
α = ω + c f travelling down and β = ω − c f travelling up. A vertical well has no friction
(F_s ∝ sin θ = 0); damping is switched off with ModelOptions(damping="rate", damping_rate=0).
The top is clamped by a huge top-drive inertia (ω_TD then moves by ~1e-30 rad/s).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from drillpinn.sim.grid import WellGrid, build_grid
from drillpinn.sim.params import (
    BHAParams,
    MaterialParams,
    ModelOptions,
    NumericsParams,
    PipeParams,
    StringParams,
    TopDriveParams,
)
from drillpinn.sim.scheme import SchemeState, inner_step
from drillpinn.sim.simulate import simulate, steps_for
from drillpinn.sim.well import WellProfile

VERTICAL = WellProfile("vertical", (0.0, 5000.0), (0.0, 0.0))
SLANT = WellProfile("slant", (0.0, 5000.0), (60.0, 60.0))
CLAMPED = TopDriveParams(inertia=1e30)
NO_DAMPING = ModelOptions(damping="rate", damping_rate=0.0, jc_extra_pi=False)
CORRECTED_NO_DAMPING = replace(ModelOptions.for_variant("corrected"), damping_rate=0.0)


def uniform_string(
    n_cells: int,
    collar_length: float,
    *,
    wave_speed: float | None = None,
    cfl: float = 0.99,
    dt_out: float = 0.01,
    top_drive: TopDriveParams = CLAMPED,
    collar_diameters: tuple[float, float] | None = None,
) -> StringParams:
    """Pipe all the way down, no damping. `wave_speed` sets G = ρ c² (exact for c = 2^k);
    `collar_diameters` (OD, ID) gives the lower section another cross-section, same material."""
    pipe = PipeParams()
    od, idm = collar_diameters or (2 * pipe.outer_radius, 2 * pipe.inner_radius)
    density = 7850.0
    shear = density * wave_speed**2 if wave_speed else 61e9
    return StringParams(
        bha=BHAParams(components=((collar_length, od, idm),), length=collar_length),
        material=MaterialParams(density, shear_modulus_pipe=shear, shear_modulus_collar=shear),
        top_drive=top_drive,
        numerics=NumericsParams(n_cells=n_cells, dt_out=dt_out, cfl=cfl),
        options=NO_DAMPING,
    )


def bump(x: np.ndarray, start: float, width: float) -> np.ndarray:
    """sin⁴ pulse on (start, start + width), exactly zero outside (C³ smooth)."""
    s = (x - start) / width
    return np.where((s > 0) & (s < 1), np.sin(np.pi * np.clip(s, 0, 1)) ** 4, 0.0)


def advance(state: SchemeState, grid: WellGrid, params: StringParams, steps: int, fs=None):
    """`steps` inner steps with zero motor torque (and no friction unless `fs` is given)."""
    fs = np.zeros(grid.n_cells) if fs is None else fs
    for _ in range(steps):
        inner_step(state, 0.0, grid, fs, 1.0, params)


def energy(state: SchemeState, grid: WellGrid, params: StringParams) -> float:
    """Σ ½(Jρ ω² + τ²/(JG)) Δx + ½ I_TD ω_TD² [J]."""
    omega, tau = state.omega(), state.torque(grid)
    string = 0.5 * (grid.j * grid.density * omega**2 + tau**2 / (grid.j * grid.shear_modulus))
    return float(np.sum(string * grid.dx) + 0.5 * params.top_drive.inertia * state.omega_td**2)


# c = 2048 m/s, Δx = 2 m, Δt_out = 2^-7 s: c Δt/Δx = 1 exactly with 8 sub-steps (all dyadic).
CFL_ONE = {"wave_speed": 2048.0, "cfl": 1.0, "dt_out": 2.0**-7}


def cfl_one_grid(**kwargs) -> tuple[StringParams, WellGrid]:
    params = uniform_string(64, 32.0, **CFL_ONE, **kwargs)
    grid = build_grid(params, 128.0, VERTICAL)
    assert grid.n_sub == 8 and grid.dx_pipe == grid.dx_collar == 2.0
    assert grid.c_pipe * grid.dt / grid.dx_pipe == 1.0
    return params, grid


# ---------------------------------------------------------------- d'Alembert at CFL 1


def test_downward_pulse_moves_exactly_one_cell_per_step_at_cfl_one():
    params, grid = cfl_one_grid()
    assert grid.impedance_ratio == pytest.approx(1.0, abs=1e-15)
    alpha0 = bump(np.arange(64.0), 4.0, 16.0)  # crosses the section interface at cell 48
    state = SchemeState(alpha0.copy(), np.zeros(64), 0.0)
    for k in range(1, 41):
        advance(state, grid, params, 1)
        expected = np.concatenate([np.zeros(k), alpha0[:-k]])
        np.testing.assert_allclose(state.alpha, expected, rtol=0, atol=1e-15)
        assert np.max(np.abs(state.beta)) <= 1e-15


def test_free_bit_and_clamped_top_invert_the_string_after_one_round_trip():
    """Free end: β = α (ω doubles, τ = 0); clamped top: α = −β. After 2L/c the pulse is back
    where it started with the opposite sign; after 4L/c the state repeats exactly."""
    params, grid = cfl_one_grid()
    alpha0 = bump(np.arange(64.0), 20.0, 16.0)
    state = SchemeState(alpha0.copy(), np.zeros(64), 0.0)
    advance(state, grid, params, 2 * 64)
    np.testing.assert_allclose(state.alpha, -alpha0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(state.beta, 0.0, rtol=0, atol=1e-14)
    advance(state, grid, params, 2 * 64)
    np.testing.assert_allclose(state.alpha, alpha0, rtol=0, atol=1e-14)


def test_section_interface_transmits_and_reflects_with_the_impedance_ratio():
    """At a J jump (same material and c) continuity of ω and τ gives α_t = 2/(1+Z) α and
    β_r = (1−Z)/(1+Z) α, which carry exactly the incident energy flux."""
    pipe = PipeParams()
    params, grid = cfl_one_grid(collar_diameters=(4 * pipe.outer_radius, 2 * pipe.inner_radius))
    z = grid.impedance_ratio
    assert z == pytest.approx(grid.j_collar / grid.j_pipe, rel=1e-14) and z > 10
    alpha0 = bump(np.arange(64.0), 30.0, 8.0)  # in the pipe (cells 0–47)
    state = SchemeState(alpha0.copy(), np.zeros(64), 0.0)
    e0 = energy(state, grid, params)
    advance(state, grid, params, 18)  # the pulse has wholly met the interface at cell 48
    shift = np.concatenate([np.zeros(18), alpha0[:-18]])
    transmitted = np.where(np.arange(64) >= 48, shift, 0.0)
    mirrored = np.zeros(64)  # the part of the pulse past cell 48, folded back up
    past = np.arange(48, 64)
    mirrored[2 * 48 - 1 - past] = shift[past]
    np.testing.assert_allclose(state.alpha, 2 / (1 + z) * transmitted, rtol=0, atol=1e-14)
    np.testing.assert_allclose(state.beta, (1 - z) / (1 + z) * mirrored, rtol=0, atol=1e-14)
    assert energy(state, grid, params) == pytest.approx(e0, rel=1e-13)


# ------------------------------------------------------------------ convergence order


def test_first_order_convergence_of_a_smooth_travelling_wave():
    """At CFL 1/2 the upwind error of a smooth α pulse halves when Δx and Δt halve."""
    errors = []
    for n in (64, 128, 256):
        params = uniform_string(n, 64.0, **{**CFL_ONE, "cfl": 0.5})
        grid = build_grid(params, 256.0, VERTICAL)
        assert grid.c_pipe * grid.dt / grid.dx_pipe == 0.5
        x = (np.arange(n) + 0.5) * grid.dx_pipe
        state = SchemeState(bump(x, 16.0, 160.0), np.zeros(n), 0.0)
        steps = round(32.0 / (grid.c_pipe * grid.dt))  # travel 32 m, away from both ends
        advance(state, grid, params, steps)
        exact = bump(x - steps * grid.c_pipe * grid.dt, 16.0, 160.0)
        errors.append(np.sum(np.abs(state.alpha - exact)) * grid.dx_pipe)  # L1 [m rad/s]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 1.6) & (ratios < 2.4)), ratios


# ------------------------------------------------------------------------------ energy


def twisted(grid: WellGrid, torque: float) -> SchemeState:
    """At rest with a uniform torque (released at the free bit, where τ must vanish)."""
    c_f = grid.wave_speed * torque / (grid.j * grid.shear_modulus)
    return SchemeState(c_f.copy(), -c_f, 0.0)


def test_energy_is_conserved_at_cfl_one():
    params, grid = cfl_one_grid()
    state = twisted(grid, 1e3)
    energies = [energy(state, grid, params)]
    for _ in range(300):
        advance(state, grid, params, 1)
        energies.append(energy(state, grid, params))
    np.testing.assert_allclose(energies, energies[0], rtol=1e-12)


@pytest.mark.parametrize("string", ["uniform", "two_sections"])
def test_energy_never_increases_without_friction_or_forcing(string):
    """Clamped top, free bit, no friction, damping or motor torque, released from a twist."""
    if string == "uniform":
        params = uniform_string(60, 100.0, cfl=0.5)
    else:  # real BHA, corrected: Z = 21.7 and a wave speed (and CFL number) per section
        numerics = NumericsParams(n_cells=60)
        params = StringParams(numerics=numerics, options=CORRECTED_NO_DAMPING, top_drive=CLAMPED)
    grid = build_grid(params, 1000.0, VERTICAL)
    state = twisted(grid, 10e3)
    energies = [energy(state, grid, params)]
    for _ in range(2000):
        advance(state, grid, params, 1)
        energies.append(energy(state, grid, params))
    rises = np.diff(energies) / energies[0]
    assert np.max(rises) <= 1e-12
    assert energies[-1] < 0.99 * energies[0]  # first-order upwind dissipates (CFL < 1)


def test_free_top_drive_energy_stays_bounded_and_decays():
    """With a free top drive the energy is not strictly monotone: the explicit Euler update of
    ω_TD with the torque of the *updated* first cell (spec §3 step 8, kept to match the
    reference) can add a little energy in one step (~6e-6 of the total here). It stays tiny
    and the total decays; with the top clamped the energy never rises (test above)."""
    params = StringParams(numerics=NumericsParams(n_cells=200), options=CORRECTED_NO_DAMPING)
    grid = build_grid(params, 3000.0, VERTICAL)
    state = twisted(grid, 10e3)
    energies, omega_td = [energy(state, grid, params)], []
    for _ in range(3000):
        advance(state, grid, params, 1)
        energies.append(energy(state, grid, params))
        omega_td.append(state.omega_td)
    rises = np.diff(energies) / energies[0]
    assert np.max(rises) < 5e-5
    assert energies[-1] < 0.99 * energies[0]
    assert np.max(np.abs(omega_td)) > 0.1  # the top drive did take part


# ----------------------------------------------------------------- free–clamped modes


def test_free_clamped_string_rings_at_odd_quarter_wave_frequencies():
    """f_k = (2k − 1) c / (4L): 4 Hz and 12 Hz for c = 2048 m/s, L = 128 m."""
    params = uniform_string(32, 32.0, wave_speed=2048.0, cfl=0.9, dt_out=2.0**-7)
    grid = build_grid(params, 128.0, VERTICAL)
    state = twisted(grid, 1e3)
    duration = 5.0
    bit = []
    for _ in range(round(duration / grid.dt)):
        advance(state, grid, params, 1)
        bit.append(state.omega()[-1])
    assert abs(state.omega_td) < 1e-20  # the top stayed clamped
    spectrum = np.abs(np.fft.rfft(bit - np.mean(bit)))
    freq = np.fft.rfftfreq(len(bit), grid.dt)
    resolution = 1 / duration
    f1, f2 = 2048.0 / (4 * 128.0), 3 * 2048.0 / (4 * 128.0)
    assert abs(freq[np.argmax(spectrum)] - f1) <= resolution
    above = freq > 2 * f1
    assert abs(freq[above][np.argmax(spectrum[above])] - f2) <= resolution


# --------------------------------------------------------- friction: steady rotation


def matched_top_drive() -> TopDriveParams:
    """Proportional gain equal to the pipe impedance J G / c: the top drive absorbs incident
    waves, so without damping the start-up transient leaves instead of ringing for ever."""
    pipe, material = PipeParams(), MaterialParams()
    impedance = pipe.polar_moment * material.shear_modulus_pipe
    impedance /= np.sqrt(material.shear_modulus_pipe / material.density)
    return TopDriveParams(inertia=100.0, kp=impedance, ki=2000.0)


def test_steady_rotation_torque_is_the_integral_of_kinetic_friction():
    """μk = μs (no stick-slip), no damping, 120 RPM: in steady rotation τ_m = Σ F_k Δx.
    (The discrete value is lower by half the first cell's friction: τ_m is the torque of the
    first cell, a first-order boundary effect of 1/(2n) = 0.5 % here.)"""
    params = uniform_string(100, 100.0, top_drive=matched_top_drive())
    grid = build_grid(params, 1000.0, SLANT)
    result = simulate(params, SLANT, 1000.0, 0.3, 0.3, 120.0, 60.0)
    kinetic = np.sum(0.3 * grid.fs_unit * grid.dx)
    tail = result.tau_m[0, -500:]  # last 5 s
    assert np.min(result.omega[0, -100:]) > params.omega_c  # everything slides
    assert np.ptp(tail) < 1e-4 * kinetic  # steady
    assert np.mean(tail) == pytest.approx(kinetic, rel=0.01)
    assert result.omega_td[0, -1] == pytest.approx(120 * 2 * np.pi / 60, rel=1e-5)


@pytest.mark.parametrize("collar_wave_speed", ["pipe", "collar"])
def test_reference_collar_wave_speed_scales_collar_friction_by_gc_over_gp(collar_wave_speed):
    """Quirk made visible: with c = √(Gp/ρ) in the collar (reference) but τ = Jc Gc f, the
    collar advects momentum as if its torque were Jc Gp f, so the steady surface torque is
    Σ_pipe F_k Δx + (Gc/Gp) Σ_collar F_k Δx, 6 % above Σ F_k Δx here. The corrected wave
    speed √(Gc/ρ) restores Σ F_k Δx. Real BHA (Z ≈ 22) keeps ringing: average over 50 s."""
    options = ModelOptions(damping="rate", damping_rate=0.0, collar_wave_speed=collar_wave_speed)
    params = StringParams(
        numerics=NumericsParams(n_cells=100), options=options, top_drive=matched_top_drive()
    )
    grid = build_grid(params, 1000.0, SLANT)
    result = simulate(params, SLANT, 1000.0, 0.3, 0.3, 120.0, 100.0)
    friction = 0.3 * grid.fs_unit * grid.dx
    pipe, collar = np.sum(friction[: grid.n_pipe]), np.sum(friction[grid.n_pipe :])
    mean_torque = np.mean(result.tau_m[0, -5000:])
    assert np.min(result.omega[0, -500:]) > params.omega_c
    gain = 67e9 / 61e9 if collar_wave_speed == "pipe" else 1.0
    assert mean_torque == pytest.approx(pipe + gain * collar, rel=0.01)
    if collar_wave_speed == "pipe":
        assert mean_torque > 1.04 * (pipe + collar)


# ----------------------------------------------------------- friction: break-away


def ramp_and_hold(level: float, ramp: float, duration: float) -> np.ndarray:
    t = np.arange(steps_for(duration, 0.01)) * 0.01
    return level * np.clip(t / ramp, 0.0, 1.0)


def break_away_run(n_cells: int, fraction: float):
    """Uniform string on a 60° tangent, μk = μs (moving parts keep the static level), motor
    torque ramped over 20 s to `fraction` × Σ F_s Δx and held for 20 s."""
    params = uniform_string(n_cells, 100.0, top_drive=TopDriveParams())
    grid = build_grid(params, 1000.0, SLANT)
    break_away = np.sum(0.5 * grid.fs_unit * grid.dx)
    torque = ramp_and_hold(fraction * break_away, 20.0, 40.0)
    result = simulate(params, SLANT, 1000.0, 0.5, 0.5, 60.0, 40.0, motor_torque=torque[None])
    return params, grid, result


def test_below_break_away_torque_the_bit_never_moves():
    _, _, result = break_away_run(100, 0.9)
    assert np.max(np.abs(result.omega[0, :, -1])) <= 1e-12  # round-off of the projection
    assert np.max(np.abs(result.omega[0, -50:])) <= 1e-12  # the whole string is stuck
    assert np.max(np.abs(result.omega[0, :, :-20])) > 0.1  # while the top part did turn


def test_below_break_away_top_drive_creeps_at_a_first_order_slip():
    """With the string stuck and the torque held, the top drive does not come fully to rest:
    the ghost value ω(0) = ω_TD against a stuck first cell lets it turn at
    ω_TD = c (τ_1 − τ_2) / (2 J G) (spec §3, step 2 and 6), a numerical creep ∝ Δx that halves
    when the grid is refined and vanishes in the limit."""
    creep = []
    for n_cells in (100, 200):
        params, grid, result = break_away_run(n_cells, 0.9)
        tau = result.tau[0, -1].astype(float)
        slip = grid.c_pipe * (tau[0] - tau[1]) / (2 * grid.j_pipe * grid.shear_modulus[0])
        omega_td = result.omega_td[0, -100:]  # last second
        assert omega_td == pytest.approx(slip, rel=0.01)
        creep.append(omega_td[-1])
    assert creep[0] / creep[1] == pytest.approx(2.0, rel=0.05)
    assert creep[1] < 0.1 * params.omega_c


def test_above_break_away_torque_the_bit_turns():
    params, _, result = break_away_run(100, 1.2)
    assert np.max(result.omega[0, :, -1]) > 5 * params.omega_c
    assert result.omega_td[0, -1] > 5 * params.omega_c
