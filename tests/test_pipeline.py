"""The simulate → split pipeline: stage functions, MLflow runs, atomic outputs, real `dvc repro`."""

from __future__ import annotations

import copy
import hashlib
import json
import re
import shutil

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


def _ran(out: str) -> set[str]:
    """The stages a `dvc repro` output says it ran."""
    return set(re.findall(r"Running stage '(\w+)'", out))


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

    # validate is always_changed (it checks the MLflow store too): it runs, and its
    # byte-identical stamp reruns nothing below it
    again = dvc(proj, env, "repro", "split")
    assert _ran(again) == {"validate"}, again
    assert (proj / "data" / "params_ok.json").read_text() == '{"params.yaml": "valid"}\n'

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
    # the calibrate stage registered the product, the pair with its calibration, in its run
    client = mlflow.MlflowClient(env["MLFLOW_TRACKING_URI"])
    (version,) = client.search_model_versions("name = 'drillpinn-pair'")
    runs = {r.info.run_id: r.info.run_name for r in _runs(env["MLFLOW_TRACKING_URI"])}
    assert runs[version.run_id] == "calibrate"
    assert _ran(dvc(proj, env, "repro", "evaluate")) == {"validate"}
    shown = dvc(proj, env, "metrics", "show")
    assert "test.dual_pinn.mu_k_rel_err" in shown and "val.cnn.mu_s_rel_err" in shown
    # another split reaches train and the suites (the noise scale is the training wells'),
    # not the test wells; that train then retrains rather than reusing its checkpoint is
    # tests/training/test_fingerprint.py's (a second full repro here cost a minute of CI)
    raw = yaml.safe_load((proj / "params.yaml").read_text())
    raw["split"]["seed"] = 321
    (proj / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    dvc(proj, env, "repro", "split")
    status = dvc(proj, env, "status")
    stale = {line.strip().rstrip(":") for line in status.splitlines() if line.endswith(":")}
    assert {"train", "simulate_suites"} <= stale and "simulate_test" not in stale, status
    raw["split"]["seed"] = 123  # back to the split everything was built on
    (proj / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    dvc(proj, env, "repro", "split")
    assert _ran(dvc(proj, env, "repro", "evaluate")) == {"validate"}

    # a refused value stops dvc repro at the validate stage, before any output is removed
    kept_paths = (
        "reports/metrics.json",
        "reports/report.md",
        "reports/metrics_full.json",
        "reports/plots/mu_estimates.csv",
        "data/sim/manifest.parquet",
        "models/cnn.ckpt",
    )
    kept = {p: (proj / p).read_bytes() for p in kept_paths}
    valid = copy.deepcopy(raw)
    raw["evaluate"]["latency_repeats"] = 0
    (proj / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    refused = dvc(proj, env, "repro", "evaluate", refused=True)
    assert "evaluate.latency_repeats = 0" in refused
    assert _ran(refused) == {"validate"}
    assert {p: (proj / p).read_bytes() for p in kept} == kept
    assert (proj / "reports" / "figures").is_dir()

    # a field window range with no whole second used to pass validation and crash simulate
    # after DVC had removed data/sim; it is refused first now, and data/sim stays
    raw["evaluate"]["latency_repeats"] = 1
    raw["simulate"]["field"]["window_start_s"] = [1.5, 1.7]
    (proj / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    refused = dvc(proj, env, "repro", "evaluate", refused=True)
    assert "window_start_s = [1.5, 1.7] holds no whole second" in refused
    assert _ran(refused) == {"validate"}
    assert {p: (proj / p).read_bytes() for p in kept} == kept

    # dvc exp run -S applies the value to params.yaml, then runs the same pipeline: refused at
    # validate, nothing removed, and params.yaml keeps the bad value (the README says so and
    # how to get it back)
    (proj / "params.yaml").write_text(yaml.safe_dump(valid, sort_keys=False))
    refused = dvc(proj, env, "exp", "run", "-S", "simulate.n_wells=-5", refused=True)
    assert "simulate.n_wells = -5" in refused
    assert _ran(refused) == {"validate"}
    assert {p: (proj / p).read_bytes() for p in kept} == kept
    assert yaml.safe_load((proj / "params.yaml").read_text())["simulate"]["n_wells"] == -5
    (proj / "params.yaml").write_text(yaml.safe_dump(valid, sort_keys=False))

    # a broken tracking store with params.yaml unchanged: validate runs anyway (always_changed)
    # and stops the pipeline before any stage removes its outputs
    dead = {**env, "MLFLOW_TRACKING_URI": f"sqlite:///{proj / 'no' / 'such' / 'mlflow.db'}"}
    refused = dvc(proj, dead, "repro", "evaluate", refused=True)
    assert f"tracking store {dead['MLFLOW_TRACKING_URI']}: directory" in refused
    assert _ran(refused) == {"validate"}
    assert {p: (proj / p).read_bytes() for p in kept} == kept

    # the refusals removed only the stamp: the next repro writes it again, and nothing reruns
    assert _ran(dvc(proj, env, "repro", "evaluate")) == {"validate"}
    # what a stage that fails after it started loses (DVC removed its outputs first) comes back
    # from the cache with the command the README gives
    split_kept = (proj / "data" / "split" / "indices.json").read_bytes()
    shutil.rmtree(proj / "data" / "split")
    dvc(proj, env, "checkout", "data/split")
    assert (proj / "data" / "split" / "indices.json").read_bytes() == split_kept
