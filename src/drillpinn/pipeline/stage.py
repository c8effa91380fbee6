"""What every stage shares: the MLflow run around it, its thread count, its `main()`."""

from __future__ import annotations

import contextlib
import os
import socket
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from drillpinn import tracking
from drillpinn.argtypes import CommandFailed, exit_status
from drillpinn.config import Params, load_params
from drillpinn.distributed import is_rank_zero
from drillpinn.files import directory_hash
from drillpinn.paths import PARAMS_FILE
from drillpinn.tracking_check import (
    check_tracking_uri,
    is_locked,
    is_unreachable,
    locked_message,
    unreachable_message,
)


@contextlib.contextmanager
def tracked_stage(
    stage: str,
    section: dict[str, Any],
    root: Path,
    uri: str | None = None,
    data_dir: Path | None = None,
) -> Iterator[dict[str, float]]:
    """MLflow run for one stage; the caller fills the yielded dict with metrics to log.

    Tags: `stage`, `git_commit`, `host` and `pid` (see `close_stale_runs`, called first), and
    `dataset_hash` of `data_dir` when it exists (at the end, so the simulate stage tags the data
    it just wrote).
    """
    import mlflow

    experiment = tracking.configure(tracking.tracking_uri(root, uri), root)
    close_stale_runs(stage, experiment)
    metrics: dict[str, float] = {}
    t0 = time.perf_counter()
    tags = {
        "stage": stage,
        "git_commit": tracking.git_commit(root),
        "host": socket.gethostname(),
        "pid": str(os.getpid()),
    }
    with tracking.tracked_run(stage, params={stage: section}, tags=tags):
        yield metrics
        metrics[f"{stage}_wall_s"] = round(time.perf_counter() - t0, 3)
        mlflow.log_metrics({k: float(v) for k, v in metrics.items()})
        if data_dir is not None and Path(data_dir).is_dir():
            mlflow.set_tag("dataset_hash", directory_hash(data_dir))


def close_stale_runs(stage: str, experiment_id: str) -> list[str]:
    """End FAILED the RUNNING runs of `stage` whose process, on this host, is gone.

    A stage killed by SIGKILL (or a power cut) cannot end its own run, which would otherwise
    stay RUNNING for ever. Only runs tagged with this host and a process id that no longer
    exists are touched: the same stage running beside this one (a parallel `dvc exp run`, a
    second machine on one tracking server) keeps its run. Returns the closed run ids.
    """
    import mlflow

    client = mlflow.MlflowClient()
    running = client.search_runs(
        [experiment_id],
        filter_string=f"tags.stage = '{stage}' and attributes.status = 'RUNNING'",
    )
    closed = []
    for run in running:
        pid = run.data.tags.get("pid", "")
        if run.data.tags.get("host") != socket.gethostname() or not pid.isdigit():
            continue
        if not _is_alive(int(pid)):
            children = client.search_runs(
                [experiment_id],
                filter_string=f"tags.mlflow.parentRunId = '{run.info.run_id}' "
                "and attributes.status = 'RUNNING'",
            )
            for dead in (*children, run):  # e.g. train/dual_pinn inside train
                client.set_tag(
                    dead.info.run_id, "end_reason", f"process {pid} gone ({stage} restarted)"
                )
                client.set_terminated(dead.info.run_id, status="FAILED")
                closed.append(dead.info.run_id)
    return closed


def _is_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)  # signal 0: only asks whether the process exists
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, under another user
        return True
    return True


def set_threads(n: int) -> None:
    """torch's intra-op thread count (`train.num_threads`): reductions are summed in an order
    that depends on it, so the same count is what makes reruns bit-identical."""
    import torch

    torch.set_num_threads(n)


# One stage's work: (params, work dir, tracking URI, resume) -> figures to log and print.
StageRun = Callable[[Params, Path, str, bool], dict[str, float]]


def run_tracked(
    stage: str,
    run: StageRun,
    work: Path,
    uri_override: str | None = None,
    resume: bool = True,
    section: str | None = None,
    data_dir: Path | None = None,
) -> dict[str, float]:
    """Validate params.yaml at `work`, then run one stage inside its MLflow run.

    Raises ConfigError for invalid params and InputError for a tracking store that does not
    answer or is locked (both before any work) or missing or bad inputs; CommandFailed when
    another process locks the store during the run; anything else is a bug.
    """
    params = load_params(work / PARAMS_FILE)
    root = tracking.project_root(work)
    uri = tracking.tracking_uri(root, uri_override)
    check_tracking_uri(uri)
    values = getattr(params, section or stage).model_dump()
    if not is_rank_zero():  # another DDP rank of the train stage: rank 0 owns the MLflow run
        return run(params, work, uri, resume)
    try:
        with tracked_stage(stage, values, root, uri, data_dir) as metrics:
            metrics.update(run(params, work, uri, resume))
    except Exception as err:
        if is_locked(err):  # MLflow gave up after its 20-s wait
            raise CommandFailed(locked_message(uri)) from err
        if is_unreachable(err):  # the server died mid-run: tracking.HTTP_TIMEOUT_S per try
            raise CommandFailed(unreachable_message(uri, stage)) from err
        raise
    return metrics


def stage_main(
    stage: str,
    run: StageRun,
    argv: list[str] | None,
    section: str | None = None,
    data_dir: Path | None = None,
    summary: Callable[[Path], str] | None = None,
) -> int:
    """`main()` of stages/<stage>.py: run it in the current directory, print its figures."""
    import argparse

    parser = argparse.ArgumentParser(
        prog=f"stages/{stage}.py", description=f"DVC stage `{stage}` (see dvc.yaml)"
    )
    if stage == "train":
        parser.add_argument(
            "--no-resume", action="store_true", help="ignore the checkpoints of an interrupted run"
        )
    args = parser.parse_args(argv)
    work = Path.cwd()

    def run_and_print() -> int:
        metrics = run_tracked(
            stage,
            run,
            work,
            os.environ.get("MLFLOW_TRACKING_URI"),
            resume=not getattr(args, "no_resume", False),
            section=section,
            data_dir=work / data_dir if data_dir else None,
        )
        if summary is not None:
            print(summary(work))
        else:
            for key, value in sorted(metrics.items()):
                print(f"  {key}: {value:.6g}" if isinstance(value, float) else f"  {key}: {value}")
        return 0

    return exit_status(stage, run_and_print)
