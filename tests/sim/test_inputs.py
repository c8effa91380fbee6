"""Bad input raises ValueError naming the value before any simulation work is done; a run that
turns non-finite raises SimulationDiverged naming the well and the time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from drillpinn.sim import kernel
from drillpinn.sim.params import StringParams, TopDriveParams
from drillpinn.sim.simulate import SimulationDiverged, simulate, steps_for
from drillpinn.sim.well import WellProfile, read_survey, resolve_well, wellB

GOOD = {"lengths": 3000.0, "mu_s": 0.5, "mu_k": 0.3, "rpm": 60.0, "duration": 1.0}


@pytest.fixture
def no_kernel(monkeypatch):
    """Validation must finish before the kernel runs: calling it fails the test."""

    def refuse(*args, **kwargs):
        raise AssertionError("the kernel ran before the input was rejected")

    monkeypatch.setattr(kernel, "run_batch", refuse)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"lengths": 230.0}, r"length 230.0 m must be finite and longer than the BHA \(230.0 m\)"),
        ({"lengths": 100.0}, r"length 100.0 m must be .* longer than the BHA"),
        ({"lengths": -5.0}, r"length of well 0 is -5.0; must be > 0"),
        ({"lengths": 4500.0}, r"length 4500.0 m is beyond the survey 'wellB'.*0–4000 m"),
        ({"lengths": np.nan}, r"length of well 0 is nan; must be finite"),
        ({"mu_s": 0.0}, r"mu_s of well 0 is 0.0; must be > 0"),
        ({"mu_s": -0.5}, r"mu_s of well 0 is -0.5"),
        ({"mu_k": 0.0}, r"mu_k of well 0 is 0.0; must be > 0"),
        ({"mu_k": 0.6}, r"mu_k 0.6 of well 0 exceeds mu_s 0.5; need mu_k <= mu_s"),
        ({"mu_s": np.inf}, r"mu_s of well 0 is inf; must be finite"),
        ({"rpm": 0.0}, r"rpm of well 0 is 0.0; must be > 0"),
        ({"rpm": -60.0}, r"rpm of well 0 is -60.0"),
        ({"rpm": np.nan}, r"rpm of well 0 is nan; must be finite"),
        ({"rpm": np.inf}, r"rpm of well 0 is inf; must be finite"),
        ({"duration": 0.0}, r"duration of well 0 is 0.0; must be > 0"),
        ({"duration": -1.0}, r"duration of well 0 is -1.0"),
        ({"duration": np.nan}, r"duration of well 0 is nan; must be finite"),
        ({"duration": np.inf}, r"duration of well 0 is inf; must be finite"),
        ({"duration": 1.005}, r"duration 1.005 s must be a multiple of dt_out = 0.01 s"),
        ({"lengths": [3000.0, 2500.0, -1.0]}, r"length of well 2 is -1.0"),
        ({"mu_k": [0.3, 0.7]}, r"mu_k 0.7 of well 1 exceeds mu_s 0.5"),
    ],
)
def test_bad_well_input_raises_naming_the_value(no_kernel, change, message):
    with pytest.raises(ValueError, match=message):
        simulate(StringParams(), wellB(), **{**GOOD, **change})


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"t_field": np.array([0.0, 0.005])}, r"t_field must be increasing multiples of dt_out"),
        ({"t_field": np.array([0.5, 0.2])}, r"t_field must be increasing multiples"),
        ({"t_field": np.array([0.0, 2.0])}, r"t_field must lie in \[0, 1\] s"),
        ({"depths": np.array([[0.0, 3000.5]])}, r"requested depths span 0–3000.5 m, outside"),
        ({"motor_torque": np.zeros(50)}, r"motor_torque must be finite with at least 101 samples"),
        ({"motor_torque": np.full(101, np.nan)}, r"motor_torque must be finite"),
    ],
)
def test_bad_sampling_or_torque_raises(no_kernel, change, message):
    with pytest.raises(ValueError, match=message):
        simulate(StringParams(), wellB(), **GOOD, **change)


def test_good_input_passes_validation():
    result = simulate(StringParams(), wellB(), **GOOD)
    assert result.t.size == steps_for(1.0, 0.01) == 101


# ------------------------------------------------------------------------------ wells


def test_unknown_well_name_raises_naming_it():
    with pytest.raises(ValueError, match=r"unknown well 'wellJ1'; allowed: wellB or a path"):
        resolve_well("wellJ1")


def test_named_well_and_profile_pass_through():
    assert resolve_well("wellB") == wellB()
    profile = WellProfile("mine", (0.0, 100.0), (0.0, 10.0))
    assert resolve_well(profile) is profile


def test_inclination_beyond_the_survey_raises():
    with pytest.raises(ValueError, match=r"depth 4001 m is beyond the survey 'wellB'"):
        wellB().inclination(np.array([0.0, 4001.0]))


def write(tmp_path: Path, text: str, name: str = "survey.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_survey_csv_is_read_with_either_header_spelling(tmp_path):
    path = write(tmp_path, " MD , Inclination_deg\n0,0\n1000,30\n2000,90\n", "j1.csv")
    profile = resolve_well(str(path))
    assert profile == WellProfile("j1", (0.0, 1000.0, 2000.0), (0.0, 30.0, 90.0))
    np.testing.assert_allclose(profile.inclination(np.array([500.0])), [np.pi / 12], rtol=1e-15)
    with pytest.raises(ValueError, match=r"length 2500.0 m is beyond the survey 'j1'.*0–2000 m"):
        simulate(StringParams(), profile, 2500.0, 0.5, 0.3)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("md_m,inc_deg\n0,0\n500,10\n400,20\n", r"must strictly increase; station 2 \(400.0 m\)"),
        ("md_m,inc_deg\n0,0\n500,10\n500,20\n", r"must strictly increase; station 2 \(500.0 m\)"),
        ("md_m,inc_deg\n10,0\n500,10\n", r"first station must be at MD 0 m, got 10.0"),
        ("md_m,inc_deg\n0,0\n500,200\n", r"inclination 200.0 deg at station 1 is outside"),
        ("md_m,inc_deg\n0,0\n500,-1\n", r"inclination -1.0 deg at station 1 is outside"),
        ("md_m,inc_deg\n0,0\n", r"needs at least 2 stations"),
        ("md_m,inc_deg\n0,0\n500,\n", r"depths and inclinations must be finite"),
        ("md_m,inc_deg\n0,0\n500,ten\n", r"has a non-numeric value"),
        ("depth,angle\n0,0\n500,10\n", r"has columns \['depth', 'angle'\]; expected a depth"),
        ("md_m,inc_deg\n0,0,5\n500,10\n1,2,3,4\n", r"is not a readable CSV"),
        ("", r"is not a readable CSV"),
    ],
)
def test_malformed_survey_csv_raises_naming_the_problem(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(ValueError, match=message):
        read_survey(path)


def test_missing_survey_file_raises(tmp_path):
    with pytest.raises(ValueError, match=r"survey file '.*nowhere.csv' does not exist"):
        resolve_well(str(tmp_path / "nowhere.csv"))


# ------------------------------------------------------------------------- divergence


def test_unstable_controller_raises_simulation_diverged_naming_well_and_time():
    params = StringParams(top_drive=TopDriveParams(kp=1e12))
    message = (
        r"well 0 \(L=3000 m, mu_s=0.5, mu_k=0.3, rpm=60\) turned non-finite at t = \d+\.\d\d s"
    )
    with pytest.raises(SimulationDiverged, match=message):
        simulate(params, wellB(), **GOOD)


def test_divergence_names_the_well_of_the_batch_that_diverged():
    rpm = [60.0, 1e306]  # valid, but the PI torque k_p (ω_sp − ω_TD) overflows within 0.1 s
    message = (
        r"well 1 \(L=2500 m, mu_s=0.5, mu_k=0.3, rpm=1e\+306\) turned non-finite at t = 0\.0\d s"
    )
    with pytest.raises(SimulationDiverged, match=message):
        simulate(StringParams(), wellB(), [3000.0, 2500.0], 0.5, 0.3, rpm, 1.0)
