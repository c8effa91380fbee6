"""tracking.configure: the experiment is found or created, also when two processes race."""

import mlflow
import pytest

from drillpinn import tracking


def test_configure_creates_the_experiment_once(tmp_path):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    first = tracking.configure(uri, tmp_path)
    assert tracking.configure(uri, tmp_path) == first
    assert mlflow.get_experiment(first).artifact_location == (tmp_path / "mlartifacts").as_uri()


def test_configure_uses_the_experiment_another_process_just_created(tmp_path, monkeypatch):
    # Two tuning workers start together: both look the experiment up before either created
    # it. The second create fails in the store; configure must then use the first one's.
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    created = tracking.configure(uri, tmp_path)
    lookup = mlflow.get_experiment_by_name
    calls = []

    def stale_lookup(name):
        calls.append(name)
        return None if len(calls) == 1 else lookup(name)

    monkeypatch.setattr(mlflow, "get_experiment_by_name", stale_lookup)
    assert tracking.configure(uri, tmp_path) == created
    assert len(calls) == 2


def test_configure_reraises_when_the_experiment_still_does_not_exist(tmp_path, monkeypatch):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"

    def refuse(*args, **kwargs):
        raise mlflow.exceptions.MlflowException("store is read-only")

    monkeypatch.setattr(mlflow, "create_experiment", refuse)
    with pytest.raises(mlflow.exceptions.MlflowException, match="read-only"):
        tracking.configure(uri, tmp_path)
