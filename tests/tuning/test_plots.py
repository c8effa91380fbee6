"""The sweep's figures: PNGs of the optimisation history and the parameter importances, and
their copies on the study's MLflow parent run."""

from __future__ import annotations

import matplotlib.image
import mlflow
import numpy as np
import optuna
import pytest
from optuna.distributions import CategoricalDistribution, FloatDistribution

from drillpinn.tuning.plots import HISTORY_FILE, IMPORTANCE_FILE, log_plots, write_plots

DISTRIBUTIONS = {
    "lr": FloatDistribution(1e-4, 1e-2, log=True),
    "balancing": CategoricalDistribution(["none", "relobralo"]),
}


def _study(n_complete: int, n_failed: int = 0) -> optuna.Study:
    """A study of trials whose value depends on lr only (no training)."""
    study = optuna.create_study()
    rng = np.random.default_rng(0)
    for i in range(n_complete):
        lr = float(10 ** rng.uniform(-4, -2))
        params = {"lr": lr, "balancing": ["none", "relobralo"][i % 2]}
        study.add_trial(
            optuna.trial.create_trial(
                params=params, distributions=DISTRIBUTIONS, value=abs(np.log10(lr) + 3)
            )
        )
    for _ in range(n_failed):
        study.add_trial(optuna.trial.create_trial(state=optuna.trial.TrialState.FAIL))
    return study


def _is_png(path) -> bool:
    image = matplotlib.image.imread(path)
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and min(image.shape[:2]) > 100


@pytest.mark.parametrize(
    ("n_complete", "expected"),
    [(0, []), (1, [HISTORY_FILE]), (8, [HISTORY_FILE, IMPORTANCE_FILE])],
)
def test_figures_need_completed_trials(tmp_path, n_complete, expected):
    written = write_plots(_study(n_complete, n_failed=1), tmp_path / "tuning")
    assert [p.name for p in written] == expected
    assert all(_is_png(p) for p in written)


def test_figures_are_deterministic_and_logged_on_the_parent_run(tmp_path):
    study = _study(8)
    first = [p.read_bytes() for p in write_plots(study, tmp_path / "a")]
    assert [p.read_bytes() for p in write_plots(study, tmp_path / "b")] == first

    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    client = mlflow.MlflowClient(uri)
    experiment = client.create_experiment("e", artifact_location=str(tmp_path / "artifacts"))
    run = client.create_run(experiment)
    log_plots(uri, run.info.run_id, sorted((tmp_path / "a").iterdir()))
    logged = {a.path for a in client.list_artifacts(run.info.run_id, "plots")}
    assert logged == {f"plots/{HISTORY_FILE}", f"plots/{IMPORTANCE_FILE}"}
