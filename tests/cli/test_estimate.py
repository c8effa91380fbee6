"""`drillpinn estimate`: round trips in every unit set, every bad input refused, the registry model.

One tiny dual PINN is trained once for the module on the shrunk dataset (4-s windows at 20 Hz),
with MLflow in a temporary store where `fit` registers it as `drillpinn-dual-pinn`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from types import SimpleNamespace

import mlflow
import numpy as np
import pandas as pd
import pytest

from drillpinn import cli
from drillpinn import estimate as est
from drillpinn.data.dataset import read_dataset
from drillpinn.errors import InputError
from drillpinn.estimator import Estimator
from drillpinn.serving import REGISTERED_MODEL

RPM = 60 / (2 * math.pi)
LATEST = f"models:/{REGISTERED_MODEL}@latest"


@pytest.fixture(scope="module")
def trained(shrunk_models, shrunk_data, tmp_path_factory) -> SimpleNamespace:
    """A 1-epoch dual PINN: its estimator file, the MLflow store it is registered in, one well
    and its drawn survey (`well`, and as a CSV `survey`)."""
    data, _ = shrunk_data
    models, uri = shrunk_models
    model = models / "dual_pinn.estimator"
    ds = read_dataset(data)
    well = 1
    (survey,) = ds.wells([well])
    csv = tmp_path_factory.mktemp("survey") / f"{survey.name}.csv"
    pd.DataFrame({"md_m": survey.md, "inc_deg": survey.inclination_deg}).to_csv(csv, index=False)
    return SimpleNamespace(
        well=survey,
        survey=csv,
        models=models,
        model=model,
        uri=uri,
        estimator=Estimator.load(model),
        cnn=Estimator.load(models / "cnn.estimator"),
        t=np.asarray(ds.t_surface, dtype=float),
        surface=np.asarray(ds.surface[well], dtype=float),
        length=float(ds.manifest["length_m"].iloc[well]),
    )


def run_cli(argv: list[str]) -> int:
    try:
        return cli.main([str(a) for a in argv])
    except SystemExit as done:
        return int(done.code or 0)


def write_csv(path: Path, columns: dict[str, np.ndarray]) -> Path:
    pd.DataFrame(columns).to_csv(path, index=False)
    return path


def si_columns(w: SimpleNamespace) -> dict[str, np.ndarray]:
    return {"t_s": w.t, "omega_td_rad_per_s": w.surface[:, 0], "tau_m_Nm": w.surface[:, 1]}


def pair_mu(w: SimpleNamespace) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(the pair's μ, the dual PINN's, the CNN's) of the fixture's well on its own survey: the
    geometric mean of the two networks' μ, computed here from the estimators."""
    dual = direct_mu(w)
    cnn = w.cnn.mu(w.surface[None], np.array([w.length]), [w.well])[0]
    return np.sqrt(dual * cnn), dual, cnn


def direct_mu(w: SimpleNamespace, own_survey: bool = True) -> np.ndarray:
    """μ of the fixture's well straight from the estimator, on its own survey or (as the
    served model and `estimate` without --well) on the default one."""
    return w.estimator.mu(w.surface[None], np.array([w.length]), [w.well] if own_survey else None)[
        0
    ]


# ---------------------------------------------------------------------------------------------
# round trips


UNIT_SETS = {
    "si": lambda w: si_columns(w),
    "rpm_kNm": lambda w: {
        "time_s": w.t,
        "rpm": w.surface[:, 0] * RPM,
        "tau_m_kNm": w.surface[:, 1] / 1e3,
    },
    "reordered_case": lambda w: {
        "TAU_M_KNM": w.surface[:, 1] / 1e3,
        "Time_S": w.t,
        "RPM": w.surface[:, 0] * RPM,
    },
}


@pytest.mark.parametrize("units", sorted(UNIT_SETS))
def test_round_trip_in_each_unit_set(trained, tmp_path, units, capsys):
    csv = write_csv(tmp_path / "surface.csv", UNIT_SETS[units](trained))
    out = tmp_path / "est.json"
    argv = ["estimate", "--input", csv, "--length", trained.length, "--model", trained.model]
    assert run_cli([*argv, "--well", trained.survey, "--out", out]) == 0
    doc = json.loads(out.read_text())
    # the pair's μ (the CNN beside the model, which its calibration names), each member's own
    pair, dual, cnn = pair_mu(trained)
    assert doc["mu_source"] == "pinn_cnn" and doc["interval"]["mu_source"] == "pinn_cnn"
    np.testing.assert_allclose([doc["mu_k"], doc["mu_s"]], pair, rtol=1e-6, atol=1e-9)
    for name, mu in (("dual_pinn", dual), ("cnn", cnn)):
        member = doc["members"][name]
        np.testing.assert_allclose([member["mu_k"], member["mu_s"]], mu, rtol=1e-6, atol=1e-9)
    assert doc["members"]["cnn"]["file"] == str(trained.models / "cnn.estimator")
    assert not np.allclose(dual, cnn, rtol=1e-3)  # so the mean is a test of the pairing
    assert json.loads(capsys.readouterr().out) == doc
    assert doc["window"]["n_samples"] == trained.estimator.seq_len
    assert doc["window"]["resample_rate_hz"] == pytest.approx(20.0)
    assert doc["window"]["resampling"].startswith("linear interpolation from 20 Hz")
    assert doc["model"]["trained_length_range_m"] == [1500.0, 6000.0]
    assert doc["model"]["well"] == "wellB"  # the default survey, not the one used
    # the field is the blended one, and the JSON says so with the weights it used
    assert doc["model"]["state_blend"] == trained.estimator.blend.to_dict()
    assert doc["model"]["state_blend"]["n_wells"] > 0
    assert doc["survey"]["name"] == trained.well.name and doc["survey"]["given_to_networks"]
    # no plausibility warning in any unit set; the one note is the fixture's calibration on 2
    # validation wells, too few for a bounded 90 % interval
    assert len(doc["warnings"]) == 1 and "has no upper bound" in doc["warnings"][0]


def test_outputs_state_and_plot(trained, tmp_path):
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    out, state, png = tmp_path / "est.json", tmp_path / "state.npz", tmp_path / "est.png"
    argv = ["estimate", "-i", csv, "-L", trained.length, "-m", trained.model, "--n-depths", 7]
    assert run_cli([*argv, "-o", out, "--state-out", state, "--plot", png]) == 0
    doc = json.loads(out.read_text())
    assert doc["state_out"] == str(state)
    assert doc["input"]["columns"]["speed"] == "omega_td_rad_per_s"
    with np.load(state) as z:
        n_t = len(trained.estimator.t_label)
        assert z["omega"].shape == z["tau"].shape == (n_t, 7)
        np.testing.assert_allclose(z["x"], np.linspace(0, trained.length, 7))
        assert z["t"][0] == pytest.approx(0.0) and z["t"][-1] == pytest.approx(4.0)
        np.testing.assert_array_equal(z["omega_last"], z["omega"][-1])
        np.testing.assert_array_equal(z["tau_last"], z["tau"][-1])
        assert float(z["mu_k"]) == doc["mu_k"]
        assert str(z["mu_source"]) == doc["mu_source"] == "pinn_cnn"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    reads = doc["driller"]
    with np.load(state) as z:  # the driller's quantities are those of the written field
        bit = z["omega"][:, -1] * RPM  # a 4-s window: shorter than the start-up, every time
        assert reads["t_from_s"] == pytest.approx(z["t"][0])
        assert reads["bit_rpm_mean"] == pytest.approx(bit.mean())
        assert reads["bit_rpm_min"] == pytest.approx(bit.min())
        assert reads["bit_rpm_max"] == pytest.approx(bit.max())
        assert reads["peak_torque_Nm"] == pytest.approx(np.abs(z["tau"]).max())
        assert reads["peak_torque_depth_m"] in z["x"]
        stuck = np.mean(np.abs(z["omega"][:, -1]) < reads["omega_c_rad_per_s"])
        assert reads["stuck_fraction"] == pytest.approx(stuck)
    assert np.isfinite(reads["severity_index"]) and reads["severity_index"] >= 0
    assert reads["omega_c_rad_per_s"] == 1.5 and reads["startup_s"] == 20.0


def test_driller_quantities_of_an_analytic_field():
    t = 100.0 + np.arange(0.0, 100.01, 0.5)  # a window on the record's clock
    x = np.linspace(0.0, 3000.0, 5)
    omega = np.full((t.size, x.size), 2 * np.pi)  # 60 RPM everywhere
    omega[t < 120.0, -1] = 0.0  # the bit stuck during start-up only: not counted
    tau = np.outer(np.ones(t.size), np.linspace(1.0e4, 0.0, x.size))
    tau[3, 1] = -2.0e4
    reads = est.driller_quantities(est.Estimate(0.3, 0.5, t, x, omega, tau))
    assert reads["t_from_s"] == 120.0 and reads["stuck_fraction"] == 0.0
    assert reads["severity_index"] == pytest.approx(0.0, abs=1e-12)
    assert reads["bit_rpm_min"] == pytest.approx(60.0) == reads["bit_rpm_max"]
    assert reads["peak_torque_Nm"] == 2.0e4 and reads["peak_torque_depth_m"] == 750.0
    assert est.driller_quantities(est.Estimate(0.3, 0.5)) is None


def test_longer_record_uses_its_last_window(trained):
    # 3 s of a different signal before the window, on the same 20-Hz clock
    n_pre = 60
    t = np.concatenate([trained.t[0] - 0.05 * np.arange(n_pre, 0, -1), trained.t]) + 1000.0
    pre = np.column_stack([np.full(n_pre, 9.0), np.full(n_pre, 3e4)])
    surface = np.concatenate([pre, trained.surface])
    record = est.surface_record(t, surface[:, 0], surface[:, 1])
    window = est.select_window(record, trained.estimator.seq_len, trained.estimator.duration)
    assert window.t_start == pytest.approx(1000.0) and window.t_end == pytest.approx(1004.0)
    mu = est.estimate_window(
        trained.estimator, window, trained.length, n_depths=None, well=trained.well
    )
    np.testing.assert_allclose([mu.mu_k, mu.mu_s], direct_mu(trained), rtol=1e-6, atol=1e-9)


def test_low_rate_record_is_resampled(trained):
    keep = slice(None, None, 20)  # 1 Hz: 5 samples over the 4-s window
    record = est.surface_record(trained.t[keep], trained.surface[keep, 0], trained.surface[keep, 1])
    assert record.rate_hz == pytest.approx(1.0)
    window = est.select_window(record, trained.estimator.seq_len, trained.estimator.duration)
    assert window.n_input == 5 and "from 1 Hz to 20 Hz" in window.resampling
    expected = np.interp(window.t, trained.t[keep], trained.surface[keep, 1])
    np.testing.assert_allclose(window.surface[:, 1], expected)


def test_length_outside_the_trained_range_warns(trained, tmp_path, capsys):
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    out = tmp_path / "est.json"
    argv = ["estimate", "--input", csv, "--length", 1000, "--model", trained.model, "--out", out]
    assert run_cli(argv) == 0
    err = capsys.readouterr().err
    assert "warning: length L = 1000 m is outside the trained range 1500–6000 m" in err
    assert "outside the trained range" in json.loads(out.read_text())["warnings"][0]


# ---------------------------------------------------------------------------------------------
# bad input: a clear message, exit status 2, nothing written


def _bad_tables() -> dict[str, tuple[str, str]]:
    """name -> (CSV text, expected part of the message)."""
    n = 12
    t = np.arange(n) * 0.05
    rows = [f"{a:.2f},{6.0},{2e4}" for a in t]

    def csv(header: str, body: list[str]) -> str:
        return "\n".join([header, *body]) + "\n"

    header = "t_s,omega_td_rad_per_s,tau_m_Nm"
    back = [*rows[:5], rows[3], *rows[6:]]
    return {
        "missing_column": (csv("t_s,rpm", [r.rsplit(",", 1)[0] for r in rows]), "no torque column"),
        "unknown_column": (
            csv(header + ",wob_kN", [r + ",10" for r in rows]),
            "unknown column(s) ['wob_kN']",
        ),
        "two_speed_columns": (
            csv(header + ",rpm", [r + ",57" for r in rows]),
            "more than one speed column",
        ),
        "non_numeric": (csv(header, [*rows[:4], "0.20,fast,2e4", *rows[5:]]), "line 6"),
        "nan": (csv(header, [*rows[:3], "0.15,nan,2e4", *rows[4:]]), "line 5"),
        "empty_cell": (csv(header, [*rows[:3], "0.15,,2e4", *rows[4:]]), "is missing"),
        "duplicated_time": (csv(header, [*rows[:3], rows[2], *rows[4:]]), "repeats t = 0.1 s"),
        "non_monotonic_time": (csv(header, back), "goes back to 0.15 s"),
        "below_1_hz": (
            csv(header, [f"{2.0 * i},6.0,2e4" for i in range(10)]),
            "0.5 Hz (median step 2 s) is below the 1 Hz minimum",
        ),
        "too_short": (csv(header, rows), "needs a window of at least 4 s"),
        "empty": (header + "\n", "needs at least 2 samples"),
    }


BAD_TABLES = sorted(_bad_tables())


def _refused(argv: list, capsys, folder: Path, expected: str) -> None:
    before = sorted(p.name for p in folder.iterdir())
    assert run_cli(argv) == cli.EXIT_INPUT
    err = capsys.readouterr().err
    # our own checks say "drillpinn: error:", argparse's "drillpinn estimate: error:"
    assert err.startswith("drillpinn") and ": error: " in err and "Traceback" not in err, err
    assert expected in err, err
    assert sorted(p.name for p in folder.iterdir()) == before


@pytest.mark.parametrize("case", BAD_TABLES)
def test_bad_csv_is_refused(trained, tmp_path, capsys, case):
    text, expected = _bad_tables()[case]
    (tmp_path / "bad.csv").write_text(text)
    argv = ["estimate", "-i", tmp_path / "bad.csv", "-L", 3000, "-m", trained.model]
    outs = ["-o", tmp_path / "e.json", "--state-out", tmp_path / "s.npz"]
    _refused([*argv, *outs, "--plot", tmp_path / "e.png"], capsys, tmp_path, expected)


@pytest.mark.parametrize(
    ("length", "expected"),
    [
        (
            5000,
            "beyond the survey 'wellB', which covers 0–4000 m (the model's default survey, "
            "assumed without --well; give the well's own with --well survey.csv)",
        ),
        (200, "must exceed the 230-m BHA"),
        (230, "must exceed the 230-m BHA"),
        (-5, "must be a finite number > 0"),
        ("nan", "must be a finite number > 0"),
    ],
)
def test_depth_outside_the_survey_is_refused(trained, tmp_path, capsys, length, expected):
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    argv = ["estimate", "-i", csv, "-L", length, "-m", trained.model, "-o", tmp_path / "e.json"]
    _refused(argv, capsys, tmp_path, expected)


def _model_files(folder: Path, models: Path) -> dict[str, tuple[Path, str]]:
    (folder / "random.ckpt").write_bytes(np.random.default_rng(0).bytes(4096))
    (folder / "empty.ckpt").write_bytes(b"")
    (folder / "text.ckpt").write_text("not a model\n")
    import torch

    torch.save({"state_dict": {}}, folder / "other.ckpt")
    return {
        "missing": (folder / "nope.ckpt", "does not exist; train one with `dvc repro train`"),
        "directory": (folder, "is a directory; pass its .estimator file"),
        "random": (folder / "random.ckpt", "is not a drillpinn estimator"),
        "empty": (folder / "empty.ckpt", "is not a drillpinn estimator (it is empty)"),
        "text": (folder / "text.ckpt", "is not a drillpinn estimator"),
        "other_torch": (folder / "other.ckpt", "is not a drillpinn estimator"),
        "lightning": (models / "dual_pinn.ckpt", "is not a drillpinn estimator"),
    }


@pytest.mark.parametrize(
    "case", ["missing", "directory", "random", "empty", "text", "other_torch", "lightning"]
)
def test_bad_model_file_is_refused(trained, tmp_path, capsys, case):
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    models = tmp_path / "m"
    models.mkdir()
    model, expected = _model_files(models, trained.models)[case]
    argv = ["estimate", "-i", csv, "-L", 3000, "-m", model, "-o", tmp_path / "e.json"]
    _refused(argv, capsys, tmp_path, expected)


@pytest.mark.parametrize(
    ("name", "expected"),
    [("in_dir", "is a directory; pass the CSV file"), ("nope.csv", "does not exist")],
)
def test_input_that_is_no_file_is_refused(trained, tmp_path, capsys, name, expected):
    (tmp_path / "in_dir").mkdir()
    argv = ["estimate", "-i", tmp_path / name, "-L", 3000, "-m", trained.model]
    _refused(argv, capsys, tmp_path, expected)


def test_cnn_estimator_is_refused(trained, tmp_path, capsys):
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    cnn = trained.models / "cnn.estimator"
    argv = ["estimate", "-i", csv, "-L", 3000, "-m", cnn, "-o", tmp_path / "e.json"]
    _refused(argv, capsys, tmp_path, "is the CNN baseline, which estimates μ only")


def test_unknown_registered_model_is_refused(trained, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("MLFLOW_TRACKING_URI", trained.uri)
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    argv = ["estimate", "-i", csv, "-L", 3000, "-m", "models:/no-such-model@latest"]
    _refused([*argv, "-o", tmp_path / "e.json"], capsys, tmp_path, "cannot load MLflow model")


def _plain_csv(path: Path) -> Path:
    t = np.arange(0.0, 120.0, 0.05)  # a valid record: the lookup is refused before it is used
    return write_csv(path, {"t_s": t, "omega_td_rad_per_s": 6.0 + 0 * t, "tau_m_Nm": 2e4 + 0 * t})


def test_a_lookup_without_a_store_is_one_line_and_creates_nothing_in_cwd(tmp_path):
    csv = _plain_csv(tmp_path / "surface.csv")
    argv = ["estimate", "-i", csv.name, "-L", "3000", "-m", "models:/drillpinn-dual-pinn/1"]
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    probe = f"from drillpinn import cli; raise SystemExit(cli.main({argv!r}))"
    done = subprocess.run(
        [sys.executable, "-c", probe],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
        env=env,
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith(
        "drillpinn: error: cannot look up 'models:/drillpinn-dual-pinn/1'"
    )
    assert f"tracking store sqlite:///{tmp_path / 'mlflow.db'} does not exist" in done.stderr
    assert len(done.stderr.splitlines()) == 1
    assert [p.name for p in tmp_path.iterdir()] == ["surface.csv"]  # no mlflow.db, no mlruns


def test_a_lookup_on_a_dead_server_is_one_line_and_creates_nothing(tmp_path, capsys, monkeypatch):
    from drillpinn import tracking_check

    monkeypatch.chdir(tmp_path)
    uri = f"http://127.0.0.1:{_free_port()}"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    monkeypatch.setattr(tracking_check, "BUDGET_S", 1.5)
    csv = _plain_csv(tmp_path / "surface.csv")
    argv = ["estimate", "-i", csv.name, "-L", 3000, "-m", "models:/drillpinn-dual-pinn/1"]
    _refused(argv, capsys, tmp_path, f"tracking server {uri} does not answer")


@pytest.mark.parametrize(
    ("flag", "name", "expected"),
    [
        ("--out", "missing/e.json", "directory"),
        ("--out", "adir.json", "is a directory"),
        ("--out", "e.txt", "must end in .json"),
        ("--state-out", "missing/s.npz", "does not exist"),
        ("--state-out", "s.npy", "must end in .npz"),
        ("--plot", "missing/e.png", "does not exist"),
        ("--plot", "e.gif", "must end in one of .png, .pdf, .svg"),
        ("--out", "surface.csv", "must end in .json"),
    ],
)
def test_unwritable_output_is_refused(trained, tmp_path, capsys, flag, name, expected):
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    (tmp_path / "adir.json").mkdir()
    argv = ["estimate", "-i", csv, "-L", 3000, "-m", trained.model, flag, tmp_path / name]
    _refused(argv, capsys, tmp_path, expected)


def test_output_equal_to_input_is_refused(trained, tmp_path, capsys):
    csv = write_csv(tmp_path / "surface.json", si_columns(trained))
    argv = ["estimate", "-i", csv, "-L", 3000, "-m", trained.model, "--out", csv]
    _refused(argv, capsys, tmp_path, "is the same file as --input")


# ---------------------------------------------------------------------------------------------
# registry


def _survey_params(well) -> dict[str, list[float]]:
    return {"survey_md_m": list(well.md), "survey_inc_deg": list(well.inclination_deg)}


def test_registered_pyfunc_predicts_like_the_estimator_file(trained, tmp_path, capsys, monkeypatch):
    """Without a survey the served model assumes the default one and says so in `warnings`,
    as `estimate` without --well; with the well's survey as params it answers as the file does
    on that survey, with no warning; a half-given survey is refused."""
    from drillpinn.served import survey_warnings

    mlflow.set_tracking_uri(trained.uri)
    model = mlflow.pyfunc.load_model(LATEST)
    request = {"surface": trained.surface[None], "length_m": np.array([trained.length])}
    pred = model.predict(request)
    mu = pred[["mu_k", "mu_s"]].to_numpy()[0]
    np.testing.assert_allclose(mu, direct_mu(trained, own_survey=False), rtol=1e-6, atol=1e-9)
    assert pred["warnings"][0].startswith("no survey given: the estimate assumed 'wellB'")
    pred = model.predict(request, params=_survey_params(trained.well))
    mu = pred[["mu_k", "mu_s"]].to_numpy()[0]
    np.testing.assert_allclose(mu, direct_mu(trained), rtol=1e-6, atol=1e-9)
    assert pred["warnings"][0] == "; ".join(
        survey_warnings(trained.estimator, trained.length, trained.well)
    )
    sharp = {"survey_md_m": [0.0, 30.0, 200.0, 7000.0], "survey_inc_deg": [0.0, 0.0, 80.0, 80.0]}
    assert (
        "has a shape unlike the training wells'"
        in model.predict(request, params=sharp)["warnings"][0]
    )
    with pytest.raises(InputError, match="one value per station, got 4 depths and 3"):
        model.predict(request, params={**sharp, "survey_inc_deg": [0.0, 0.0, 80.0]})

    monkeypatch.setenv("MLFLOW_TRACKING_URI", trained.uri)
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    argv = ["estimate", "-i", csv, "-L", trained.length, "-m", LATEST, "--well", trained.survey]
    assert run_cli(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    # the registry holds the dual PINN alone: its own μ, and the JSON and a warning say so
    np.testing.assert_allclose([doc["mu_k"], doc["mu_s"]], direct_mu(trained), rtol=1e-6, atol=1e-9)
    assert doc["model"]["kind"] == "mlflow" and doc["model"]["run_id"]
    assert doc["mu_source"] == "dual_pinn" and set(doc["members"]) == {"dual_pinn"}
    (warned,) = [w for w in doc["warnings"] if w.startswith("no μ interval")]
    assert "μ is the dual PINN's alone" in warned


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_mlflow_models_serve_answers_the_documented_request(trained, tmp_path):
    port = _free_port()
    bin_dir = Path(sys.executable).parent  # mlflow starts `uvicorn` from PATH
    env = dict(os.environ, MLFLOW_TRACKING_URI=trained.uri)
    env["PATH"] = f"{bin_dir}{os.pathsep}{env['PATH']}"
    cmd = [bin_dir / "mlflow", "models", "serve", "-m", LATEST, "--env-manager", "local"]
    cmd += ["-p", port]
    # its own session, so that the uvicorn worker it starts is stopped with it
    with subprocess.Popen(
        [str(c) for c in cmd],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    ) as server:
        try:
            deadline = time.monotonic() + 90
            while True:
                try:
                    urllib.request.urlopen(f"http://127.0.0.1:{port}/ping", timeout=1)
                    break
                except OSError:
                    if time.monotonic() > deadline or server.poll() is not None:
                        pytest.fail("mlflow models serve did not come up")
                    time.sleep(0.5)
            body = {
                "inputs": {
                    "surface": trained.surface[None].tolist(),
                    "length_m": [trained.length],
                },
                "params": _survey_params(trained.well),
            }
            request = urllib.request.Request(
                f"http://127.0.0.1:{port}/invocations",
                data=json.dumps(body).encode(),
                headers={"Content-Type": "application/json"},
            )
            with urllib.request.urlopen(request, timeout=30) as response:
                answer = json.loads(response.read())
        finally:
            os.killpg(server.pid, signal.SIGTERM)
            server.wait(timeout=30)
    row = answer["predictions"][0]
    np.testing.assert_allclose([row["mu_k"], row["mu_s"]], direct_mu(trained), rtol=1e-6, atol=1e-9)


def test_registry_model_with_a_dead_tracking_server_is_refused_at_once(
    tmp_path, capsys, monkeypatch
):
    from drillpinn import tracking_check

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        uri = f"http://127.0.0.1:{s.getsockname()[1]}"  # closed: nothing listens
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    monkeypatch.setattr(tracking_check, "BUDGET_S", 1.5)
    t = np.arange(100) * 0.05
    csv = write_csv(
        tmp_path / "surface.csv",
        {"t_s": t, "omega_td_rad_per_s": np.full(100, 6.0), "tau_m_Nm": np.full(100, 2e4)},
    )
    argv = ["estimate", "-i", csv, "-L", 3000, "-m", LATEST, "-o", tmp_path / "e.json"]
    _refused(argv, capsys, tmp_path, f"tracking server {uri} does not answer")


def test_record_too_short_is_refused_before_the_model_or_torch_loads(trained, tmp_path):
    """The model's window comes from its file's header: a short record costs no model load
    (≈ 10 s before, #19)."""
    text, expected = _bad_tables()["too_short"]
    (tmp_path / "short.csv").write_text(text)
    argv = ["estimate", "-i", str(tmp_path / "short.csv"), "-L", "3000", "-m", str(trained.model)]
    probe = (
        "import sys; from drillpinn import cli; "
        f"rc = cli.main({argv!r}); print(rc, 'torch' in sys.modules)"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert done.stdout.split() == ["2", "False"], done.stderr
    assert expected in done.stderr and len(done.stderr.splitlines()) == 1


def test_estimate_imports_no_dataset_simulator_or_params_machinery(trained, tmp_path):
    """A whole `drillpinn estimate` process must stay within ≤ 3 s (README), almost all of it
    imports: the dataset module (simulator, numba), the typed params.yaml (pydantic, yaml),
    mlflow and matplotlib are not needed for a file model without --plot, nor the filter of
    the slow methods (drillpinn.assimilation, drillpinn.estimate_filter) for the default
    --method network."""
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    argv = ["estimate", "-i", str(csv), "-L", str(trained.length), "-m", str(trained.model)]
    heavy = ("numba", "pydantic", "yaml", "mlflow", "matplotlib", "lightning")
    probe = (
        "import sys; from drillpinn import cli; "
        f"rc = cli.main({argv!r}); "
        f"print(rc, [m for m in sys.modules if m.split('.')[0] in {heavy!r} "
        "or m.startswith(('drillpinn.data', 'drillpinn.config', 'drillpinn.sim.simulate', "
        "'drillpinn.assimilation', 'drillpinn.estimate_filter'))])"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "0 []", done.stderr


# ---------------------------------------------------------------------------------------------
# --method: the network, the filter, the hybrid

FILTER_FLAGS = ["--members", 4, "--n-depths", 5]


def _estimate(trained, tmp_path, method: str, *extra) -> tuple[int, dict, Path]:
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    out = tmp_path / f"{method}.json"
    argv = ["estimate", "-i", csv, "-L", trained.length, "-m", trained.model, "-o", out]
    if method != "network":
        argv += ["--method", method, *FILTER_FLAGS]
    rc = run_cli([*argv, *extra])
    return rc, (json.loads(out.read_text()) if rc == 0 else {}), out


def _keys(doc: dict) -> dict:
    """The document's keys, and those of its objects, one level down."""
    return {k: sorted(v) if isinstance(v, dict) else None for k, v in doc.items()}


def test_every_method_writes_the_same_json_keys(trained, tmp_path, capsys):
    docs, errs = {}, {}
    for method in ("network", "assimilation", "hybrid"):
        state, png = tmp_path / f"{method}.npz", tmp_path / f"{method}.png"
        rc, docs[method], _ = _estimate(
            trained, tmp_path, method, "--state-out", state, "--plot", png
        )
        assert rc == 0
        errs[method] = capsys.readouterr().err
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        with np.load(state) as z:
            assert z["omega"].shape[1] == (100 if method == "network" else 5)
            assert float(z["mu_k"]) == docs[method]["mu_k"]
    net, enkf, hyb = docs["network"], docs["assimilation"], docs["hybrid"]
    assert set(net) == set(enkf) == set(hyb)
    # the filter's objects have the same keys as each other; the network's are null
    assert _keys(enkf) == _keys(hyb)
    # objects of one kind of method, null in the other
    own = ("mu_spread", "filter", "interval", "members")
    assert {k: v for k, v in _keys(net).items() if k not in own} == {
        k: v for k, v in _keys(enkf).items() if k not in own
    }
    for doc in (enkf, hyb):  # the filter's spread is no calibrated interval
        assert doc["interval"] is doc["mu_k_interval"] is doc["mu_s_interval"] is None
    assert net["interval"]["mu_k"] == net["mu_k_interval"]
    assert [d["method"] for d in (net, enkf, hyb)] == ["network", "assimilation", "hybrid"]
    assert net["mu_spread"] is net["cost_s"] is net["filter"] is None
    for doc in (enkf, hyb):
        spread = doc["mu_spread"]
        assert 0 < spread["mu_k"] < 1 and 0 < spread["mu_s"] < 1
        assert "a spread, not a calibrated interval" in spread["meaning"]
        assert doc["cost_s"] > 0 and doc["filter"]["settings"]["n_members"] == 4
        assert doc["filter"]["seed"] == 0 and doc["driller"]["peak_torque_Nm"] > 0
        assert 0 < doc["mu_k"] < doc["mu_s"]
    # the hybrid starts from the dual PINN's own μ with the default relative spread
    prior, dual = hyb["filter"]["prior"], net["members"]["dual_pinn"]
    assert [prior["mu_k"], prior["mu_s"]] == [dual["mu_k"], dual["mu_s"]]
    assert net["mu_source"] == "pinn_cnn" and enkf["mu_source"] is hyb["mu_source"] is None
    assert prior["rel_std"] == pytest.approx([0.03, 0.11])
    assert enkf["filter"]["prior"]["kind"] == "default"
    # a progress bar on stderr for the filter methods only
    assert "assimilating" not in errs["network"]
    for method in ("assimilation", "hybrid"):
        assert f"{method}: assimilating 100%" in errs[method]


def test_the_network_json_is_the_old_one_plus_the_method_keys(trained, tmp_path):
    """--method network (the default) writes what `summary` wrote before the methods, every
    value the same, plus the method keys (null but `method`)."""
    rc, doc, _ = _estimate(trained, tmp_path, "network")
    assert rc == 0
    record = est.read_surface_csv(Path(doc["input"]["file"]))
    window = est.select_window(record, trained.estimator.seq_len, trained.estimator.duration)
    result = est.estimate_window(trained.estimator, window, trained.length)
    model = est.load_model(trained.model)
    from drillpinn.plausibility import missing_survey_check

    missing = missing_survey_check(trained.estimator.envelope, trained.estimator.physics_inputs)
    assert len(missing) == 1  # no --well: warned, so the window counts as doubtful
    source = est.mu_source(model)
    result = est.with_mu_source(source, result, window, trained.length)
    interval, notes = est.mu_interval(model, source, window, trained.length, result, True)
    # calibrated on the fixture's 2 validation wells: no upper bound at 90 %, and it says so
    assert interval is not None and interval["mu_k"][1] is interval["mu_s"][1] is None
    assert any("interval of mu_k, mu_s has no upper bound" in n for n in notes)
    notes = missing + notes
    old = est.summary(
        result,
        input_file=doc["input"]["file"],
        record=record,
        window=window,
        model=model,
        length=trained.length,
        envelope=trained.estimator.envelope,
        warnings=notes,
        interval=interval,
    )
    new = {"method": "network", "mu_spread": None, "cost_s": None, "filter": None}
    assert json.dumps(doc, sort_keys=True) == json.dumps({**old, **new}, sort_keys=True)
    assert {k: old[k] for k in new} == new  # summary's defaults are the network's


def test_the_filter_seed_makes_reruns_identical(trained, tmp_path):
    runs = [_estimate(trained, tmp_path, "assimilation", "--seed", seed)[1] for seed in (3, 3, 4)]
    mu = [(d["mu_k"], d["mu_s"], d["mu_spread"]["mu_k"], d["driller"]) for d in runs]
    assert mu[0] == mu[1] and mu[0][:3] != mu[2][:3]
    assert runs[0]["filter"]["seed"] == 3


def test_the_hybrid_prior_spread_can_be_set(trained, tmp_path):
    rc, doc, _ = _estimate(trained, tmp_path, "hybrid", "--prior-rel-std", 0.2, 1)
    assert rc == 0 and doc["filter"]["prior"]["rel_std"] == pytest.approx([0.2, 1.0])
    assert doc["filter"]["prior"]["mu_s_std"] == pytest.approx(doc["filter"]["prior"]["mu_s"])


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (["--method", "kalman"], "argument --method: invalid choice: 'kalman'"),
        (
            ["--method", "hybrid", "--prior-rel-std", 0, 0.1],
            "MUK = 0 is not allowed; must be in (0, 1]",
        ),
        (["--method", "hybrid", "--prior-rel-std", 0.03, 1.5], "MUS = 1.5 is not allowed"),
        (["--method", "hybrid", "--prior-rel-std", -0.1, 0.1], "MUK = -0.1 is not allowed"),
        (["--method", "hybrid", "--prior-rel-std", 0.1, "nan"], "MUS = nan is not allowed"),
        (["--method", "hybrid", "--prior-rel-std", 0.1], "expected 2 arguments"),
        (["--method", "hybrid", "--prior-rel-std", 0.1, "x"], "invalid float value: 'x'"),
        (["--prior-rel-std", 0.1, 0.1], "--prior-rel-std applies to --method hybrid, not network"),
        (
            ["--method", "assimilation", "--prior-rel-std", 0.1, 0.1],
            "--prior-rel-std applies to --method hybrid, not assimilation",
        ),
        (["--seed", 1], "--seed applies to --method assimilation or hybrid, not network"),
        (
            ["--method", "assimilation", "--mu-from", "pair"],
            "--mu-from applies to --method network, not assimilation",
        ),
        (["--mu-from", "cnn"], "argument --mu-from: invalid choice: 'cnn'"),
        (["--members", 8], "--members applies to --method assimilation or hybrid"),
        (["--method", "assimilation", "--members", 1], "'1' is not allowed; must be in 2 … 4096"),
        (["--method", "assimilation", "--seed", -1], "'-1' is not allowed; must be >= 0"),
    ],
)
def test_a_bad_method_option_is_refused_in_one_line(trained, tmp_path, capsys, extra, expected):
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    argv = ["estimate", "-i", csv, "-L", trained.length, "-m", trained.model]
    _refused([*argv, *extra, "-o", tmp_path / "e.json"], capsys, tmp_path, expected)
    # _refused read stderr: run again for the line count (nothing was written either time)
    run_cli([*argv, *extra])
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_the_command_restates_the_library_defaults():
    from drillpinn import estimate_filter as ef
    from drillpinn.cli import estimate as command

    assert command.METHODS == ef.METHODS and command.FILTER_METHODS == ef.FILTER_METHODS
    assert command.MU_FROM == est.MU_FROM
    assert command.PRIOR_REL_STD == ef.PRIOR_REL_STD
    assert command.DEFAULT_MEMBERS == ef.filter_settings().n_members


# ---------------------------------------------------------------------------------------------
# calibrated μ intervals


def _calibrated_copy(trained, folder: Path, sha: str | None = None, pair: bool = True) -> Path:
    """The trained estimator copied into `folder`, beside a calibration with finite bounds
    (log residuals uniform in ±0.05 on μk, ±0.2 on μs in the turning regime, half that when it
    sticks; 100 wells each) and, with `pair`, the CNN beside it and the pair's calibration (the
    same residuals at a quarter of the width)."""
    from drillpinn import intervals as iv

    folder.mkdir(parents=True, exist_ok=True)
    model = folder / "dual_pinn.estimator"
    model.write_bytes(trained.model.read_bytes())
    rng = np.random.default_rng(0)
    n = 200
    regimes = np.array(["sticks", "turns"] * (n // 2))
    scale = np.where(regimes == "turns", 1.0, 0.5)[:, None] * [0.05, 0.2]
    mu_hat = rng.uniform(0.2, 0.6, (n, 2))
    r = rng.uniform(-1, 1, (n, 2)) * scale
    cal = iv.Calibration.fit(
        mu_hat, mu_hat * np.exp(r), regimes, sha or iv.sha256_of(model), "synthetic"
    )
    if pair:
        cnn = folder / iv.COMPANION
        cnn.write_bytes((trained.models / "cnn.estimator").read_bytes())
        cal = cal.with_pair(
            mu_hat, mu_hat * np.exp(r / 4), regimes, iv.COMPANION, iv.sha256_of(cnn)
        )
    (folder / "dual_pinn.intervals.json").write_text(json.dumps(cal.to_json()))
    return model


@pytest.mark.parametrize("mu_from", ["pair", "dual_pinn"])
def test_the_network_reports_its_calibrated_interval(trained, tmp_path, capsys, mu_from):
    """The interval of the μ returned: by default the pair's, from the pair's calibration;
    with --mu-from dual_pinn the dual PINN's own μ and its own calibration."""
    model = _calibrated_copy(trained, tmp_path / "m")
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    out = tmp_path / "est.json"
    argv = ["estimate", "-i", csv, "-L", trained.length, "-m", model, "-o", out]
    assert run_cli([*argv, "--well", trained.survey, "--mu-from", mu_from]) == 0
    doc = json.loads(out.read_text())
    iv_doc = doc["interval"]
    pair, dual, _ = pair_mu(trained)
    expected = {"pair": ("pinn_cnn", pair), "dual_pinn": ("dual_pinn", dual)}[mu_from]
    assert doc["mu_source"] == iv_doc["mu_source"] == expected[0]
    np.testing.assert_allclose([doc["mu_k"], doc["mu_s"]], expected[1], rtol=1e-6, atol=1e-9)
    assert iv_doc["level"] == 0.9 and iv_doc["regime"] in ("sticks", "turns")
    assert iv_doc["calibration"] == str(tmp_path / "m" / "dual_pinn.intervals.json")
    assert 0 <= iv_doc["stuck_fraction"] <= 1 and iv_doc["n_wells"] == 100
    # the interval is the point estimate times exp(the regime's calibrated bounds), which
    # bracket it (the synthetic residuals are centred), and its width is the regime's
    cal = json.loads((tmp_path / "m" / "dual_pinn.intervals.json").read_text())
    own = cal["pair"] if mu_from == "pair" else cal
    # the synthetic calibration is by regime alone (rule "regime"): the group is the regime
    assert iv_doc["group"] == iv_doc["regime"] and iv_doc["start"] == "mid_operation"
    bounds = own["bounds"][iv_doc["group"]]["0.9"]
    for c, key in enumerate(("mu_k", "mu_s")):
        lo, hi = doc[f"{key}_interval"]
        assert lo < doc[key] < hi
        assert [lo, hi] == pytest.approx(list(doc[key] * np.exp(bounds[c])), rel=1e-12)
    half = {"sticks": 0.5, "turns": 1.0}[iv_doc["regime"]] * 0.2  # μs: ± that, uniform
    half /= 4 if mu_from == "pair" else 1  # the pair's residuals: a quarter as wide
    assert np.log(hi / lo) == pytest.approx(2 * 0.9 * half, rel=0.15)
    err = capsys.readouterr().err
    assert "μ interval" not in err and "alone" not in err
    assert not any("no upper bound" in w for w in doc["warnings"])  # 100 wells: bounded


def test_a_window_from_rest_takes_the_interval_of_its_group(trained, tmp_path):
    """With the calibrate stage's rule (regime and start), a window whose top drive is at rest
    at its first sample gets the bounds of its from-rest group, one that starts turning those
    of its mid-operation group: the JSON names both the start and the group."""
    from drillpinn import intervals as iv

    folder = tmp_path / "m"
    model = _calibrated_copy(trained, folder, pair=False)
    rng = np.random.default_rng(1)
    n = 400
    groups = np.array(list(iv.GROUP_RULES[iv.RULE]) * (n // 4))
    scale = np.where(np.char.endswith(groups, "from_rest"), 0.2, 0.05)[:, None]
    mu_hat = rng.uniform(0.2, 0.6, (n, 2))
    mu_true = mu_hat * np.exp(rng.uniform(-1, 1, (n, 2)) * scale)
    cal = iv.Calibration.fit(mu_hat, mu_true, groups, iv.sha256_of(model), "s", rule=iv.RULE)
    (folder / "dual_pinn.intervals.json").write_text(json.dumps(cal.to_json()))
    widths = {}
    for start, first in (("from_rest", 0.0), ("mid_operation", 3.0)):
        columns = si_columns(trained)
        columns["omega_td_rad_per_s"] = columns["omega_td_rad_per_s"].copy()
        columns["omega_td_rad_per_s"][0] = first
        csv = write_csv(tmp_path / f"{start}.csv", columns)
        out = tmp_path / f"{start}.json"
        argv = ["estimate", "-i", csv, "-L", trained.length, "-m", model, "-o", out]
        assert run_cli([*argv, "--mu-from", "dual_pinn"]) == 0
        doc = json.loads(out.read_text())
        interval = doc["interval"]
        assert interval["start"] == start
        assert interval["group"] == f"{interval['regime']}/{start}"
        assert interval["n_wells"] == n // 4
        bounds = cal.bounds[interval["group"]]["0.9"]
        lo, hi = doc["mu_s_interval"]
        assert [lo, hi] == pytest.approx(list(doc["mu_s"] * np.exp(bounds[1])), rel=1e-12)
        widths[start] = np.log(hi / lo)
    assert widths["from_rest"] / widths["mid_operation"] == pytest.approx(4.0, rel=0.2)


def test_without_its_calibrated_cnn_the_mu_is_the_dual_pinns_with_a_warning(trained, tmp_path):
    """The CNN missing, another CNN, or a calibration written before the pair: μ and its
    interval are the dual PINN's own, and one warning says why."""
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    missing = _calibrated_copy(trained, tmp_path / "missing")
    (tmp_path / "missing" / "cnn.estimator").unlink()
    other = _calibrated_copy(trained, tmp_path / "other")
    (tmp_path / "other" / "cnn.estimator").write_bytes(trained.model.read_bytes())
    before = _calibrated_copy(trained, tmp_path / "before", pair=False)
    cases = (
        (missing, "which the calibration", "is missing"),
        (other, "is not the CNN calibrated with it", "rerun `dvc repro calibrate`"),
        (before, "calibrates no CNN to pair it with", "rerun `dvc repro calibrate`"),
    )
    dual = direct_mu(trained)
    for model, *expected in cases:
        out = tmp_path / "est.json"
        argv = ["estimate", "-i", csv, "-L", trained.length, "-m", model, "-o", out]
        assert run_cli([*argv, "--well", trained.survey]) == 0
        doc = json.loads(out.read_text())
        assert doc["mu_source"] == doc["interval"]["mu_source"] == "dual_pinn"
        np.testing.assert_allclose([doc["mu_k"], doc["mu_s"]], dual, rtol=1e-6, atol=1e-9)
        assert doc["mu_k_interval"] is not None  # the dual PINN's own calibration
        (warned,) = [w for w in doc["warnings"] if w.startswith("μ is the dual PINN's alone")]
        assert all(e in warned for e in expected), warned
        # the fallback is said once; it does not make the window doubtful
        assert not any("may not hold" in w for w in doc["warnings"]), doc["warnings"]


def test_no_interval_is_a_warning_not_a_silent_null(trained, tmp_path, capsys):
    """Without its calibration, or with another estimator's, the estimate is given with null
    intervals and one warning saying why."""
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    bare = tmp_path / "bare" / "dual_pinn.estimator"
    bare.parent.mkdir()
    bare.write_bytes(trained.model.read_bytes())
    foreign = _calibrated_copy(trained, tmp_path / "foreign", sha="0" * 64)
    for model, expected in ((bare, "is missing"), (foreign, "calibrates another estimator")):
        out = tmp_path / "est.json"
        assert run_cli(["estimate", "-i", csv, "-L", trained.length, "-m", model, "-o", out]) == 0
        doc = json.loads(out.read_text())
        assert doc["mu_k_interval"] is doc["mu_s_interval"] is doc["interval"] is None
        warned = [w for w in doc["warnings"] if w.startswith("no μ interval")]
        assert len(warned) == 1 and expected in warned[0], doc["warnings"]
        assert f"drillpinn: warning: {warned[0]}" in capsys.readouterr().err


def test_a_doubtful_window_says_its_interval_may_not_hold(trained, tmp_path):
    model = _calibrated_copy(trained, tmp_path / "m")
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    out = tmp_path / "est.json"
    length = 1000.0  # outside the trained range 1500–6000 m: warned
    assert run_cli(["estimate", "-i", csv, "-L", length, "-m", model, "-o", out]) == 0
    doc = json.loads(out.read_text())
    assert doc["mu_k_interval"] is not None
    assert any(
        "μ interval is calibrated on windows like the training" in w for w in doc["warnings"]
    )


# ---------------------------------------------------------------------------------------------
# the user's survey (--well)


def _survey(path: Path, md, inc) -> Path:
    pd.DataFrame({"md_m": md, "inc_deg": inc}).to_csv(path, index=False)
    return path


def test_the_well_s_own_survey_draws_no_warning_and_is_named(trained, tmp_path):
    """The networks take the geometry: `--well` gives them the well's drawn survey, inside
    the training wells' T₁ range (no warning); without it the default survey is assumed, and
    a warning says so instead of a silent answer."""
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    out = tmp_path / "est.json"
    argv = ["estimate", "-i", csv, "-L", trained.length, "-m", trained.model, "-o", out]
    assert run_cli([*argv, "--well", trained.survey]) == 0
    doc = json.loads(out.read_text())
    assert doc["survey"]["file"] == str(trained.survey)
    assert doc["survey"]["name"] == trained.well.name and doc["survey"]["given_to_networks"]
    assert not any("survey" in w for w in doc["warnings"])
    assert run_cli(argv) == 0  # without --well: null, the model block names the assumption
    doc = json.loads(out.read_text())
    assert doc["survey"] is None and doc["model"]["well"] == "wellB"
    (line,) = [w for w in doc["warnings"] if w.startswith("no survey given")]
    assert "assumed 'wellB'" in line and "--well survey.csv" in line
    assert "takes the well's geometry" in line and "trained on drawn surveys" in line


def test_a_survey_outside_the_training_wells_is_warned(trained, tmp_path):
    """A near-vertical well (10° at most) has a fraction of the training wells' friction
    torque per unit μ at this L: warned in one line (above the range: test_physics_inputs)."""
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    out = tmp_path / "est.json"
    base = ["estimate", "-i", csv, "-L", trained.length, "-m", trained.model, "-o", out]
    low, high = trained.estimator.physics_inputs.log_t1_range
    for name, md, inc, words in (("vertical", [0, 1000, 7000], [0, 5, 10], "near-vertical"),):
        path = _survey(tmp_path / f"{name}.csv", md, inc)
        assert run_cli([*base, "--well", path]) == 0
        doc = json.loads(out.read_text())
        t1 = doc["survey"]["unit_torque_Nm"]
        assert not math.exp(low) <= t1 <= math.exp(high), name
        (line,) = [w for w in doc["warnings"] if "friction torque per unit" in w]
        assert line.startswith(f"survey {name!r}")
        assert "outside the training wells'" in line and words in line


def test_a_model_blind_to_the_geometry_warns_with_the_torque_ratio(trained):
    """A network without geometry inputs, trained on wellB only (the references), assumes
    wellB: a near-vertical well (10° at most) has a fraction of wellB's friction torque per
    unit μ at this L, a late build to 85° exceeds wellB's 60°; each is one warning."""
    from drillpinn.plausibility import missing_survey_check, survey_check
    from drillpinn.sim.well import WellProfile

    envelope = trained.estimator.envelope
    blind = dataclasses.replace(envelope, well_source="checkpoint", surveys="one")
    vertical = WellProfile("vertical", (0.0, 1000.0, 5000.0), (0.0, 5.0, 10.0))
    info, notes = survey_check(vertical, blind, 3000.0, None)
    ratio = info["unit_torque_ratio"]
    assert 0 < ratio < 0.5
    (line,) = [w for w in notes if w.startswith("survey 'vertical'")]
    assert f"{ratio:.2f}× that of 'wellB'" in line and "do not take the geometry" in line
    late = WellProfile("late", (0.0, 1500.0, 2500.0, 5000.0), (0.0, 0.0, 85.0, 85.0))
    _, notes = survey_check(late, blind, 3000.0, None)
    assert any("inclination up to 85° against 60°" in w for w in notes)
    # such a model assumes its one trained survey, which the JSON names: no warning without
    # --well; trained on drawn surveys it would warn
    assert missing_survey_check(blind, None) == []
    assert len(missing_survey_check(envelope, None)) == 1


@pytest.mark.parametrize(
    "case, expected",
    [
        ("no_columns", "expected a depth column"),
        ("decreasing", "survey"),
        ("directory", "is not a file"),
        ("too_short", "is beyond the survey 'short'"),
    ],
)
def test_a_bad_survey_is_refused_in_one_line(trained, tmp_path, capsys, case, expected):
    csv = write_csv(tmp_path / "surface.csv", si_columns(trained))
    folder = tmp_path / "s"
    folder.mkdir()
    surveys = {
        "no_columns": folder / "no_columns.csv",
        "decreasing": _survey(folder / "decreasing.csv", [0, 2000, 1000], [0, 30, 60]),
        "directory": folder,
        "too_short": _survey(folder / "short.csv", [0, 1000], [0, 30]),
    }
    surveys["no_columns"].write_text("depth,angle\n0,0\n5000,60\n")
    out = tmp_path / "est.json"
    argv = ["estimate", "-i", csv, "-L", trained.length, "-m", trained.model, "-o", out]
    assert run_cli([*argv, "--well", surveys[case]]) == 2
    err = capsys.readouterr().err
    assert expected in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


def test_the_filter_simulates_the_given_survey(trained, tmp_path):
    """--well reaches the model-based methods: the filter's string lies in the user's well."""
    vertical = _survey(tmp_path / "vertical.csv", [0, 1000, 5000], [0, 5, 10])
    rc, doc, _ = _estimate(trained, tmp_path, "assimilation", "--well", vertical)
    assert rc == 0 and doc["filter"]["string"]["well"] == "vertical"
    assert doc["survey"]["name"] == "vertical"
