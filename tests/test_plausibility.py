"""Plausibility checks before estimation: every mislabelled unit, flatline, noise and reversed sign
is refused (exit 2, nothing written) or warned, never a silent μ; genuine simulated records pass
without a warning. The frozen paper-scenario estimator (reports/reference: trained on windows
from rest at 60 rpm, a file without input statistics) checks physics only; a copy of it given
statistics checks those too. A frozen file keeps these tests independent of what ships."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from drillpinn import cli
from drillpinn import estimate as est
from drillpinn import plausibility as pl
from drillpinn.errors import InputError
from drillpinn.estimator import Estimator
from drillpinn.input_stats import input_stats

ESTIMATOR = Path(__file__).resolve().parents[1] / "reports/reference/paper_scenario.estimator"

RPM = 60 / (2 * math.pi)  # rpm per rad/s
SIM = {"length": 3500.0, "mu_s": 0.4, "mu_k": 0.2}


@pytest.fixture(scope="module")
def shipped() -> Estimator:
    return Estimator.load(ESTIMATOR)


@pytest.fixture(scope="module")
def runs() -> list[dict[str, np.ndarray]]:
    """120 s from rest at every simulator step (100 Hz) of two wells: the reference run
    (L = 3000 m, μs 0.5, μk 0.3, 60 rpm; shared/reference holds its Octave twin) and `SIM`."""
    from drillpinn.sim.params import StringParams
    from drillpinn.sim.simulate import simulate
    from drillpinn.sim.well import wellB

    run = simulate(
        StringParams(),
        wellB(),
        np.array([3000.0, SIM["length"]]),
        np.array([0.5, SIM["mu_s"]]),
        np.array([0.3, SIM["mu_k"]]),
        duration=120.0,
        t_field=np.array([0.0]),
        depths=np.zeros((2, 1)),
    )
    return [
        {"t_s": run.t, "omega_td_rad_per_s": run.omega_td[i], "tau_m_Nm": run.tau_m[i]}
        for i in range(2)
    ]


@pytest.fixture(scope="module")
def reference(runs) -> dict[str, np.ndarray]:
    """The reference run's first 100 s at 20 Hz (what the reference CSV holds)."""
    return _first_100_s_at_20_hz(runs[0])


@pytest.fixture(scope="module")
def simulated(runs) -> dict[str, np.ndarray]:
    """The `SIM` well, 120 s at 100 Hz."""
    return runs[1]


def _first_100_s_at_20_hz(sim: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    keep = slice(0, 10_001, 5)
    return {k: v[keep] for k, v in sim.items()}


@pytest.fixture(scope="module")
def with_stats(shipped, reference, simulated) -> Estimator:
    """The shipped estimator with the statistics of the two genuine windows as its 'training'."""
    sim = _first_100_s_at_20_hz(simulated)
    surface = np.stack(
        [np.column_stack([d["omega_td_rad_per_s"], d["tau_m_Nm"]]) for d in (reference, sim)]
    )
    env = dataclasses.replace(shipped.envelope, input_stats=input_stats(surface, 20.0))
    return dataclasses.replace(shipped, envelope=env)


def _check(estimator: Estimator, columns: dict[str, np.ndarray], length: float) -> list[str]:
    """`check_window` on a table as `drillpinn estimate` reads it."""
    role = {n.lower(): r for r, names in est.COLUMNS.items() for n in names}
    si = {role[c.lower()]: v * est.COLUMNS[role[c.lower()]][c.lower()] for c, v in columns.items()}
    record = est.surface_record(
        si["time"], si["speed"], si["torque"], columns={role[c.lower()]: c for c in columns}
    )
    window = est.select_window(record, estimator.seq_len, estimator.duration)
    return pl.check_window(record, window, estimator, length)


def run_cli(argv: list) -> int:
    try:
        return cli.main([str(a) for a in argv])
    except SystemExit as done:
        return int(done.code or 0)


def _estimate(folder: Path, columns: dict[str, np.ndarray], length: float) -> tuple[int, Path]:
    csv = folder / "surface.csv"
    pd.DataFrame(columns).to_csv(csv, index=False)
    out = folder / "est.json"
    return run_cli(["estimate", "-i", csv, "-L", length, "-m", ESTIMATOR, "-o", out]), out


# ---------------------------------------------------------------------------------------------
# physics: the expected torque for L


def test_steady_rotation_torque_is_kinetic_friction_times_t1(shipped, reference):
    t1 = pl.unit_torque(3000.0, shipped.envelope)
    # the plain ∫ fs_unit dx (the reference's torque scale) without the collar's 1/κ ≈ 1.098
    from drillpinn.physics.profile import StringProfile
    from drillpinn.sim.params import StringParams

    profile = StringProfile.from_params(StringParams(), [3000.0], shipped.envelope.well)
    assert t1 == pytest.approx(float(profile.breakaway_torque(1.0)[0]), rel=0.06)
    # the reference run turns at μk = 0.3 after start-up: its mean torque while turning is μk·T₁
    # (plus viscous damping and the stick-slip around it)
    from drillpinn.evaluation.torque_drag import rotating_torque

    surface = np.column_stack([reference["omega_td_rad_per_s"], reference["tau_m_Nm"]])
    turning = rotating_torque(surface[None], reference["t_s"])[0]
    assert turning == pytest.approx(0.3 * t1, rel=0.1)
    exp = pl.expectation(shipped, 3000.0)
    lo, hi = exp.torque_range
    assert lo == pytest.approx(exp.mu_range[0] * t1) and hi == pytest.approx(exp.mu_range[1] * t1)
    assert exp.mu_range == pytest.approx((0.06, 0.8), abs=0.01)  # the dataset's μk, μs range
    # the set point: from the training windows' statistics (the shipped file has them) ...
    assert shipped.envelope.input_stats is not None
    assert exp.speed == pytest.approx(2 * math.pi, rel=0.05)
    # ... or, for a file without them, the simulate default
    env = dataclasses.replace(shipped.envelope, input_stats=None)
    bare = pl.expectation(dataclasses.replace(shipped, envelope=env), 3000.0)
    assert bare.speed == pytest.approx(2 * math.pi) and "simulate default" in bare.speed_source
    # torque grows with L: the expectation is for this L
    assert pl.expectation(shipped, 4000.0).torque_range[0] > lo


# ---------------------------------------------------------------------------------------------
# genuine records pass without a warning


def test_genuine_records_pass_without_a_warning(shipped, with_stats, reference, simulated):
    sim = _first_100_s_at_20_hz(simulated)
    for estimator in (shipped, with_stats):
        assert _check(estimator, reference, 3000.0) == []
        assert _check(estimator, sim, SIM["length"]) == []
        kilo = {"time_s": sim["t_s"], "rpm": sim["omega_td_rad_per_s"] * RPM}
        kilo["tau_m_kNm"] = sim["tau_m_Nm"] / 1e3
        assert _check(estimator, kilo, SIM["length"]) == []


def test_genuine_record_estimates_with_no_warning(reference, tmp_path, capsys):
    rc, out = _estimate(tmp_path, reference, 3000)
    assert rc == 0, capsys.readouterr().err
    doc = json.loads(out.read_text())
    # no plausibility warning; the frozen reference model has no μ-interval calibration of its
    # own (docs/intervals.md), which is the one thing said
    (only,) = doc["warnings"]
    assert only.startswith("no μ interval:") and "paper_scenario.intervals.json" in only
    assert doc["mu_k_interval"] is None
    assert capsys.readouterr().err.count("warning") == 1
    assert doc["mu_k"] == pytest.approx(0.30, abs=0.02)


# ---------------------------------------------------------------------------------------------
# refused: exit 2, one line naming the column and the likely mistake, nothing written


def _garbage(ref: dict[str, np.ndarray]) -> dict[str, tuple[dict[str, np.ndarray], list[str]]]:
    t, w, tau = ref["t_s"], ref["omega_td_rad_per_s"], ref["tau_m_Nm"]
    noise = np.random.default_rng(0).normal(size=(2, t.size))
    return {
        "kNm_labelled_Nm": (
            {"t_s": t, "omega_td_rad_per_s": w, "tau_m_Nm": tau / 1e3},
            ["column tau_m_Nm: 90th percentile 35.6 N·m looks like kN·m", "rename it tau_m_kNm"],
        ),
        "Nm_labelled_kNm": (
            {"t_s": t, "omega_td_rad_per_s": w, "tau_m_kNm": tau},
            ["column tau_m_kNm:", "looks like N·m", "rename it tau_m_Nm"],
        ),
        "rpm_labelled_rad_s": (
            {"t_s": t, "omega_td_rad_per_s": w * RPM, "tau_m_Nm": tau},
            ["column omega_td_rad_per_s:", "looks like rpm", "rename it rpm"],
        ),
        "rad_s_labelled_rpm": (
            {"t_s": t, "rpm": w, "tau_m_Nm": tau},
            ["column rpm:", "looks like rad/s", "rename it omega_td_rad_per_s"],
        ),
        "all_zero": (
            {"t_s": t, "omega_td_rad_per_s": 0 * w, "tau_m_Nm": 0 * tau},
            ["column omega_td_rad_per_s: constant at 0 rad/s", "flatline"],
        ),
        "flat_torque": (
            {"t_s": t, "omega_td_rad_per_s": w, "tau_m_Nm": np.full(t.size, 2.5e4)},
            ["column tau_m_Nm: constant", "flatline"],
        ),
        "noise_at_plausible_levels": (
            {"t_s": t, "omega_td_rad_per_s": 6.28 + noise[0], "tau_m_Nm": 2.5e4 + 8e3 * noise[1]},
            ["column omega_td_rad_per_s: no structure", "noise only"],
        ),
        "standard_noise": (
            {"t_s": t, "omega_td_rad_per_s": noise[0], "tau_m_Nm": noise[1]},
            ["no structure", "noise only"],
        ),
        "reversed_sign": (
            {"t_s": t, "omega_td_rad_per_s": -w, "tau_m_Nm": -tau},
            ["column omega_td_rad_per_s: median -6.28 rad/s is negative: reversed sign"],
        ),
        "reversed_torque": (
            {"t_s": t, "omega_td_rad_per_s": w, "tau_m_Nm": -tau},
            ["column tau_m_Nm: median", "reversed sign", "negate the column"],
        ),
    }


GARBAGE = [
    "kNm_labelled_Nm",
    "Nm_labelled_kNm",
    "rpm_labelled_rad_s",
    "rad_s_labelled_rpm",
    "all_zero",
    "flat_torque",
    "noise_at_plausible_levels",
    "standard_noise",
    "reversed_sign",
    "reversed_torque",
]


@pytest.mark.parametrize("case", GARBAGE)
def test_garbage_is_refused_and_nothing_written(reference, tmp_path, capsys, case):
    columns, expected = _garbage(reference)[case]
    rc, out = _estimate(tmp_path, columns, 3000)
    err = capsys.readouterr().err
    assert rc == cli.EXIT_INPUT, err
    assert err.startswith("drillpinn: error: ") and err.count("\n") == 1, err
    for part in expected:
        assert part in err, err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["surface.csv"]


@pytest.mark.parametrize("case", GARBAGE)
def test_garbage_is_refused_with_stats_too(with_stats, reference, case):
    columns, expected = _garbage(reference)[case]
    with pytest.raises(InputError, match=expected[-1]):
        _check(with_stats, columns, 3000.0)


# ---------------------------------------------------------------------------------------------
# possible but outside the training envelope: an estimate with a warning


def _warned(folder: Path, columns: dict[str, np.ndarray], length: float, capsys, part: str):
    rc, out = _estimate(folder, columns, length)
    err = capsys.readouterr().err
    assert rc == 0, err
    assert f"drillpinn: warning: {part}" in err, err
    assert any(part in w for w in json.loads(out.read_text())["warnings"])


def test_set_point_outside_the_trained_speed_warns(reference, tmp_path, capsys):
    columns = dict(reference, omega_td_rad_per_s=1.5 * reference["omega_td_rad_per_s"])
    _warned(tmp_path, columns, 3000, capsys, "the speed set point ≈ 91.1 rpm")


def test_faster_sampling_than_the_training_warns(simulated, tmp_path, capsys):
    hundred = {k: v[:10_001] for k, v in simulated.items()}  # 100 Hz, 100 s from rest
    _warned(tmp_path, hundred, SIM["length"], capsys, "the record's 100 Hz was sampled down")


def test_slower_sampling_than_the_training_warns(reference, tmp_path, capsys):
    one = {k: v[::20] for k, v in reference.items()}
    _warned(tmp_path, one, 3000, capsys, "the record's 1 Hz is below the 20 Hz")


def test_window_not_from_rest_warns(simulated, tmp_path, capsys):
    late = {k: v[::5] for k, v in simulated.items()}  # the last 100 s of 120: 20 s in
    _warned(tmp_path, late, SIM["length"], capsys, "the window starts turning at")


def test_a_model_trained_mid_operation_takes_a_turning_start_up_to_its_fastest(
    with_stats, simulated
):
    """Field-scenario statistics record the fastest start of a training window: a window
    that starts turning below it is in the envelope, one far above it is warned."""
    late = {k: v[::5][-2001:] for k, v in simulated.items()}  # 20 s in, turning
    start = float(late["omega_td_rad_per_s"][0])
    assert start > 1.0
    stats = with_stats.envelope.input_stats
    assert stats.start_speed_max == 0.0  # its two windows start from rest
    warned = _check(with_stats, late, SIM["length"])
    assert any("not from rest" in w for w in warned)
    for fastest, expect in ((2 * start, False), (0.5 * start, True)):
        env = dataclasses.replace(
            with_stats.envelope, input_stats=dataclasses.replace(stats, start_speed_max=fastest)
        )
        warnings = _check(dataclasses.replace(with_stats, envelope=env), late, SIM["length"])
        assert any("starts turning" in w for w in warnings) is expect, warnings


def test_noisy_record_warns(reference, with_stats):
    noise = np.random.default_rng(1).normal(size=reference["t_s"].size)
    # about as much noise as signal: lag-1 autocorrelation ≈ 0.4
    very = dict(reference, tau_m_Nm=reference["tau_m_Nm"] + 9e3 * noise)
    warnings = _check(with_stats, very, 3000.0)  # its peaks also beyond the training's
    assert any("column tau_m_Nm is noisy (lag-1 autocorrelation" in w for w in warnings)
    # little noise, still smooth, but far above the training windows' noise level
    some = dict(reference, tau_m_Nm=reference["tau_m_Nm"] + 3e3 * noise)
    (warning,) = _check(with_stats, some, 3000.0)
    assert "column tau_m_Nm is noisier than any training window" in warning


def test_torque_beyond_the_trained_quantiles_warns(shipped, with_stats, reference):
    high = dict(reference, tau_m_Nm=2 * reference["tau_m_Nm"])
    assert _check(shipped, high, 3000.0) == []  # within the physics range for L = 3000 m
    (warning,) = _check(with_stats, high, 3000.0)
    assert "beyond the largest of the training windows" in warning
    # far outside the physics range, but no unit factor: warned, not refused
    (warning,) = _check(shipped, dict(reference, tau_m_Nm=4 * reference["tau_m_Nm"]), 3000.0)
    assert "the torque's 90th percentile" in warning and "extrapolation" in warning


def test_a_model_trained_over_a_set_point_range_refuses_unit_slips_beyond_it(with_stats, reference):
    """Statistics of windows at 30–150 rpm: a genuine 120-rpm window passes the scale check; a
    60-rpm record written in rpm into the rad/s column (read as 573 rpm) and a 120-rpm record
    written in rad/s into the rpm column (read as 12.6 rpm) are refused as unit slips (the
    blind spot: slips of records within a factor 2 of the range's ends, docs/estimate.md)."""
    rad = 1 / RPM  # rad/s per rpm
    stats = with_stats.envelope.input_stats
    wide = dataclasses.replace(
        stats, speed=dataclasses.replace(stats.speed, p90_range=(30 * rad, 150 * rad))
    )
    field = dataclasses.replace(
        with_stats, envelope=dataclasses.replace(with_stats.envelope, input_stats=wide)
    )
    fast = dict(reference, omega_td_rad_per_s=2 * reference["omega_td_rad_per_s"])
    assert not any("looks like" in w for w in _check(field, fast, 3000.0))
    slipped = dict(reference, omega_td_rad_per_s=reference["omega_td_rad_per_s"] * RPM)
    with pytest.raises(InputError, match=r"looks like rpm .*; rename it rpm"):
        _check(field, slipped, 3000.0)
    w = reference["omega_td_rad_per_s"]
    as_rpm = {"t_s": reference["t_s"], "rpm": 2 * w, "tau_m_Nm": reference["tau_m_Nm"]}
    with pytest.raises(InputError, match=r"looks like rad/s .*; rename it omega_td_rad_per_s"):
        _check(field, as_rpm, 3000.0)
