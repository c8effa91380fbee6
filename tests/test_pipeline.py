"""The simulate → split pipeline: stage functions, MLflow runs, atomic outputs, real `dvc repro`."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import mlflow
import numpy as np
import pytest
import yaml

from drillpinn.data.dataset import read_dataset
from drillpinn.data.split import read_split
from drillpinn.pipeline.simulate import run_simulate
from drillpinn.pipeline.split import run_split
from drillpinn.pipeline.stage import tracked_stage


def _runs(uri: str):
    mlflow.set_tracking_uri(uri)
    return mlflow.search_runs(experiment_names=["drillpinn"], output_format="list")


def test_stages_run_and_are_tracked(shrunk_params, tmp_path):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    data, split = tmp_path / "data" / "sim", tmp_path / "data" / "split"
    with tracked_stage("simulate", shrunk_params.simulate.model_dump(), tmp_path, uri, data) as m:
        m.update(run_simulate(shrunk_params.simulate, data, progress=False))
    with tracked_stage("split", shrunk_params.split.model_dump(), tmp_path, uri, data) as m:
        m.update(run_split(shrunk_params.split, data, split))

    ds = read_dataset(data)
    indices, norm = read_split(split)
    assert ds.n_wells == 8 and len(indices.val) == 2 and len(indices.train) == 6
    assert norm.tau_ref > 0

    runs = {r.info.run_name: r for r in _runs(uri)}
    assert set(runs) == {"simulate", "split"}
    for run in runs.values():
        assert run.info.status == "FINISHED"
        assert run.data.tags["git_commit"]
        assert len(run.data.tags["dataset_hash"]) == 64
    sim = runs["simulate"].data
    assert sim.params["simulate.n_wells"] == "8" and sim.params["simulate.variant"] == "reference"
    assert sim.metrics["n_wells"] == 8 and sim.metrics["simulate_wall_s"] > 0
    assert runs["split"].data.metrics["n_val"] == 2
    assert runs["split"].data.tags["dataset_hash"] == sim.tags["dataset_hash"]


@pytest.mark.parametrize("error", [RuntimeError("boom"), KeyboardInterrupt()])
def test_failed_stage_run_is_marked_failed(tmp_path, error):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    with pytest.raises(type(error)), tracked_stage("simulate", {"seed": 1}, tmp_path, uri):
        raise error
    (run,) = _runs(uri)
    assert run.info.status == "FAILED"
    assert mlflow.active_run() is None


def test_interrupted_write_keeps_previous_dataset(shrunk_params, tmp_path, monkeypatch):
    data = tmp_path / "data" / "sim"
    run_simulate(shrunk_params.simulate, data, progress=False)
    before = sorted(p.name for p in data.iterdir())
    first = np.load(data / "omega.npy")

    import drillpinn.data.dataset as dataset_mod

    def half_write(ds, directory):
        (directory / "manifest.parquet").write_bytes(b"partial")
        raise KeyboardInterrupt

    monkeypatch.setattr(dataset_mod, "write_dataset", half_write)
    other = shrunk_params.simulate.model_copy(update={"seed": 5})
    with pytest.raises(KeyboardInterrupt):
        run_simulate(other, data, progress=False)
    assert sorted(p.name for p in data.iterdir()) == before
    np.testing.assert_array_equal(np.load(data / "omega.npy"), first)
    assert [p.name for p in data.parent.iterdir()] == ["sim"]  # no temporary left behind


@pytest.mark.slow
def test_dvc_repro_on_shrunk_params(shrunk_project, shrunk_mapping, dvc):
    proj, env = shrunk_project

    first = dvc(proj, env, "repro", "split")
    assert "Running stage 'simulate'" in first and "Running stage 'split'" in first
    assert read_dataset(proj / "data" / "sim").n_wells == 8
    assert (proj / "data" / "split" / "indices.json").is_file()

    again = dvc(proj, env, "repro", "split")
    assert "Running stage" not in again

    raw = yaml.safe_load((proj / "params.yaml").read_text())
    raw["split"]["seed"] = 123
    (proj / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    changed = dvc(proj, env, "repro", "split")
    assert "Running stage 'split'" in changed and "Running stage 'simulate'" not in changed

    names = sorted(r.info.run_name for r in _runs(env["MLFLOW_TRACKING_URI"]))
    assert names == ["simulate", "split", "split"]

    # the rest of the DAG: the test wells, train and evaluate, then nothing left to do
    out = dvc(proj, env, "repro", "evaluate")
    assert "Running stage 'simulate_test'" in out and "Running stage 'simulate_suites'" in out
    assert "Running stage 'train'" in out and "Running stage 'evaluate'" in out
    assert "Running stage 'calibrate'" in out
    assert "Running stage 'simulate'" not in out
    metrics = json.loads((proj / "reports" / "metrics.json").read_text())
    assert set(metrics) == {"val", "test", "test_subset", "suites"}
    n_filter = shrunk_mapping["evaluate"]["assimilation"]["n_wells"]
    assert metrics["test_subset"]["model_based"]["n_wells"] == n_filter
    assert metrics["suites"]["mid_operation"]["dual_pinn"]["n_wells"] == 2
    assert (proj / "data" / "suites" / "logger" / "surface.npy").is_file()
    assert (proj / "reports" / "robustness.md").is_file()
    assert metrics["test"]["dual_pinn"]["n_wells"] == shrunk_mapping["test"]["n_wells"]
    assert (proj / "models" / "dual_pinn.ckpt").is_file()
    assert (proj / "models" / "dual_pinn.estimator").is_file()
    cal = json.loads((proj / "models" / "dual_pinn.intervals.json").read_text())
    assert (
        cal["estimator_sha256"]
        == hashlib.sha256((proj / "models" / "dual_pinn.estimator").read_bytes()).hexdigest()
    )
    shipped = proj / "src" / "drillpinn" / "shipped" / "dual_pinn.intervals.json"
    assert json.loads(shipped.read_text()) == cal  # beside the shipped copy of the same model
    assert "Running stage" not in dvc(proj, env, "repro", "evaluate")
    shown = dvc(proj, env, "metrics", "show")
    assert "test.dual_pinn.mu_k_rel_err" in shown and "val.cnn.mu_s_rel_err" in shown
    # a training fingerprint includes the split: another split seed retrains, not reuses
    raw = yaml.safe_load((proj / "params.yaml").read_text())
    raw["split"]["seed"] = 321
    (proj / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    again = dvc(proj, env, "repro", "evaluate")
    assert "Running stage 'train'" in again and "Running stage 'simulate_test'" not in again
    assert "Running stage 'simulate_suites'" in again  # the noise scale is the training wells'
    state = json.loads((proj / "models" / "cnn" / "state.json").read_text())
    assert state["complete"]

    # a refused value stops dvc repro at the validate stage, before any output is removed
    kept = {p: (proj / p).read_bytes() for p in ("reports/metrics.json", "reports/report.md")}
    raw["evaluate"]["latency_repeats"] = 0
    (proj / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    refused = subprocess.run(
        [str(Path(sys.executable).parent / "dvc"), "repro", "evaluate"],
        cwd=proj,
        env=env,
        capture_output=True,
        text=True,
    )
    assert refused.returncode != 0
    assert "evaluate.latency_repeats = 0" in refused.stderr + refused.stdout
    assert "Running stage 'evaluate'" not in refused.stdout
    assert {p: (proj / p).read_bytes() for p in kept} == kept
    assert (proj / "reports" / "figures").is_dir() and (proj / "models" / "cnn.ckpt").is_file()

    # a field window range with no whole second used to pass validation and crash simulate
    # after DVC had removed data/sim; it is refused first now, and data/sim stays
    raw["evaluate"]["latency_repeats"] = 1
    raw["simulate"]["field"]["window_start_s"] = [1.5, 1.7]
    (proj / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    sim_kept = (proj / "data" / "sim" / "manifest.parquet").read_bytes()
    refused = subprocess.run(
        [str(Path(sys.executable).parent / "dvc"), "repro", "evaluate"],
        cwd=proj,
        env=env,
        capture_output=True,
        text=True,
    )
    assert refused.returncode != 0
    assert "window_start_s = [1.5, 1.7] holds no whole second" in refused.stderr + refused.stdout
    assert "Running stage 'simulate'" not in refused.stdout
    assert (proj / "data" / "sim" / "manifest.parquet").read_bytes() == sim_kept
