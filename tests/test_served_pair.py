"""The pair as a registered MLflow model (`drillpinn.serving_pair`): it answers what
`drillpinn estimate` answers on the estimator files, μ and interval, and is logged only from a
calibration that names its CNN."""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import mlflow
import numpy as np
import pytest

from drillpinn import cli, tracking
from drillpinn.errors import InputError
from drillpinn.estimate import read_surface_csv, select_window
from drillpinn.estimator import Estimator
from drillpinn.intervals import COMPANION, PAIR
from drillpinn.serving_pair import OUTPUT_COLUMNS, PAIR_MODEL, log_pair, pair_files
from drillpinn.shipped import ESTIMATOR

REFERENCE_CSV = "wellB_L3000_mus0.50_muk0.30_60rpm_100s_surface_20hz.csv"
SHIPPED = ("dual_pinn.estimator", COMPANION, "dual_pinn.intervals.json")


def _pair_folder(folder: Path) -> Path:
    folder.mkdir()
    for name in SHIPPED:
        shutil.copyfile(ESTIMATOR.with_name(name), folder / name)
    return folder / "dual_pinn.estimator"


@pytest.mark.slow
def test_the_registered_pair_answers_as_estimate_does(tmp_path, reference_dir, capsys, monkeypatch):
    model_file = _pair_folder(tmp_path / "models")
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    tracking.configure(uri, tmp_path)
    with tracking.tracked_run("calibrate"):
        log_pair(model_file, Estimator.load(model_file).seq_len)
    mlflow.set_tracking_uri(uri)
    model = mlflow.pyfunc.load_model(f"models:/{PAIR_MODEL}@latest")

    csv = reference_dir / REFERENCE_CSV
    argv = ["estimate", "-i", str(csv), "-L", "3000", "-m", str(model_file)]
    assert cli.main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["mu_source"] == PAIR  # the command's own answer on the files: the pair's
    window = select_window(read_surface_csv(csv), 2001, 100.0)
    other = window.surface * np.array([1.0, 1.15])  # a second well: 15 % more torque
    pred = model.predict(
        {"surface": np.stack([window.surface, other]), "length_m": np.array([3000.0, 3000.0])}
    )
    assert list(pred.columns) == list(OUTPUT_COLUMNS) and len(pred) == 2
    row = pred.iloc[0]
    np.testing.assert_allclose([row.mu_k, row.mu_s], [doc["mu_k"], doc["mu_s"]], rtol=1e-6)
    interval = doc["interval"]
    for c in ("mu_k", "mu_s"):
        lo, hi = interval[c]
        np.testing.assert_allclose([row[f"{c}_lo"], row[f"{c}_hi"]], [lo, hi], rtol=1e-6)
        assert row[f"{c}_lo"] <= row[c] <= row[f"{c}_hi"]
    assert row.group == interval["group"] and row.mu_source == PAIR
    assert row.warnings.startswith("no survey given: the estimate assumed 'wellB'")
    assert row.warnings == "; ".join(doc["warnings"])  # the command's, in its order
    # a well with more torque has more friction
    assert pred.iloc[1].mu_k > row.mu_k and pred.iloc[1].mu_s > row.mu_s

    # a window the command refuses (a flatline) is refused here too, in its words
    with pytest.raises(InputError, match="flat"):
        model.predict({"surface": np.ones((1, 2001, 2)), "length_m": np.array([3000.0])})
    # a window of another length: refused by the logged signature, before the model runs
    with pytest.raises(mlflow.exceptions.MlflowException, match="does not match expected shape"):
        model.predict({"surface": window.surface[None, :100], "length_m": np.array([3000.0])})

    # `estimate --model models:/drillpinn-pair@latest` reads the registered folder as the files:
    # the same μ, members and interval, each file named by the URI, the download removed after
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    downloads = tmp_path / "tmp"
    downloads.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(downloads))
    latest = f"models:/{PAIR_MODEL}@latest"
    assert cli.main(["estimate", "-i", str(csv), "-L", "3000", "-m", latest]) == 0
    served = json.loads(capsys.readouterr().out)
    assert served["mu_source"] == PAIR and served["model"]["kind"] == "mlflow"
    assert served["model"]["source"] == latest and served["model"]["run_id"]
    for key in ("mu_k", "mu_s"):
        np.testing.assert_allclose(served[key], doc[key], rtol=1e-12)
        np.testing.assert_allclose(served["interval"][key], interval[key], rtol=1e-12)
        for member in ("dual_pinn", "cnn"):
            assert served["members"][member][key] == doc["members"][member][key]
    assert served["interval"]["group"] == interval["group"]
    assert served["members"]["cnn"]["file"] == f"{latest} (pair/{COMPANION})"
    assert served["interval"]["calibration"] == f"{latest} (pair/dual_pinn.intervals.json)"
    assert served["warnings"] == doc["warnings"]  # no "no μ interval", no fallback
    assert list(downloads.iterdir()) == []


def test_a_pair_is_logged_only_with_its_own_calibration(tmp_path):
    model_file = _pair_folder(tmp_path / "models")
    assert set(pair_files(model_file)) == set(SHIPPED)
    cnn = model_file.with_name(COMPANION)
    cnn.write_bytes(cnn.read_bytes() + b"\0")  # another CNN than the calibrated one
    with pytest.raises(InputError, match=r"make no pair: .* is not the CNN calibrated with it"):
        pair_files(model_file)
    cnn.unlink()
    missing = r"make no pair: .* its CNN .*cnn.estimator, which .* is missing"
    with pytest.raises(InputError, match=missing):
        pair_files(model_file)
    calibration = model_file.with_name("dual_pinn.intervals.json")
    doc = json.loads(calibration.read_text())
    doc.pop("pair")
    shutil.copyfile(ESTIMATOR.with_name(COMPANION), cnn)
    calibration.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"make no pair: .* calibrates no CNN"):
        pair_files(model_file)
