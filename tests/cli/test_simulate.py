"""`drillpinn simulate`: its archive and plot, and every bad input refused before any work."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from drillpinn import cli
from drillpinn.sim.params import StringParams

BASE = ["simulate", "--length", "3000", "--mu-s", "0.5", "--mu-k", "0.3", "--duration", "2"]


def run_cli(argv: list[str]) -> int:
    """Exit status of `drillpinn argv`, whether the command returns it or argparse exits."""
    try:
        return cli.main(argv)
    except SystemExit as done:
        return int(done.code or 0)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> dict[str, np.ndarray]:
    out = tmp_path_factory.mktemp("run") / "run.npz"
    assert run_cli([*BASE, "--out", str(out)]) == 0
    with np.load(out) as data:
        return dict(data)


def test_simulate_writes_signals_fields_and_parameters(short_run):
    run = short_run
    n_t, n_field, n_x = 201, 21, 1000  # 0 … 2 s at 100 Hz, fields every 0.1 s, every node
    for key in ("t", "omega_td", "tau_m", "omega_sp"):
        assert run[key].shape == (n_t,), key
    np.testing.assert_allclose(run["t"], np.arange(n_t) * 0.01, rtol=0, atol=1e-12)
    np.testing.assert_allclose(run["t_field"], np.arange(n_field) * 0.1, rtol=0, atol=1e-12)
    assert run["x"].shape == (n_x,)
    assert run["x"][0] == 0.0 and run["x"][-1] == 3000.0
    assert run["omega"].shape == run["tau"].shape == (n_field, n_x)
    assert np.all(np.isfinite(run["omega"])) and np.all(np.isfinite(run["tau_m"]))
    scalars = {"L": 3000.0, "mu_s": 0.5, "mu_k": 0.3, "rpm": 60.0, "duration": 2.0}
    for key, value in scalars.items():
        assert run[key].shape == () and float(run[key]) == value, key
    assert str(run["variant"]) == "reference" and str(run["well"]) == "wellB"
    assert json.loads(str(run["params_json"])) == json.loads(
        json.dumps(dataclasses.asdict(StringParams()))
    )


def test_simulate_matches_the_reference_run(short_run, reference_dir):
    fixture = reference_dir / "wellB_L3000_mus0.50_muk0.30_60rpm_100s.npz"
    if not fixture.exists():
        pytest.skip(f"reference fixture {fixture} not present")
    # Stuck cells hold subnormal float32 speeds: underflow in the comparison is expected.
    with np.load(fixture) as ref, np.errstate(under="ignore"):
        n = short_run["t"].size
        np.testing.assert_allclose(short_run["tau_m"], ref["tau_m"][:n], rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(short_run["omega_td"], ref["omega_td"][:n], atol=1e-12)
        np.testing.assert_allclose(short_run["x"], ref["x_grid"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(short_run["omega"], ref["omega_field"][:21], atol=1e-5)


def test_simulate_corrected_variant_with_survey_and_plot(tmp_path, capsys):
    survey = tmp_path / "deviated.csv"
    survey.write_text("md_m,inc_deg\n0,0\n800,0\n2000,70\n3200,70\n")
    out, png = tmp_path / "run.npz", tmp_path / "run.png"
    argv = [
        *BASE,
        "--variant",
        "corrected",
        "--well",
        str(survey),
        "--field-dt",
        "0.5",
        "--out",
        str(out),
        "--plot",
        str(png),
    ]
    assert run_cli(argv) == 0
    with np.load(out) as run:
        assert str(run["variant"]) == "corrected" and str(run["well"]) == "deviated"
        assert run["x"][0] > 0  # corrected variant samples cell centres
        assert run["omega"].shape == (5, 1000)
        np.testing.assert_array_equal(run["well_md"], [0, 800, 2000, 3200])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["deviated.csv", "run.npz", "run.png"]
    assert "wrote" in capsys.readouterr().err


GOOD = {
    "--length": "3000",
    "--mu-s": "0.5",
    "--mu-k": "0.3",
    "--duration": "2",
    "--out": "{tmp}/run.npz",
}
# (test id, options changed from GOOD, text the one-line error must contain); {tmp} = tmp_path.
BAD_INPUTS = [
    ("L-not-longer-than-BHA", {"--length": "230"}, "230"),
    ("L-beyond-survey", {"--length": "5000"}, "5000"),
    ("L-negative", {"--length": "-1"}, "'-1'"),
    ("mu_s-zero", {"--mu-s": "0"}, "'0'"),
    ("mu_k-negative", {"--mu-k": "-0.1"}, "'-0.1'"),
    ("mu_k-above-mu_s", {"--mu-k": "0.6"}, "0.6"),
    ("rpm-zero", {"--rpm": "0"}, "--rpm"),
    ("rpm-nan", {"--rpm": "nan"}, "'nan'"),
    ("rpm-not-a-number", {"--rpm": "fast"}, "'fast'"),
    ("duration-inf", {"--duration": "inf"}, "'inf'"),
    ("duration-negative", {"--duration": "-5"}, "'-5'"),
    ("duration-off-grid", {"--duration": "1.005"}, "1.005"),
    ("field-dt-off-grid", {"--field-dt": "0.005"}, "0.005"),
    ("unknown-well", {"--well": "wellZ"}, "'wellZ'"),
    ("survey-not-monotonic", {"--well": "{tmp}/decreasing.csv"}, "900"),
    ("survey-bad-columns", {"--well": "{tmp}/columns.csv"}, "depth"),
    ("survey-not-numeric", {"--well": "{tmp}/text.csv"}, "text.csv"),
    ("survey-missing", {"--well": "{tmp}/missing.csv"}, "missing.csv"),
    ("L-beyond-user-survey", {"--well": "{tmp}/short.csv"}, "2000"),
    ("unknown-variant", {"--variant": "paper"}, "'paper'"),
    ("out-dir-missing", {"--out": "{tmp}/no_dir/run.npz"}, "no_dir"),
    ("out-is-a-directory", {"--out": "{tmp}/a_dir.npz"}, "a_dir.npz"),
    ("out-not-npz", {"--out": "{tmp}/run.txt"}, "run.txt"),
    ("plot-dir-missing", {"--plot": "{tmp}/no_dir/run.png"}, "no_dir"),
    ("plot-format", {"--plot": "{tmp}/run.jpg"}, "run.jpg"),
    ("plot-is-npz", {"--plot": "{tmp}/run.npz"}, "run.npz"),
]


@pytest.fixture
def bad_inputs_dir(tmp_path: Path) -> Path:
    (tmp_path / "decreasing.csv").write_text("md_m,inc_deg\n0,0\n1000,10\n900,20\n")
    (tmp_path / "columns.csv").write_text("depth,angle\n0,0\n1000,10\n")
    (tmp_path / "text.csv").write_text("md_m,inc_deg\n0,0\n1000,steep\n")
    (tmp_path / "short.csv").write_text("md_m,inc_deg\n0,0\n2000,30\n")
    (tmp_path / "a_dir.npz").mkdir()
    return tmp_path


@pytest.mark.parametrize(
    ("changes", "needle"), [c[1:] for c in BAD_INPUTS], ids=[c[0] for c in BAD_INPUTS]
)
def test_bad_input_exits_2_naming_the_value_and_writes_nothing(
    bad_inputs_dir, capsys, changes, needle
):
    tmp = str(bad_inputs_dir)
    options = {**GOOD, **changes}
    argv = ["simulate"] + [s.format(tmp=tmp) for pair in options.items() for s in pair]
    before = sorted(p.name for p in bad_inputs_dir.iterdir())
    assert run_cli(argv) == 2
    err = capsys.readouterr().err
    assert needle.format(tmp=tmp) in err
    assert "error:" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in bad_inputs_dir.iterdir()) == before


def test_diverged_simulation_exits_1_without_output(tmp_path, capsys, monkeypatch):
    from drillpinn import sim_export
    from drillpinn.sim.simulate import SimulationDiverged

    def diverge(*args, **kwargs):
        raise SimulationDiverged("well 0 turned non-finite at t = 1.00 s")

    monkeypatch.setattr(sim_export, "simulate", diverge)
    assert run_cli([*BASE, "--out", str(tmp_path / "run.npz")]) == 1
    assert "drillpinn: error: well 0 turned non-finite" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_plot_failure_writes_neither_output(tmp_path, monkeypatch):
    from drillpinn import plotting

    def broken(fig, path):
        raise RuntimeError("renderer broke")

    monkeypatch.setattr(plotting, "figure_bytes", broken)
    argv = [*BASE, "--out", str(tmp_path / "run.npz"), "--plot", str(tmp_path / "run.png")]
    with pytest.raises(RuntimeError, match="renderer broke"):
        run_cli(argv)
    assert list(tmp_path.iterdir()) == []


def test_absurd_values_are_warned_before_any_work_and_simulated(tmp_path, capsys, monkeypatch):
    from drillpinn import sim_export

    survey = tmp_path / "deep.csv"
    survey.write_text("md_m,inc_deg\n0,0\n1000,60\n20000,60\n")
    absurd = ["--length", "20000", "--mu-s", "1e6", "--mu-k", "1e5", "--rpm", "1e6"]
    argv = ["simulate", *absurd, "--duration", "0.5", "--well", str(survey)]
    simulate = sim_export.simulate
    seen_before_work = []

    def record_then_simulate(*args, **kwargs):
        seen_before_work.append(capsys.readouterr().err)
        return simulate(*args, **kwargs)

    monkeypatch.setattr(sim_export, "simulate", record_then_simulate)
    assert run_cli([*argv, "--out", str(tmp_path / "run.npz")]) == 0
    lines = seen_before_work[0].splitlines()
    assert [line.split(" is outside")[0] for line in lines[:4]] == [
        f"drillpinn: warning: {name}"
        for name in ("--length 20000", "--mu-s 1e+06", "--mu-k 100000", "--rpm 1e+06")
    ]
    # each with the torque scale it gives: μs × the string's friction torque per unit μ
    # (~1e5 N m) for L and μs, μk × the same for μk, and for the RPM that it sets none
    assert len(lines) == 4, lines
    torque = float(lines[1].split("break-away torque on --length 20000: ")[1].split(" N m")[0])
    assert 1e10 < torque < 1e12
    assert f"break-away torque with --mu-s 1e+06: {torque:.3g} N m" in lines[0]
    assert "steady rotation torque on --length 20000: " in lines[2]
    assert "the speed sets no friction torque" in lines[3]
    assert "plausible range 300 … 15000 of a well's measured depth [m]" in lines[0]
    assert "plausible range 5 … 300 of a top-drive speed [RPM]" in lines[3]
    assert all(line.endswith("; simulating it anyway") for line in lines)
    assert capsys.readouterr().err.startswith("wrote")
    with np.load(tmp_path / "run.npz") as run:
        assert float(run["mu_s"]) == 1e6 and np.all(np.isfinite(run["tau_m"]))
