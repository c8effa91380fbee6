"""The Optuna study: trials that train the dual PINN on a reduced budget, tracked in MLflow.

`run_study` is one **worker**: it creates the study or joins it (`load_if_exists`, so a rerun
continues it and several workers on one storage share it; see `storage.py` for the storage kinds
and how trials of killed workers are failed), runs `n_trials` trials (or until `timeout` s), and
returns. Each trial

* draws a `train` config from the space (`space.suggest`, seeded TPE: `sampler.py`),
* trains the dual PINN only, for `tune.max_epochs` epochs on the first `tune.max_wells` train
  wells, checkpoints in a temporary directory that is removed afterwards (never `models/`),
* reports `val/score` after every validation epoch through Lightning
  (`optuna_integration.PyTorchLightningPruningCallback`) to a `MedianPruner`,
* returns `space.objective` of its final validation metrics.

A study is tied to its search space, budget, base `train` section and data: the first worker
stores a fingerprint of them in the study, and a worker whose fingerprint differs is refused
(its values would not be comparable); give the new sweep a new `study_name`.

MLflow (design.md decision 10): one parent run `tune/<study>` per study, found again by tag by
every worker and rerun, and one nested run `trial-<number>` per trial, written directly:

    params   the trial's parameters (names of train keys) and the full train.* it trained with
    metrics  val/* per validation epoch (the intermediate values the pruner saw are val/score),
             tune/score (the objective, COMPLETE trials) and tune/duration_s
    tags     optuna.state = COMPLETE | PRUNED | FAIL, optuna.study_name, optuna.trial_number

Run status: COMPLETE → FINISHED, PRUNED → FINISHED (pruning is a normal end; filter on the tag),
FAIL → FAILED (an exception, Ctrl-C, or a dead worker's trial failed by the heartbeat sweep).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import optuna
from optuna.trial import FrozenTrial, TrialState

from drillpinn import files, tracking
from drillpinn.config import RUN_ONLY, Params, TrainConfig
from drillpinn.errors import InputError
from drillpinn.paths import TUNING_DIR
from drillpinn.tracking_check import check_tracking_uri
from drillpinn.tuning.sampler import TrialSeededTPESampler
from drillpinn.tuning.space import OBJECTIVE_KEY, objective, suggest
from drillpinn.tuning.storage import (
    GRACE_PERIOD_S,
    HEARTBEAT_INTERVAL_S,
    check_storage,
    describe,
    open_storage,
)

STORAGE_FILE = TUNING_DIR / "study.journal"  # persisted, git-ignored, never a DVC out
BEST_FILE = TUNING_DIR / "best_params.yaml"
TRIALS_FILE = TUNING_DIR / "trials.csv"
FINGERPRINT_KEY = "drillpinn:fingerprint"
MLFLOW_RUN_KEY = "mlflow_run_id"
# train keys that change neither what a trial learns nor its score
_OPERATIONAL = {
    "epochs",
    "use_tuned",
    "accelerator",
    "devices",
    "num_nodes",
    "strategy",
    "num_workers",
    "log_every_n_steps",
    *RUN_ONLY,  # how training is scheduled (config.RUN_ONLY)
}
# A diverging configuration fails its trial, not the worker; anything else stops the worker.
_TRIAL_ERRORS = (ArithmeticError, RuntimeError, ValueError)


class NoCompletedTrial(RuntimeError):
    """The study has no COMPLETE trial yet: there is no best configuration to write."""


@dataclass(frozen=True)
class StudyResult:
    study: optuna.Study
    parent_run_id: str


def study_fingerprint(params: Params, data_dir: Path, split_dir: Path) -> str:
    """Hash of what makes trial values comparable: space, budget, base train config, data."""
    from drillpinn.data.dataset import directory_hash

    blob = {
        "tune": params.tune.model_dump(
            include={"max_epochs", "max_wells", "log_uniform", "int_range", "choices"}
        ),
        "train": params.train.model_dump(exclude=_OPERATIONAL),
        "data": directory_hash(data_dir),
        "split": directory_hash(split_dir),
    }
    return hashlib.sha256(json.dumps(blob, sort_keys=True).encode()).hexdigest()[:16]


def load_study(
    storage: Any,
    study_name: str,
    params: Params,
    fingerprint: str,
    pruner: optuna.pruners.BasePruner | None = None,
) -> optuna.Study:
    """Create `study_name` in `storage` or join it; refuse one made for another sweep."""
    tune = params.tune
    study = optuna.create_study(
        storage=storage,
        study_name=study_name,
        direction="minimize",
        sampler=TrialSeededTPESampler(tune.seed),
        pruner=pruner
        or optuna.pruners.MedianPruner(
            n_startup_trials=tune.pruner_startup_trials,
            n_warmup_steps=tune.pruner_warmup_epochs,
        ),
        load_if_exists=True,
    )
    known = study.user_attrs.get(FINGERPRINT_KEY)
    if known is None:
        study.set_user_attr(FINGERPRINT_KEY, fingerprint)
    elif known != fingerprint:
        raise InputError(
            f"study {study_name!r} was created for another search space, per-trial budget, "
            f"train section or dataset (fingerprint {known} != {fingerprint}); its values "
            "would not be comparable: choose a new tune.study_name (or --study-name)"
        )
    return study


def _parent_run_id(study: optuna.Study, storage_label: str, params: Params, root: Path) -> str:
    """The study's MLflow parent run: found by tag, else created (one per study).

    Workers starting together may each create one; each then keeps the earliest and deletes its
    own if it is not that one, so all of them converge on a single parent run.
    """
    import mlflow

    client = mlflow.MlflowClient()
    exp_id = mlflow.get_experiment_by_name(tracking.EXPERIMENT).experiment_id
    key = hashlib.sha256(f"{storage_label}\0{study.study_name}".encode()).hexdigest()[:16]
    query = f"tags.`drillpinn.study_key` = '{key}'"

    def earliest():
        runs = client.search_runs([exp_id], query, max_results=100)
        return min(runs, key=lambda r: (r.info.start_time, r.info.run_id)) if runs else None

    found = earliest()
    if found is not None:
        return found.info.run_id
    mine = client.create_run(
        exp_id,
        run_name=f"tune/{study.study_name}",
        tags={
            "stage": "tune",
            "drillpinn.study_key": key,
            "optuna.study_name": study.study_name,
            "optuna.storage": storage_label,
            "git_commit": tracking.git_commit(root),
        },
    )
    tracking.log_params(
        {"tune": params.tune.model_dump(), "train": params.train.model_dump()}, mine.info.run_id
    )
    winner = earliest()
    if winner.info.run_id != mine.info.run_id:
        client.delete_run(mine.info.run_id)
    return winner.info.run_id


def close_stale_run(study: optuna.Study, trial: FrozenTrial) -> None:
    """Heartbeat callback: the MLflow run of a dead worker's trial ends FAILED, tagged FAIL."""
    import warnings

    import mlflow

    run_id = trial.user_attrs.get(MLFLOW_RUN_KEY)
    if run_id is None:
        return
    client = mlflow.MlflowClient()
    try:
        client.set_tag(run_id, "optuna.state", TrialState.FAIL.name)
        client.set_tag(run_id, "optuna.fail_reason", "worker stopped (stale heartbeat)")
        client.set_terminated(run_id, "FAILED")
    except mlflow.exceptions.MlflowException as err:  # the run may be gone; keep working
        warnings.warn(
            f"trial {trial.number}: cannot close MLflow run {run_id}: {err}", stacklevel=2
        )


def make_objective(
    params: Params, data_dir: Path, split_dir: Path, uri: str
) -> Callable[[optuna.Trial], float]:
    """The function Optuna calls per trial (inside the study's active parent run)."""
    import mlflow

    from drillpinn.training.fit import FitBudget, fit

    tune = params.tune
    budget = FitBudget(max_epochs=tune.max_epochs, max_wells=tune.max_wells)

    def train_trial(trial: optuna.Trial, cfg: TrainConfig) -> float:
        from optuna_integration import PyTorchLightningPruningCallback

        with tempfile.TemporaryDirectory(prefix=f"drillpinn-trial-{trial.number}-") as tmp:
            results = fit(
                cfg,
                params.simulate,
                data_dir,
                split_dir,
                Path(tmp),
                uri,
                resume=False,
                progress=False,
                budget=budget,
                estimators=("dual_pinn",),
                extra_callbacks=[PyTorchLightningPruningCallback(trial, monitor=OBJECTIVE_KEY)],
                nested_run=False,
            )
        value = objective(results["dual_pinn"].metrics)
        if not math.isfinite(value):
            raise ValueError(f"trial {trial.number}: objective is {value} (training diverged)")
        return value

    def run_trial(trial: optuna.Trial) -> float:
        t0 = time.perf_counter()
        cfg = suggest(trial, tune, params.train)
        state, value, pruned = TrialState.FAIL, None, None
        with tracking.tracked_run(
            f"trial-{trial.number}",
            params=trial.params,
            tags={
                "optuna.study_name": trial.study.study_name,
                "optuna.trial_number": str(trial.number),
                "optuna.state": TrialState.RUNNING.name,
            },
            nested=True,
        ) as run:
            trial.set_user_attr(MLFLOW_RUN_KEY, run.info.run_id)
            try:
                value = train_trial(trial, cfg)
                state = TrialState.COMPLETE
            except optuna.TrialPruned as err:
                state, pruned = TrialState.PRUNED, err
            finally:  # also on failure, before the run ends FAILED
                mlflow.set_tag("optuna.state", state.name)
                mlflow.log_metric("tune/duration_s", time.perf_counter() - t0)
                if value is not None:
                    mlflow.log_metric("tune/score", value)
        if pruned is not None:
            raise pruned
        return value

    return run_trial


def run_study(
    params: Params,
    data_dir: Path,
    split_dir: Path,
    root: Path,
    uri: str,
    storage: str | Path,
    study_name: str | None = None,
    n_trials: int | None = None,
    timeout: float | None = None,
    pruner: optuna.pruners.BasePruner | None = None,
    heartbeat_interval: int = HEARTBEAT_INTERVAL_S,
    grace_period: int = GRACE_PERIOD_S,
) -> StudyResult:
    """Run one worker of the study (`tune.n_trials` trials unless `n_trials`); see module doc.

    Args:
        storage: a journal file path or a database URL (`storage.open_storage`).
        study_name: defaults to `tune.study_name`.
        timeout: stop starting trials after this many seconds.
        pruner: replaces the MedianPruner of the tune section (tests force pruning with it).
        heartbeat_interval, grace_period: seconds (see `storage.py`).
    """
    import mlflow

    for directory in (data_dir, split_dir):
        if not Path(directory).is_dir():
            raise InputError(f"{directory} not found; run `dvc repro split` first")
    check_storage(storage)
    check_tracking_uri(uri)
    name = study_name or params.tune.study_name
    tracking.configure(uri, root)
    store = open_storage(storage, heartbeat_interval, grace_period, on_stale=close_stale_run)
    study = load_study(store, name, params, study_fingerprint(params, data_dir, split_dir), pruner)
    parent = _parent_run_id(study, describe(storage), params, root)
    study.set_user_attr("mlflow_parent_run_id", parent)
    with tracking.tracked_run(f"tune/{name}", run_id=parent):
        study.optimize(
            make_objective(params, data_dir, split_dir, uri),
            n_trials=n_trials or params.tune.n_trials,
            timeout=timeout,
            catch=_TRIAL_ERRORS,
            gc_after_trial=True,
        )
        counts = summary(study)
        mlflow.log_metrics(counts)
        if counts["tune/n_complete"]:
            mlflow.set_tag("best_trial", str(study.best_trial.number))
    return StudyResult(study, parent)


def summary(study: optuna.Study) -> dict[str, float]:
    """Trial counts by state and the best value so far (logged on the parent run)."""
    trials = study.get_trials(deepcopy=False)
    out = {
        f"tune/n_{s.name.lower()}": float(sum(t.state == s for t in trials))
        for s in (TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL, TrialState.RUNNING)
    }
    if out["tune/n_complete"]:
        out["tune/best_score"] = float(study.best_value)
    return out


def trials_table(study: optuna.Study) -> list[dict[str, Any]]:
    """One row per trial: number, state, value, duration_s, params (JSON), mlflow_run_id."""
    rows = []
    for t in study.get_trials(deepcopy=False):
        duration = (
            (t.datetime_complete - t.datetime_start).total_seconds()
            if t.datetime_complete and t.datetime_start
            else None
        )
        rows.append(
            {
                "number": t.number,
                "state": t.state.name,
                "value": t.value,
                "duration_s": None if duration is None else round(duration, 3),
                "params": json.dumps(t.params, sort_keys=True),
                "mlflow_run_id": t.user_attrs.get(MLFLOW_RUN_KEY, ""),
            }
        )
    return rows


def write_results(study: optuna.Study, out_dir: Path) -> tuple[Path, Path]:
    """best_params.yaml (a `train:` mapping for `config.apply_tuned`) and trials.csv.

    Raises:
        NoCompletedTrial: no trial of the study has completed yet (nothing to promote).
    """
    import yaml

    done = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
    if not done:
        raise NoCompletedTrial(f"no trial of study {study.study_name!r} has completed yet")
    best = study.best_trial
    out_dir.mkdir(parents=True, exist_ok=True)
    best_path, trials_path = out_dir / BEST_FILE.name, out_dir / TRIALS_FILE.name
    header = (
        f"# Best trial of Optuna study {study.study_name!r}. Training uses the `train` values\n"
        "# on top of params.yaml only with `train.use_tuned: true` (promote them on purpose).\n"
    )
    body = {
        "study": {
            "name": study.study_name,
            "best_trial": best.number,
            "value": float(best.value),
            "n_complete": len(done),
            "n_trials": len(study.get_trials(deepcopy=False)),
        },
        "train": dict(best.params),
    }
    files.write_text(best_path, header + yaml.safe_dump(body, sort_keys=False))
    rows = trials_table(study)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    files.write_text(trials_path, buf.getvalue())
    return best_path, trials_path


def tune_project(
    work: Path,
    params: Params,
    uri_override: str | None = None,
    storage: str | Path | None = None,
    study_name: str | None = None,
    n_trials: int | None = None,
    timeout: float | None = None,
    heartbeat_interval: int = HEARTBEAT_INTERVAL_S,
) -> tuple[StudyResult, tuple[Path, Path]]:
    """One worker in project directory `work` (the tune stage and `drillpinn tune`).

    Data from `work/data/{sim,split}`; study in `storage` or `<project root>/STORAGE_FILE`;
    MLflow at `uri_override` or the project's store; results written to `work/TUNING_DIR`, its
    figures (`tuning.plots`) there and on the study's parent run.
    The grace period for dead workers' trials is 3 × `heartbeat_interval`.
    """
    from drillpinn.paths import DATA_DIR, SPLIT_DIR
    from drillpinn.tuning.plots import log_plots, write_plots

    root = tracking.project_root(work)
    uri = tracking.tracking_uri(root, uri_override)
    result = run_study(
        params,
        work / DATA_DIR,
        work / SPLIT_DIR,
        root,
        uri,
        storage or root / STORAGE_FILE,
        study_name=study_name,
        n_trials=n_trials,
        timeout=timeout,
        heartbeat_interval=heartbeat_interval,
        grace_period=3 * heartbeat_interval,
    )
    written = write_results(result.study, work / TUNING_DIR)
    log_plots(uri, result.parent_run_id, write_plots(result.study, work / TUNING_DIR))
    return result, written
