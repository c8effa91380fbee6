"""A trained model is reused only for the same data, split, train params and training source."""

from __future__ import annotations

import pytest

from drillpinn import tracking
from drillpinn.pipeline.split import run_split
from drillpinn.training import fit as fit_module
from drillpinn.training.fit import FitBudget, fingerprint, fit, is_trained

BUDGET = FitBudget(max_epochs=1)


def test_fingerprint_changes_with_each_part():
    base = dict(cfg={"lr": 1e-3}, data_hash="d", budget=BUDGET, split_hash="s", code_hash="c")
    fp = fingerprint(**base)
    assert fingerprint(**base) == fp
    for key, other in (
        ("cfg", {"lr": 2e-3}),
        ("data_hash", "d2"),
        ("split_hash", "s2"),
        ("code_hash", "c2"),
        ("budget", FitBudget(max_epochs=2)),
    ):
        assert fingerprint(**{**base, key: other}) != fp, key


@pytest.mark.slow
def test_changed_split_seed_retrains(shrunk_params, shrunk_data, tmp_path, monkeypatch):
    data, split = shrunk_data
    models = tmp_path / "models"
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    tracking.configure(uri, tmp_path)

    def train(split_dir):
        with tracking.tracked_run("train"):
            fit(
                shrunk_params.train,
                shrunk_params.simulate,
                data,
                split_dir,
                models,
                uri,
                progress=False,
                budget=BUDGET,
                estimators=("cnn",),
            )

    train(split)
    assert is_trained(shrunk_params.train, data, split, models, BUDGET, ("cnn",))

    other = tmp_path / "split_other_seed"
    run_split(shrunk_params.split.model_copy(update={"seed": 123}), data, other)
    assert not is_trained(shrunk_params.train, data, other, models, BUDGET, ("cnn",))
    train(other)  # a retrain, not a reuse: the models now belong to the other split
    assert is_trained(shrunk_params.train, data, other, models, BUDGET, ("cnn",))
    assert not is_trained(shrunk_params.train, data, split, models, BUDGET, ("cnn",))

    # a change to the source that training runs invalidates the model too
    monkeypatch.setattr(fit_module, "training_source_hash", lambda: "edited")
    assert not is_trained(shrunk_params.train, data, other, models, BUDGET, ("cnn",))


def test_training_source_hash_covers_the_training_modules():
    from pathlib import Path

    from drillpinn.provenance import import_closure

    files = {p.name for p in import_closure(Path(fit_module.__file__))}
    assert {"fit.py", "module.py", "dual.py", "fourier.py", "residuals.py", "config.py"} <= files
    assert len(fit_module.training_source_hash()) == 64
