"""The train stage under Lightning DDP on 2 CPU processes (gloo) against one process at the same
effective batch (issue 18 item 5), both in a project of the shrunk params."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import mlflow
import numpy as np
import pytest
import yaml

from drillpinn.data.dataset import read_dataset
from drillpinn.data.split import read_split
from drillpinn.estimator import Estimator
from drillpinn.pipeline import train as train_stage
from drillpinn.pipeline.stage import run_tracked

GLOBAL_BATCH = 2
DEVICES = 2
# The dual PINN's runs see the same batches and draws (datamodule.py, module.py), so they
# differ only in the order of float32 sums: DDP all-reduces two half-batch gradients where one
# process sums over the batch, and averages the validation loss over the ranks. Over 6 optimiser
# steps that moved its metrics by at most 6e-7 relative (measured); 1e-5 leaves room for another
# CPU's kernels, while scoring one rank's validation well only, training on half the wells or
# drawing other label or collocation points is off by percents.
RTOL_DUAL = 1e-5
# The residual losses are small differences of large terms (the top-drive BC residual compares
# the lift's filtered surface torque with the raw one, models/boundary.py), so the same float32
# reordering shows relatively larger there: measured 1.4e-5 at most.
RTOL_RESIDUAL = 1e-4
# The CNN's BatchNorm normalises by each rank's wells on CPUs (torch's SyncBatchNorm is GPU-only):
# measured 2.5e-3 relative at most.
RTOL_CNN = 2e-2


def _tolerance(key: str) -> float:
    if key.startswith("cnn/"):
        return RTOL_CNN
    residual = ("loss_bc", "loss_pde", "loss_raw_", "weighted_bc", "weighted_pde")
    return RTOL_RESIDUAL if any(r in key for r in residual) else RTOL_DUAL


def _write_params(project: Path, raw: dict, **train) -> None:
    raw = {**raw, "train": {**raw["train"], **train}}
    (project / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))


def _stage_metrics(uri: str) -> dict[str, float]:
    """The validation metrics of the train stage's run, after checking its MLflow runs: one
    stage run and one nested run per estimator (so no second rank opened any)."""
    mlflow.set_tracking_uri(uri)
    runs = mlflow.search_runs(experiment_names=["drillpinn"], output_format="list")
    assert sorted(r.info.run_name for r in runs) == ["train", "train/cnn", "train/dual_pinn"]
    assert all(r.info.status == "FINISHED" for r in runs)
    (stage,) = [r for r in runs if r.info.run_name == "train"]
    return {k: v for k, v in stage.data.metrics.items() if "/val/" in k}


def _train_in_process(project: Path) -> dict[str, float]:
    uri = f"sqlite:///{project / 'mlflow.db'}"
    run_tracked("train", train_stage.run, project, uri)
    return _stage_metrics(uri)


def _train_ddp(project: Path, repo_root: Path) -> dict[str, float]:
    """The stage as its own command: Lightning's `ddp` starts rank 1 by running the command
    again, which inside pytest would be pytest."""
    uri = f"sqlite:///{project / 'mlflow.db'}"
    env = {**os.environ, "MLFLOW_TRACKING_URI": uri, "OMP_NUM_THREADS": "1"}
    done = subprocess.run(
        [sys.executable, str(repo_root / "stages" / "train.py")],
        cwd=project,
        env=env,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return _stage_metrics(uri)


@pytest.fixture
def project(shrunk_data, tmp_path) -> Path:
    def make(name: str) -> Path:
        proj = tmp_path / name
        proj.mkdir()
        (proj / "dvc.yaml").write_text("stages: {}\n")  # marks the project root
        (proj / "data").symlink_to(shrunk_data[0].parent)
        return proj

    return make


def test_ddp_on_two_cpu_processes_matches_one_process(
    project, shrunk_mapping, shrunk_data, repo_root
):
    data, split = shrunk_data
    indices, _ = read_split(split)
    # the batches match only when the wells divide evenly among batches and ranks
    assert len(indices.train) % GLOBAL_BATCH == 0 and len(indices.val) % DEVICES == 0
    common = {"epochs": 2, "accelerator": "cpu", "num_nodes": 1}
    single_dir, ddp_dir = project("single"), project("ddp")
    _write_params(
        single_dir, shrunk_mapping, batch_size=GLOBAL_BATCH, devices=1, strategy="auto", **common
    )
    _write_params(
        ddp_dir,
        shrunk_mapping,
        batch_size=GLOBAL_BATCH // DEVICES,
        devices=DEVICES,
        strategy="ddp",
        **common,
    )
    single = _train_in_process(single_dir)
    ddp = _train_ddp(ddp_dir, repo_root)
    assert {"dual_pinn/val/mu_k_rel_err", "dual_pinn/val/omega_rel_l2", "cnn/val/score"} <= set(
        single
    )
    assert set(ddp) == set(single)
    off = {
        key: (value, ddp[key])
        for key, value in sorted(single.items())
        if ddp[key] != pytest.approx(value, rel=_tolerance(key), abs=1e-9)
    }
    assert not off, f"(single process, DDP) beyond tolerance: {off}"

    # the DDP run's estimator (written by rank 0 only) loads and agrees with the single run's
    ds = read_dataset(data)
    ids = np.asarray(indices.val)
    surface, length = np.asarray(ds.surface[ids]), ds.manifest["length_m"].to_numpy()[ids]
    wells = ds.wells(ids)
    mu = {
        name: Estimator.load(d / "models" / "dual_pinn.estimator").mu(surface, length, wells)
        for name, d in (("single", single_dir), ("ddp", ddp_dir))
    }
    assert np.all(np.isfinite(mu["ddp"]))
    np.testing.assert_allclose(mu["ddp"], mu["single"], rtol=RTOL_DUAL)
