"""The trained default that ships: the default pipeline's dual PINN, as DVC recorded it, and
what `drillpinn estimate` uses in a directory without a model of its own."""

from __future__ import annotations

import hashlib
import json

import pytest
import yaml

from drillpinn import cli
from drillpinn.estimator import Estimator
from drillpinn.intervals import COMPANION, PAIR, Calibration, sha256_of
from drillpinn.shipped import ESTIMATOR, PROJECT_PATH

SHIPPED_INTERVALS = "src/drillpinn/shipped/dual_pinn.intervals.json"
SHIPPED_CNN = "src/drillpinn/shipped/cnn.estimator"
REFERENCE_CSV = "wellB_L3000_mus0.50_muk0.30_60rpm_100s_surface_20hz.csv"


def test_shipped_file_is_the_default_runs_output(repo_root):
    assert ESTIMATOR == (repo_root / PROJECT_PATH).resolve()
    lock = yaml.safe_load((repo_root / "dvc.lock").read_text())
    (out,) = [o for o in lock["stages"]["train"]["outs"] if o["path"] == PROJECT_PATH.as_posix()]
    assert hashlib.md5(ESTIMATOR.read_bytes()).hexdigest() == out["md5"]
    # the same bytes as the stage's own models/dual_pinn.estimator output
    (model,) = [
        o for o in lock["stages"]["train"]["outs"] if o["path"] == "models/dual_pinn.estimator"
    ]
    assert model["md5"] == out["md5"]
    est = Estimator.load(ESTIMATOR)
    assert est.has_field and est.seq_len == 2001
    # its μ-interval calibration: the calibrate stage's output, made for these bytes
    (cal_out,) = [o for o in lock["stages"]["calibrate"]["outs"] if o["path"] == SHIPPED_INTERVALS]
    calibration = ESTIMATOR.parent / "dual_pinn.intervals.json"
    assert hashlib.md5(calibration.read_bytes()).hexdigest() == cal_out["md5"]
    cal = Calibration.load(calibration, sha256_of(ESTIMATOR))
    assert sum(cal.n_wells.values()) >= 100 and not cal.pooled  # the default's calibration wells
    # the pair's CNN beside it: the calibrate stage's output, the train stage's CNN, the bytes
    # the calibration names
    cnn = ESTIMATOR.with_name(COMPANION)
    (cnn_out,) = [o for o in lock["stages"]["calibrate"]["outs"] if o["path"] == SHIPPED_CNN]
    (cnn_model,) = [
        o for o in lock["stages"]["train"]["outs"] if o["path"] == "models/cnn.estimator"
    ]
    assert hashlib.md5(cnn.read_bytes()).hexdigest() == cnn_out["md5"] == cnn_model["md5"]
    assert cal.pair is not None and cal.pair.companion == COMPANION
    assert cal.pair.companion_sha256 == sha256_of(cnn)
    assert cal.pair.calibration.n_wells == cal.n_wells
    assert not Estimator.load(cnn).has_field


def test_estimate_without_a_project_model_uses_the_shipped_default(
    tmp_path, monkeypatch, reference_dir, capsys
):
    monkeypatch.chdir(tmp_path)  # no models/ here
    out = tmp_path / "est.json"
    rc = cli.main(
        [
            "estimate",
            "--input",
            str(reference_dir / REFERENCE_CSV),
            "--length",
            "3000",
            "--out",
            str(out),
        ]
    )
    assert rc == 0, capsys.readouterr().err
    est = json.loads(out.read_text())
    assert est["model"]["source"] == str(ESTIMATOR)
    assert "the trained default shipped with drillpinn" in capsys.readouterr().err
    # the reference run (wellB, L = 3000 m, μs = 0.5, μk = 0.3, 60 rpm, 100 s from rest) is
    # inside the training envelope: the shipped model must find its friction within the worst
    # test-well errors (|Δμk| 0.011, |Δμs| 0.057)
    assert est["mu_k"] == pytest.approx(0.30, abs=0.02)
    assert est["mu_s"] == pytest.approx(0.50, abs=0.06)
    # with its calibrated 90 % interval, which brackets the estimate
    for key in ("mu_k", "mu_s"):
        lo, hi = est[f"{key}_interval"]
        assert lo < est[key] < hi
    assert est["interval"]["calibration"] == str(ESTIMATOR.parent / "dual_pinn.intervals.json")
    # the pair's μ, with the shipped CNN, and no warning that it fell back
    assert est["mu_source"] == est["interval"]["mu_source"] == PAIR
    assert est["members"]["cnn"]["file"] == str(ESTIMATOR.with_name(COMPANION))
    assert not any("alone" in w for w in est["warnings"]), est["warnings"]
