"""Studies on the shrunk config: MLflow runs per study and trial, states, results, reruns."""

from __future__ import annotations

import csv
import json
import time

import mlflow
import optuna
import pytest
from optuna.trial import TrialState

from drillpinn import tracking
from drillpinn.config import apply_tuned
from drillpinn.tuning.storage import HEARTBEAT_KEY, open_storage
from drillpinn.tuning.study import (
    NoCompletedTrial,
    close_stale_run,
    load_study,
    run_study,
    study_fingerprint,
    write_results,
)


def _runs(uri):
    mlflow.set_tracking_uri(uri)
    return mlflow.search_runs(experiment_names=["drillpinn"], output_format="list")


def _study(params, data, tmp_path, uri, **kw):
    return run_study(params, *data, tmp_path, uri, tmp_path / "tuning" / "study.journal", **kw)


@pytest.mark.slow
def test_study_tracks_every_trial_and_a_rerun_continues(
    tiny_params, shrunk_data, tmp_path, mlflow_uri
):
    uri = mlflow_uri
    result = _study(tiny_params, shrunk_data, tmp_path, uri)
    study = result.study
    assert [t.state for t in study.trials] == [TrialState.COMPLETE] * 3

    runs = _runs(uri)
    (parent,) = [r for r in runs if r.info.run_name == "tune/drillpinn"]
    assert parent.info.run_id == result.parent_run_id and parent.info.status == "FINISHED"
    assert parent.data.metrics["tune/n_complete"] == 3
    assert parent.data.params["tune.n_trials"] == "3"
    trials = {r.info.run_name: r for r in runs if r is not parent}
    assert set(trials) == {"trial-0", "trial-1", "trial-2"}
    client = mlflow.MlflowClient(uri)
    for t in study.trials:
        run = trials[f"trial-{t.number}"]
        assert run.data.tags["mlflow.parentRunId"] == parent.info.run_id
        assert run.data.tags["optuna.state"] == "COMPLETE" and run.info.status == "FINISHED"
        assert run.data.metrics["tune/score"] == pytest.approx(t.value)
        assert run.data.metrics["tune/duration_s"] > 0
        assert {k: run.data.params[k] for k in t.params} == {k: str(v) for k, v in t.params.items()}
        assert run.data.params["train.d_model"] == str(t.params["d_model"])  # what it trained
        history = client.get_metric_history(run.info.run_id, "val/score")
        assert len(history) == 2  # one intermediate value per epoch (max_epochs = 2)
        assert [v for _, v in sorted(t.intermediate_values.items())] == pytest.approx(
            [m.value for m in history]
        )

    best_file, trials_file = write_results(study, tmp_path / "reports")
    tuned = apply_tuned(tiny_params.train, best_file)
    assert {k: getattr(tuned, k) for k in study.best_params} == study.best_params
    rows = list(csv.DictReader(trials_file.open()))
    assert [r["number"] for r in rows] == ["0", "1", "2"]
    assert {r["state"] for r in rows} == {"COMPLETE"}
    assert json.loads(rows[0]["params"]) == study.trials[0].params
    assert float(rows[1]["value"]) == pytest.approx(study.trials[1].value)
    assert all(float(r["duration_s"]) > 0 for r in rows)

    again = _study(tiny_params, shrunk_data, tmp_path, uri, n_trials=1)
    assert [t.number for t in again.study.trials] == [0, 1, 2, 3]
    assert again.parent_run_id == parent.info.run_id
    assert len(_runs(uri)) == 5  # still one parent run


@pytest.mark.slow
def test_pruned_and_failed_trials_are_tagged(tiny_params, shrunk_data, tmp_path, mlflow_uri):
    class PruneOrExplode(optuna.pruners.BasePruner):
        def prune(self, study, trial):
            if trial.number == 0:
                raise RuntimeError("pruner exploded")
            return True

    uri = mlflow_uri
    result = _study(tiny_params, shrunk_data, tmp_path, uri, n_trials=2, pruner=PruneOrExplode())
    assert [t.state for t in result.study.trials] == [TrialState.FAIL, TrialState.PRUNED]
    runs = {r.info.run_name: r for r in _runs(uri)}
    assert runs["trial-0"].data.tags["optuna.state"] == "FAIL"
    assert runs["trial-0"].info.status == "FAILED"
    assert runs["trial-1"].data.tags["optuna.state"] == "PRUNED"
    assert runs["trial-1"].info.status == "FINISHED"
    assert "tune/score" not in runs["trial-1"].data.metrics
    assert runs["tune/drillpinn"].info.status == "FINISHED"
    assert mlflow.active_run() is None
    with pytest.raises(NoCompletedTrial, match="no trial of study 'drillpinn' has completed"):
        write_results(result.study, tmp_path / "reports")


def test_a_study_for_another_space_is_refused(tiny_params, tmp_path):
    storage = open_storage(tmp_path / "s.journal")
    load_study(storage, "s", tiny_params, "aaaa")
    load_study(storage, "s", tiny_params, "aaaa")  # same sweep: joins
    with pytest.raises(ValueError, match=r"choose a new tune\.study_name"):
        load_study(storage, "s", tiny_params, "bbbb")


def test_fingerprint_ignores_trial_count_but_not_the_space(tiny_params, tiny_raw, shrunk_data):
    from drillpinn.config import parse_params

    fp = study_fingerprint(tiny_params, *shrunk_data)
    more = {**tiny_raw, "tune": {**tiny_raw["tune"], "n_trials": 50, "seed": 9}}
    assert study_fingerprint(parse_params(more), *shrunk_data) == fp
    wider = {**tiny_raw, "tune": {**tiny_raw["tune"], "max_epochs": 3}}
    assert study_fingerprint(parse_params(wider), *shrunk_data) != fp


@pytest.mark.filterwarnings("ignore:Heartbeat of storage is supposed to be used")
def test_trial_of_a_dead_worker_is_failed_after_the_grace_period(tmp_path, mlflow_uri):
    """A worker that stops stamping its RUNNING trial: the next worker fails it and its run."""
    tracking.configure(mlflow_uri, tmp_path)
    with mlflow.start_run(run_name="trial-0") as run:
        pass
    path = tmp_path / "s.journal"
    dead = optuna.create_study(study_name="s", storage=open_storage(path, 1, 1))
    trial = dead.ask()
    trial.set_user_attr("mlflow_run_id", run.info.run_id)
    dead._storage.record_heartbeat(trial._trial_id)
    time.sleep(1.2)

    stamped = optuna.load_study(study_name="s", storage=open_storage(path, 1, 60))
    assert stamped._storage._get_stale_trial_ids(stamped._study_id) == []  # within grace

    alive = optuna.load_study(
        study_name="s", storage=open_storage(path, 1, 1, on_stale=close_stale_run)
    )
    alive.optimize(lambda t: 1.0, n_trials=1)  # fails stale trials before its own trial
    assert [t.state for t in alive.trials] == [TrialState.FAIL, TrialState.COMPLETE]
    assert HEARTBEAT_KEY in alive.trials[0].system_attrs
    closed = mlflow.get_run(run.info.run_id)
    assert closed.info.status == "FAILED" and closed.data.tags["optuna.state"] == "FAIL"
