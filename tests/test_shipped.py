"""The trained default that ships: the default pipeline's dual PINN, as DVC recorded it, and
what `drillpinn estimate` uses in a directory without a model of its own."""

from __future__ import annotations

import hashlib
import json

import pytest
import yaml

from drillpinn import cli
from drillpinn.estimator import Estimator
from drillpinn.shipped import ESTIMATOR, PROJECT_PATH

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
