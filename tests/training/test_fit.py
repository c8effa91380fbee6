"""Training on the shrunk real config: logged keys, exported model, exact resume."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd
import pytest
import torch
from lightning.pytorch.callbacks import Callback

from drillpinn import tracking
from drillpinn.argtypes import CommandFailed
from drillpinn.data.dataset import read_dataset
from drillpinn.estimator import Estimator
from drillpinn.pipeline.train import export_trained
from drillpinn.training.fit import ESTIMATORS, FitBudget, fit, runs_in_parallel


def _fit(params, data, split, tmp_path, export=False, **kw):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    tracking.configure(uri, tmp_path)
    with tracking.tracked_run("train"):
        out = fit(
            params.train,
            params.simulate,
            data,
            split,
            tmp_path / "models",
            uri,
            progress=False,
            **kw,
        )
        if export:  # the train stage's export of what fit returned
            export_trained(tmp_path / "models", out)
    return out, uri


def test_fit_logs_metrics_and_exports_a_servable_model(shrunk_params, shrunk_data, tmp_path):
    data, split = shrunk_data
    results, uri = _fit(
        shrunk_params,
        data,
        split,
        tmp_path,
        budget=FitBudget(max_epochs=1),
        export=True,
    )
    assert set(results) == {"dual_pinn", "cnn"}
    for name, trained in results.items():  # fit returns what it trained: these weights
        assert trained.name == name
        assert trained.checkpoint == tmp_path / "models" / f"{name}.ckpt"
        saved = torch.load(trained.checkpoint, map_location="cpu", weights_only=True)
        for key, value in trained.network.state_dict().items():
            torch.testing.assert_close(saved["state_dict"][f"model.{key}"], value)
    for key in (
        "val/mu_k_rel_err",
        "val/mu_s_rel_err",
        "val/omega_rel_l2",
        "val/tau_rel_l2",
        "val/score",
        "val/loss_pde",
        "val/loss_bc",
    ):
        assert np.isfinite(results["dual_pinn"].metrics[key]), key
    cnn_metrics = results["cnn"].metrics
    assert "val/mu_k_rel_err" in cnn_metrics and "val/omega_rel_l2" not in cnn_metrics
    assert (tmp_path / "models" / "dual_pinn.ckpt").is_file()
    assert (tmp_path / "models" / "cnn.ckpt").is_file()
    history = pd.read_csv(tmp_path / "models" / "dual_pinn" / "history.csv")
    assert {"train/loss_l2", "train/weighted_pde", "val/mu_k_rel_err"} <= set(history.columns)
    assert history["val/mu_k_rel_err"].notna().sum() == 1

    mlflow.set_tracking_uri(uri)
    runs = {
        r.info.run_name: r
        for r in mlflow.search_runs(experiment_names=["drillpinn"], output_format="list")
    }
    assert set(runs) == {"train", "train/dual_pinn", "train/cnn"}
    dual = runs["train/dual_pinn"]
    assert dual.info.status == "FINISHED"
    assert results["dual_pinn"].run_id == dual.info.run_id
    assert results["cnn"].run_id == runs["train/cnn"].info.run_id
    assert dual.data.tags["mlflow.parentRunId"] == runs["train"].info.run_id
    client = mlflow.MlflowClient(uri)
    for key in (
        "train/loss_l2",
        "train/loss_data",
        "train/loss_raw_pde_compat",
        "train/loss_raw_pde_momentum",
        "train/loss_raw_bc_top",
        "train/loss_raw_bc_bit",
        "train/weighted_pde",
        "train/weighted_bc",
        "val/mu_k_rel_err",
        "val/omega_rel_l2",
        "lr-AdamW/parameter_net",  # one learning-rate curve per network (train.lr, lr_state)
        "lr-AdamW/state_net",
    ):
        assert client.get_metric_history(dual.info.run_id, key), key
    # each estimator starts at its own rate: the CNN baseline's is train.cnn_lr, not train.lr
    first = {
        (run, key): client.get_metric_history(runs[run].info.run_id, key)[0].value
        for run, key in (("train/dual_pinn", "lr-AdamW/parameter_net"), ("train/cnn", "lr-AdamW"))
    }
    assert shrunk_params.train.cnn_lr != shrunk_params.train.lr
    assert first["train/dual_pinn", "lr-AdamW/parameter_net"] == pytest.approx(
        shrunk_params.train.lr
    )
    assert first["train/cnn", "lr-AdamW"] == pytest.approx(shrunk_params.train.cnn_lr)
    steps = client.get_metric_history(dual.info.run_id, "train/loss")
    assert len(steps) == 2  # 6 train wells / batch 3, logged every step

    # the pyfunc model answers like the estimator file it wraps (on the default survey, which
    # reaches these wells: the served model takes no survey yet)
    ds = read_dataset(data)
    ids = np.flatnonzero(ds.manifest["length_m"].to_numpy() <= 4000.0)[:2]
    assert len(ids) == 2
    surface = np.asarray(ds.surface[ids])
    length = ds.manifest["length_m"].to_numpy()[ids]
    model = mlflow.pyfunc.load_model(f"runs:/{dual.info.run_id}/estimator")
    pred = model.predict({"surface": surface, "length_m": length})
    direct = Estimator.load(tmp_path / "models" / "dual_pinn.estimator").mu(surface, length)
    np.testing.assert_array_equal(pred[["mu_k", "mu_s"]].to_numpy(), direct)


class _Crash(Callback):
    def on_train_epoch_start(self, trainer, pl_module):
        if trainer.current_epoch == 1:
            raise RuntimeError("killed")


@pytest.mark.slow
def test_resumed_run_matches_uninterrupted(shrunk_params, shrunk_data, tmp_path):
    data, split = shrunk_data
    budget = FitBudget(max_epochs=3)
    kw = dict(budget=budget, estimators=("dual_pinn",))
    full, _ = _fit(shrunk_params, data, split, tmp_path / "a", **kw)
    with pytest.raises(RuntimeError, match="killed"):
        _fit(shrunk_params, data, split, tmp_path / "b", extra_callbacks=[_Crash()], **kw)
    assert (tmp_path / "b" / "models" / "dual_pinn" / "latest.ckpt").is_file()
    assert not (tmp_path / "b" / "models" / "dual_pinn.ckpt").exists()
    resumed, uri = _fit(shrunk_params, data, split, tmp_path / "b", **kw)
    assert resumed["dual_pinn"].metrics == full["dual_pinn"].metrics
    # the final weights are the last epoch's, not the best-scoring epoch's
    for run in ("a", "b"):
        final = torch.load(tmp_path / run / "models" / "dual_pinn.ckpt", weights_only=False)
        assert (final["epoch"], final["global_step"]) == (2, 6)
    h_full = pd.read_csv(tmp_path / "a" / "models" / "dual_pinn" / "history.csv")
    h_resumed = pd.read_csv(tmp_path / "b" / "models" / "dual_pinn" / "history.csv")
    pd.testing.assert_frame_equal(h_resumed[h_full.columns], h_full)
    mlflow.set_tracking_uri(uri)
    statuses = sorted(
        r.info.status
        for r in mlflow.search_runs(experiment_names=["drillpinn"], output_format="list")
    )
    assert statuses.count("FAILED") == 2 and statuses.count("FINISHED") == 2


def test_relobralo_training_runs_and_reweights(shrunk_params, shrunk_data, tmp_path):
    data, split = shrunk_data
    cfg = shrunk_params.train.model_copy(update={"balancing": "relobralo"})
    params = shrunk_params.model_copy(update={"train": cfg})
    results, _ = _fit(
        params,
        data,
        split,
        tmp_path,
        budget=FitBudget(max_epochs=2),
        estimators=("dual_pinn",),
    )
    assert np.isfinite(results["dual_pinn"].metrics["val/score"])
    history = pd.read_csv(tmp_path / "models" / "dual_pinn" / "history.csv")
    train = history.dropna(subset=["train/loss_pde"])
    # with fixed weights weighted/raw is w_pde at every step; ReLoBRaLo moves it
    ratio = train["train/weighted_pde"] / train["train/loss_pde"]
    assert ratio.iloc[0] == pytest.approx(cfg.w_pde)
    assert not np.allclose(ratio.to_numpy(), cfg.w_pde)


def test_cosine_schedule_decays_the_learning_rate(shrunk_params, shrunk_data, tmp_path):
    data, split = shrunk_data
    cfg = shrunk_params.train.model_copy(update={"lr_schedule": "cosine"})
    params = shrunk_params.model_copy(update={"train": cfg})
    _, uri = _fit(
        params,
        data,
        split,
        tmp_path,
        budget=FitBudget(max_epochs=2),
        estimators=("cnn",),
    )
    mlflow.set_tracking_uri(uri)
    (run,) = mlflow.search_runs(
        experiment_names=["drillpinn"],
        output_format="list",
        filter_string="attributes.run_name = 'train/cnn'",
    )
    lrs = [
        m.value for m in mlflow.MlflowClient(uri).get_metric_history(run.info.run_id, "lr-AdamW")
    ]
    assert lrs[0] == pytest.approx(cfg.cnn_lr) and len(lrs) >= 3  # the CNN at its own rate
    assert all(b < a for a, b in itertools.pairwise(lrs))
    assert lrs[-1] >= cfg.cnn_lr / 100


def test_the_friction_residual_sees_each_well_own_survey(shrunk_params, tmp_path):
    """Drawn surveys: the profile attached to the dual PINN's physics loss is each well's."""
    from drillpinn.data.datamodule import WellDataModule
    from drillpinn.physics.profile import StringProfile
    from drillpinn.pipeline.simulate import run_simulate
    from drillpinn.pipeline.split import run_split
    from drillpinn.training.fit import build_module

    sim = shrunk_params.simulate
    cfg = sim.model_copy(
        update={"survey": sim.survey.model_copy(update={"mode": "drawn"}), "length_max": 5000.0}
    )
    data, split = tmp_path / "sim", tmp_path / "split"
    run_simulate(cfg, data, progress=False)
    run_split(shrunk_params.split, data, split)
    dm = WellDataModule(data, split, batch_size=2, seed=0)
    dm.setup()
    module = build_module("dual_pinn", shrunk_params.train, dm, cfg)
    ds, params = dm.dataset, cfg.string_params()
    assert len(set(ds.wells())) == ds.n_wells
    for i in range(ds.n_wells):
        length = ds.manifest["length_m"].iloc[i]
        alone = StringProfile.from_params(params, [length], ds.wells([i])[0])
        torch.testing.assert_close(
            module.profile.fs_unit[i], alone.fs_unit[0].to(torch.float32), rtol=0, atol=0
        )


def _weights(models: Path, name: str) -> dict[str, torch.Tensor]:
    return torch.load(models / f"{name}.ckpt", map_location="cpu", weights_only=False)["state_dict"]


@pytest.mark.slow
def test_parallel_estimators_train_the_same_weights_in_two_processes(
    shrunk_params, shrunk_data, tmp_path
):
    """`train.parallel_estimators` trains the CNN in a spawned process: bit for bit the weights,
    metrics and history of training one after the other, in a child run of the stage's run."""
    data, split = shrunk_data
    budget = FitBudget(max_epochs=2)
    runs = {}
    for parallel in (False, True):
        cfg = shrunk_params.train.model_copy(update={"parallel_estimators": parallel})
        assert runs_in_parallel(cfg, ESTIMATORS) is parallel
        params = shrunk_params.model_copy(update={"train": cfg})
        runs[parallel], uri = _fit(params, data, split, tmp_path / str(parallel), budget=budget)
    for name in ESTIMATORS:
        one, two = (tmp_path / str(p) / "models" for p in (False, True))
        a, b = _weights(one, name), _weights(two, name)
        assert a.keys() == b.keys()
        for key in a:
            assert torch.equal(a[key], b[key]), (name, key)
        assert runs[True][name].metrics == runs[False][name].metrics
        for key, value in runs[False][name].network.state_dict().items():
            assert torch.equal(runs[True][name].network.state_dict()[key], value), (name, key)
        pd.testing.assert_frame_equal(
            pd.read_csv(two / name / "history.csv"), pd.read_csv(one / name / "history.csv")
        )
        # the schedule is not part of what was trained: a model trained one way is reused
        # (and resumed) the other way, and the checkpoint does not record it
        fp = [json.loads((m / name / "state.json").read_text())["fingerprint"] for m in (one, two)]
        assert fp[0] == fp[1]
        hp = torch.load(two / f"{name}.ckpt", weights_only=False)["hyper_parameters"]
        assert "parallel_estimators" not in hp["train"]
    mlflow.set_tracking_uri(uri)  # the parallel run's store
    found = {
        r.info.run_name: r
        for r in mlflow.search_runs(experiment_names=["drillpinn"], output_format="list")
    }
    assert set(found) == {"train", "train/dual_pinn", "train/cnn"}
    for name in ("train/dual_pinn", "train/cnn"):
        assert found[name].info.status == "FINISHED"
        assert found[name].data.tags["mlflow.parentRunId"] == found["train"].info.run_id
    assert runs[True]["cnn"].run_id == found["train/cnn"].info.run_id
    client = mlflow.MlflowClient(uri)
    assert client.get_metric_history(found["train/cnn"].info.run_id, "val/mu_k_rel_err")


def test_parallel_training_is_only_for_both_estimators_on_one_cpu(shrunk_params):
    cfg = shrunk_params.train.model_copy(update={"parallel_estimators": True})
    assert runs_in_parallel(cfg, ESTIMATORS)
    assert not runs_in_parallel(cfg, ("dual_pinn",))
    assert not runs_in_parallel(cfg, ("cnn",))
    assert not runs_in_parallel(cfg, ESTIMATORS, extra_callbacks=[_Crash()])
    assert not runs_in_parallel(cfg, ESTIMATORS, nested_run=False)
    for update in ({"devices": 2, "strategy": "ddp"}, {"accelerator": "gpu"}, {"num_nodes": 2}):
        assert not runs_in_parallel(cfg.model_copy(update=update), ESTIMATORS), update
    off = cfg.model_copy(update={"parallel_estimators": False})
    assert not runs_in_parallel(off, ESTIMATORS)


@pytest.mark.slow
def test_a_failing_companion_fails_the_fit_and_keeps_the_dual_pinn(
    shrunk_params, shrunk_data, tmp_path
):
    """The CNN's process cannot clear models/cnn (a file stands there): fit says so in one
    line after the dual PINN, whose finished weights stay for the next run."""
    data, split = shrunk_data
    cfg = shrunk_params.train.model_copy(update={"parallel_estimators": True})
    params = shrunk_params.model_copy(update={"train": cfg})
    models = tmp_path / "models"
    models.mkdir()
    (models / "cnn").write_text("in the way")
    with pytest.raises(CommandFailed, match="training of cnn failed in its process"):
        _fit(params, data, split, tmp_path, budget=FitBudget(max_epochs=1))
    state = json.loads((models / "dual_pinn" / "state.json").read_text())
    assert state["complete"] and (models / "dual_pinn.ckpt").is_file()
    assert not (models / "cnn.ckpt").exists()


_LONG_FIT = """
import sys
from pathlib import Path

sys.path.insert(0, {tests!r})
from conftest import shrunk_raw

from drillpinn import tracking
from drillpinn.argtypes import exit_status
from drillpinn.config import parse_params
from drillpinn.training.fit import FitBudget, fit


def main():
    params = parse_params(shrunk_raw())
    cfg = params.train.model_copy(update={{"parallel_estimators": True}})
    root = Path({root!r})
    uri = f"sqlite:///{{root / 'mlflow.db'}}"
    tracking.configure(uri, root)
    with tracking.tracked_run("train"):
        fit(cfg, params.simulate, Path({data!r}), Path({split!r}), root / "models", uri,
            progress=False, budget=FitBudget(max_epochs=10_000))
    return 0


if __name__ == "__main__":  # the CNN's spawned process imports this file too
    sys.exit(exit_status("train", main))
"""


@pytest.mark.slow
@pytest.mark.parametrize("how", ["SIGTERM", "SIGKILL"])
def test_a_stopped_fit_stops_its_companion(shrunk_data, tmp_path, how):
    """SIGTERM to the training process (what dvc and a scheduler send) ends the CNN's process
    too, both runs FAILED; after SIGKILL, which leaves no time to stop anything, the orphaned
    CNN stops itself. Either way no process trains on unseen, the CNN's resume point stays, and
    each process says it was interrupted in one line, without a traceback."""
    import subprocess
    import sys

    data, split = shrunk_data
    script = tmp_path / "long_fit.py"
    tests = str(Path(__file__).resolve().parents[1])
    script.write_text(
        _LONG_FIT.format(tests=tests, root=str(tmp_path), data=str(data), split=str(split))
    )
    err = tmp_path / "stderr.txt"
    with err.open("w") as fh:
        proc = subprocess.Popen(
            [sys.executable, str(script)], stdout=subprocess.PIPE, stderr=fh, text=True
        )
    try:
        _stop_and_check(proc, tmp_path, how)
        said = err.read_text()
        assert "Traceback" not in said, said[-3000:]
        assert "train/cnn: interrupted (SIGTERM)" in said  # SIGKILL: from its watcher
        if how == "SIGTERM":
            assert "train: interrupted (SIGTERM)" in said
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _stop_and_check(proc, tmp_path: Path, how: str) -> None:
    import os
    import signal
    import time

    line = proc.stdout.readline()
    assert "trains in a second process (pid " in line, line
    child = int(line.split("(pid ")[1].split(")")[0])
    history = tmp_path / "models" / "cnn" / "history.csv"
    deadline = time.monotonic() + 120
    while not (history.is_file() and history.read_text().count("\n") >= 2):
        assert time.monotonic() < deadline, "the CNN never logged an epoch"
        time.sleep(0.5)
    proc.send_signal(getattr(signal, how))
    assert proc.wait(timeout=120) != 0

    def alive(pid: int) -> bool:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True

    deadline = time.monotonic() + 60
    while alive(child):
        assert time.monotonic() < deadline, f"the CNN's process {child} outlived its parent"
        time.sleep(0.5)
    if how == "SIGTERM":
        mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
        statuses = {
            r.info.run_name: r.info.status
            for r in mlflow.search_runs(experiment_names=["drillpinn"], output_format="list")
        }
        assert statuses == {"train": "FAILED", "train/dual_pinn": "FAILED", "train/cnn": "FAILED"}
    # its resume point: the last epoch's checkpoint, whole, and the run not marked complete
    cnn = tmp_path / "models" / "cnn"
    assert not json.loads((cnn / "state.json").read_text())["complete"]
    assert torch.load(cnn / "latest.ckpt", weights_only=False)["epoch"] >= 0
    assert not (tmp_path / "models" / "cnn.ckpt").exists()
