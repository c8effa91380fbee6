"""MLflow set-up in one place (design.md decision 9).

Default store: an embedded SQLite file `mlflow.db` at the project root, always by absolute path,
with artifacts in `<root>/mlartifacts`. `dvc exp run --queue` runs stages in a temporary copy
under `<root>/.dvc/tmp/exps/…`; `project_root` maps such a copy back to the real root so queued
experiments land in the user's store too. A URI given by the caller (the stages pass
`MLFLOW_TRACKING_URI`) wins. Every run gets an explicit name (seeding makes generated names
repeat) and ends FINISHED, or FAILED on any exception including Ctrl-C and SIGTERM.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

EXPERIMENT = "drillpinn"


def project_root(start: str | Path) -> Path:
    """The repository root above `start`, seen through a DVC experiment's temporary copy."""
    path = Path(start).resolve()
    parts = path.parts
    for i in range(len(parts) - 3):
        if parts[i : i + 3] == (".dvc", "tmp", "exps"):
            return Path(*parts[:i])
    for candidate in (path, *path.parents):
        if (candidate / "dvc.yaml").is_file() or (candidate / "pyproject.toml").is_file():
            return candidate
    return path


def tracking_uri(root: str | Path, override: str | None = None) -> str:
    """`override` if given, else `sqlite:///<abs root>/mlflow.db`."""
    if override:
        return override
    return f"sqlite:///{Path(root).resolve() / 'mlflow.db'}"


# A tracking server that answered the start check (tracking_check) but dies mid-run: each MLflow
# request gives up after HTTP_TIMEOUT_S per try and HTTP_RETRIES retries (10.0 s measured against
# a silent socket by benchmarks/tracking_timeout.py; issue 19's bar is 15 s) instead of MLflow's
# defaults (120 s per try, 7 retries: many minutes of silence). The read timeout is per
# socket read, not per upload, so a live server storing a large artifact is not cut off. A value
# the user set in the environment wins.
HTTP_TIMEOUT_S = 5
HTTP_RETRIES = 1


def bound_http_requests(uri: str) -> None:
    """For a tracking server (`http(s)://`), MLflow's per-request timeout and retries are
    HTTP_TIMEOUT_S and HTTP_RETRIES unless the environment already sets them."""
    if uri.startswith(("http://", "https://")):
        os.environ.setdefault("MLFLOW_HTTP_REQUEST_TIMEOUT", str(HTTP_TIMEOUT_S))
        os.environ.setdefault("MLFLOW_HTTP_REQUEST_MAX_RETRIES", str(HTTP_RETRIES))


def configure(uri: str, root: str | Path, experiment: str = EXPERIMENT) -> str:
    """Point MLflow at `uri` and make sure `experiment` exists; returns its id."""
    import mlflow

    bound_http_requests(uri)
    mlflow.set_tracking_uri(uri)
    exp = mlflow.get_experiment_by_name(experiment)
    if exp is not None:
        mlflow.set_experiment(experiment)
        return exp.experiment_id
    location = None
    if uri.startswith("sqlite:") or uri.startswith("file:") or "://" not in uri:
        location = (Path(root).resolve() / "mlartifacts").as_uri()
    try:
        exp_id = mlflow.create_experiment(experiment, artifact_location=location)
    except mlflow.exceptions.MlflowException:
        # Another process (a second tuning worker, a parallel stage) created it between the
        # lookup and the create: use theirs. Anything else is a real error.
        exp = mlflow.get_experiment_by_name(experiment)
        if exp is None:
            raise
        exp_id = exp.experiment_id
    mlflow.set_experiment(experiment)
    return exp_id


def flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mapping → {'a.b': value}, the form MLflow params take."""
    out: dict[str, Any] = {}
    for key, value in d.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, f"{name}."))
        else:
            out[name] = value
    return out


PARAM_BATCH = 100  # MLflow's limit of params per logging call


def log_params(params: Mapping[str, Any], run_id: str | None = None) -> None:
    """Log a nested mapping as flattened params, in batches of MLflow's limit: into the active
    run, or with `run_id` into that run through the client (it need not be active)."""
    import mlflow

    items = list(flatten(params).items())
    for i in range(0, len(items), PARAM_BATCH):
        batch = items[i : i + PARAM_BATCH]
        if run_id is None:
            mlflow.log_params(dict(batch))
        else:
            entities = [mlflow.entities.Param(k, str(v)) for k, v in batch]
            mlflow.MlflowClient().log_batch(run_id, params=entities)


def git_commit(root: str | Path) -> str:
    """HEAD's commit, with `-dirty` when the tree has changes; `unknown` outside git."""
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return sha + ("-dirty" if dirty.strip() else "")


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM (dvc or a scheduler stopping us) unwinds like Ctrl-C so the run is closed."""

    def handler(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def tracked_run(
    name: str,
    params: Mapping[str, Any] | None = None,
    tags: Mapping[str, str] | None = None,
    nested: bool = False,
    run_id: str | None = None,
) -> Iterator[Any]:
    """An MLflow run named `name` that ends FINISHED, or FAILED on any exception/interrupt.

    With `run_id` the existing run is reopened instead (an Optuna study's parent run, shared by
    its workers and reruns).
    """
    import mlflow

    with _sigterm_as_interrupt():
        run = mlflow.start_run(run_id=run_id, run_name=name, nested=nested, tags=dict(tags or {}))
        try:
            if params:
                log_params(params)
            yield run
        except BaseException:
            mlflow.end_run(status="FAILED")
            raise
        mlflow.end_run(status="FINISHED")


def stage_wall_times(stages: tuple[str, ...]) -> dict[str, float]:
    """`<stage>_wall_s` of the latest FINISHED top-level run of each stage (where logged)."""
    import mlflow

    out: dict[str, float] = {}
    for stage in stages:
        runs = mlflow.search_runs(
            experiment_names=[EXPERIMENT],
            filter_string=f"attributes.run_name = '{stage}' and attributes.status = 'FINISHED'",
            order_by=["attributes.start_time DESC"],
            max_results=1,
            output_format="list",
        )
        if runs and f"{stage}_wall_s" in runs[0].data.metrics:
            out[stage] = runs[0].data.metrics[f"{stage}_wall_s"]
    return out
