"""Training on the shrunk real config: logged keys, exported model, exact resume."""

from __future__ import annotations

import itertools

import mlflow
import numpy as np
import pandas as pd
import pytest
import torch
from lightning.pytorch.callbacks import Callback

from drillpinn import tracking
from drillpinn.data.dataset import read_dataset
from drillpinn.estimator import Estimator
from drillpinn.pipeline.train import export_trained
from drillpinn.training.fit import FitBudget, fit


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
