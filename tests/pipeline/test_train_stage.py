"""The train stage's outputs: path-free exported checkpoints, deterministic estimator files,
and reuse of finished models."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import torch

from drillpinn import tracking
from drillpinn.data.dataset import read_dataset
from drillpinn.estimator import Estimator
from drillpinn.pipeline.train import (
    EXPORTED_KEYS,
    blend_wells,
    dataset_input_stats,
    export_checkpoint,
    export_estimator,
    run_train,
)


def test_export_is_path_free_deterministic_and_loadable(shrunk_models, shrunk_data, tmp_path):
    models, _ = shrunk_models
    source = models / "dual_pinn" / "latest.ckpt"
    assert str(models) in str(torch.load(source, weights_only=False)["callbacks"])
    moved = tmp_path / "elsewhere" / "latest.ckpt"  # the same checkpoint in another clone
    moved.parent.mkdir()
    shutil.copy(source, moved)
    a, b = tmp_path / "a.ckpt", tmp_path / "b" / "dual_pinn.ckpt"
    b.parent.mkdir()
    export_checkpoint(source, a)
    export_checkpoint(moved, b)
    assert a.read_bytes() == b.read_bytes()
    content = torch.load(a, weights_only=False)
    assert set(content) <= set(EXPORTED_KEYS) and "callbacks" not in content
    assert str(tmp_path) not in str(content) and str(models) not in str(content)

    ds = read_dataset(shrunk_data[0])
    surface, length = np.asarray(ds.surface[:3]), ds.manifest["length_m"].to_numpy()[:3]
    wells = ds.wells([0, 1, 2])
    mu_full = Estimator.from_lightning_checkpoint(source).mu(surface, length, wells)
    exported = Estimator.from_lightning_checkpoint(a)
    np.testing.assert_array_equal(exported.mu(surface, length, wells), mu_full)
    np.testing.assert_array_equal(
        Estimator.load(models / "dual_pinn.estimator").mu(surface, length, wells), mu_full
    )


def test_estimator_export_is_deterministic(shrunk_models, shrunk_data, shrunk_params, tmp_path):
    models, _ = shrunk_models
    stats = dataset_input_stats(*shrunk_data, shrunk_params.train.augment.noise_max)
    for name in ("dual_pinn", "cnn"):
        copy = tmp_path / name
        shutil.copytree(models / name, copy / name)  # another clone's models dir
        written = export_estimator(
            copy, name, stats, blend=blend_wells(shrunk_params, *shrunk_data)
        )
        assert written == copy / f"{name}.estimator"
        assert written.read_bytes() == (models / f"{name}.estimator").read_bytes()


@pytest.mark.slow
def test_finished_models_are_reused_not_retrained(
    shrunk_params, shrunk_data, tmp_path, monkeypatch
):
    from drillpinn.training import fit as fit_module
    from drillpinn.training.fit import FitBudget

    data, split = shrunk_data
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    tracking.configure(uri, tmp_path)
    models = tmp_path / "models"
    budget = FitBudget(max_epochs=1)
    with tracking.tracked_run("train"):
        first = run_train(shrunk_params, data, split, models, uri, progress=False, budget=budget)
    assert "dual_pinn/val/mu_k_rel_err" in first
    exported = (models / "dual_pinn.ckpt").read_bytes()
    estimator = (models / "dual_pinn.estimator").read_bytes()

    def no_training(*args, **kwargs):
        raise AssertionError("finished models were trained again")

    monkeypatch.setattr(fit_module, "fit", no_training)
    with tracking.tracked_run("train again"):
        again = run_train(shrunk_params, data, split, models, uri, progress=False, budget=budget)
    assert again == {"reused/finished_models": 1.0}
    assert (models / "dual_pinn.ckpt").read_bytes() == exported
    assert (models / "dual_pinn.estimator").read_bytes() == estimator
