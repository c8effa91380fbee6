"""The fast kernel reproduces the Octave run of the original Matlab model.

Fixture: `shared/reference/wellB_L3000_mus0.50_muk0.30_60rpm_100s.npz` (L = 3000 m, μs = 0.5,
μk = 0.3, 60 RPM, 100 s, well B, 1000 cells). A port that follows the spec matches it to ~1e-14;
the tolerances below leave five orders of magnitude for compiler and BLAS differences.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from drillpinn.sim.grid import build_grid
from drillpinn.sim.params import StringParams
from drillpinn.sim.simulate import SimulationResult, simulate
from drillpinn.sim.well import wellB

REL = 1e-9  # relative to the signal's maximum
FLOAT32 = 1e-6  # the fixture stores fields as float32


def _run_args(reference: dict[str, np.ndarray]) -> dict[str, float]:
    return {
        "lengths": float(reference["L"]),
        "mu_s": float(reference["mu_s"]),
        "mu_k": float(reference["mu_k"]),
        "rpm": float(reference["rpm_target"]),
        "duration": float(reference["T1"]),
    }


@pytest.fixture(scope="module")
def run(reference) -> SimulationResult:
    return simulate(StringParams(), wellB(), **_run_args(reference))


def test_default_parameters_are_the_reference_set(reference):
    ref = json.loads(str(reference["params_json"]))
    params = StringParams()
    grid = build_grid(params, float(reference["L"]), wellB())
    ours = {
        "Jp": params.j_pipe,
        "Jc": params.j_collar,
        "Ap": params.pipe.area,
        "Ac": params.bha.area,
        "Pro": params.pipe.outer_radius,
        "Pri": params.pipe.inner_radius,
        "Cro": params.bha.outer_radius,
        "Gp": params.material.shear_modulus_pipe,
        "Gc": params.material.shear_modulus_collar,
        "rho": params.material.density,
        "I_TD": params.top_drive.inertia,
        "kt": params.numerics.kt,
        "c_t": params.c_pipe,
        "Lp": grid.lp,
        "Lc": grid.lc,
        "Pp": grid.n_pipe,
        "Pc": grid.n_collar,
        "Pt": params.numerics.n_cells,
        "dt_out_s": params.numerics.dt_out,
        "kp_Nms_per_rad": params.top_drive.kp,
        "ki_Nm_per_rad": params.top_drive.ki,
        "omega_c": params.omega_c,
        "fRat": float(reference["mu_k"]) / float(reference["mu_s"]),
    }
    for key, value in ours.items():
        assert value == pytest.approx(ref[key], rel=1e-14), key


def test_surface_signals_match_at_every_100hz_sample(run, reference):
    np.testing.assert_array_equal(run.t, reference["t"])
    tau_m, omega_td = run.tau_m[0], run.omega_td[0]
    assert np.max(np.abs(tau_m - reference["tau_m"])) <= REL * np.max(np.abs(reference["tau_m"]))
    assert np.max(np.abs(omega_td - reference["omega_td"])) <= REL  # rad/s
    assert np.max(np.abs(run.omega_sp[0] - reference["omega_sp"])) <= REL


def test_the_fixture_is_a_stick_slip_run(run):
    """Guards the regression test itself: the run exercises both friction branches."""
    bit = run.omega[0, :, -1]
    assert np.mean(np.abs(bit) < 1e-9) > 0.3  # stuck about half of the time
    assert np.max(bit) > 20.0  # peaks at 217 RPM
    assert np.max(run.tau_m) == pytest.approx(42.5e3, rel=1e-3)


def test_fields_match_to_float32_rounding(run, reference):
    np.testing.assert_allclose(run.t_field, reference["t_field"], rtol=0, atol=1e-12)
    for ours, key in ((run.omega[0], "omega_field"), (run.tau[0], "tau_field")):
        ref = reference[key]
        assert ours.shape == ref.shape
        np.testing.assert_allclose(ours, ref, rtol=FLOAT32, atol=FLOAT32 * np.max(np.abs(ref)))
    bit = reference["omega_bit"]
    np.testing.assert_allclose(
        run.omega[0, :, -1], bit, rtol=FLOAT32, atol=FLOAT32 * np.max(np.abs(bit))
    )


def test_first_pipe_cell_matches_at_every_100hz_sample(reference):
    """Sampling one depth at every outer step: the first cell's ω and torque."""
    t = reference["t"]
    run = simulate(
        StringParams(), wellB(), **_run_args(reference), t_field=t, depths=np.array([[0.0]])
    )
    for ours, key in ((run.omega[0, :, 0], "omega_top_cell"), (run.tau[0, :, 0], "tau_top_cell")):
        ref = reference[key]
        np.testing.assert_allclose(ours, ref, rtol=FLOAT32, atol=FLOAT32 * np.max(np.abs(ref)))


def test_node_grid_inclination_and_friction_profile(reference):
    grid = build_grid(StringParams(), float(reference["L"]), wellB())
    np.testing.assert_allclose(grid.x, reference["x_grid"], rtol=0, atol=1e-9)  # [m]
    np.testing.assert_allclose(grid.theta, reference["theta_rad"], rtol=1e-13, atol=1e-15)
    fs = float(reference["mu_s"]) * grid.fs_unit
    np.testing.assert_allclose(fs, reference["Fs_profile"], rtol=1e-13, atol=1e-13)


def test_20hz_surface_signals_are_plain_decimation(run, reference, reference_dir: Path):
    """The 20-Hz arrays and CSV are every 5th sample of the 100-Hz run (no filter)."""
    np.testing.assert_array_equal(reference["t_20hz"], run.t[::5])
    np.testing.assert_allclose(run.omega_td[0, ::5], reference["omega_td_20hz"], rtol=REL)
    np.testing.assert_allclose(run.tau_m[0, ::5], reference["tau_m_20hz"], rtol=REL)
    csv = reference_dir / "wellB_L3000_mus0.50_muk0.30_60rpm_100s_surface_20hz.csv"
    t_s, omega_td, tau_m = np.loadtxt(csv, delimiter=",", skiprows=1, unpack=True)
    np.testing.assert_allclose(t_s, run.t[::5], rtol=0, atol=1e-9)
    np.testing.assert_allclose(omega_td, run.omega_td[0, ::5], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(tau_m, run.tau_m[0, ::5], rtol=1e-9, atol=1e-5)
