"""Optuna trials per hour at the default per-trial budget on this CPU, with 1 and 2 workers.

Uses the real params.yaml (its `train` base and `tune` space and budget: tune.max_epochs epochs
on tune.max_wells train wells) on a dataset of the default shape with just the wells a trial
touches (simulated once into --work, ~2 min). For each worker count W it starts W worker
processes on one fresh journal storage and MLflow store, each with OMP_NUM_THREADS = cores / W
(or --threads), that together run --trials trials, and prints the mean trial duration and the
throughput

    trials/hour = finished trials / (last trial end − first trial start) × 3600

(worker start-up excluded). Every measurement runs the same configurations: a trial's draw
depends only on the seed and its number while TPE is in its random start-up phase. Trials are
not pruned here (the median pruner waits for tune.pruner_startup_trials finished trials), so a
long sweep that prunes runs faster.

    python benchmarks/tune.py [--trials 4] [--workers 1 2] [--threads N] [--work DIR]

Oversubscribed OpenMP threads spin: on a machine shared with other jobs, 2 threads a worker can
be 10x slower than 1 (compare --threads 1).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def dataset(work: Path, params) -> tuple[Path, Path]:
    """Default-shape wells, as many as one trial uses (kept in `work` for reruns)."""
    from drillpinn.pipeline.simulate import run_simulate
    from drillpinn.pipeline.split import run_split

    data, split = work / "data" / "sim", work / "data" / "split"
    tune, frac = params.tune, params.split.val_fraction
    n_train = tune.max_wells or round(params.simulate.n_wells * (1 - frac))
    n_wells = min(params.simulate.n_wells, math.ceil(n_train / (1 - frac)) + 2)
    if not (split / "indices.json").is_file():
        t0 = time.perf_counter()
        sim = params.simulate.model_copy(update={"n_wells": n_wells})
        run_simulate(sim, data, progress=False)
        run_split(params.split, data, split)
        print(f"simulated {n_wells} default wells in {time.perf_counter() - t0:.0f} s")
    return data, split


def worker(args: argparse.Namespace) -> None:
    from drillpinn.config import load_params
    from drillpinn.tuning.study import run_study

    params = load_params(ROOT / "params.yaml")
    run_study(
        params,
        args.data,
        args.split,
        args.run_dir,
        f"sqlite:///{args.run_dir / 'mlflow.db'}",
        args.run_dir / "study.journal",
        study_name="benchmark",
        n_trials=args.trials,
    )


def measure(
    work: Path, data: Path, split: Path, n_workers: int, trials: int, threads: int | None
) -> None:
    import optuna

    from drillpinn.tuning.storage import open_storage

    run_dir = work / f"workers-{n_workers}"
    run_dir.mkdir(parents=True, exist_ok=True)
    for stale in ("study.journal", "mlflow.db"):
        (run_dir / stale).unlink(missing_ok=True)
    threads = threads or max(1, (os.cpu_count() or 1) // n_workers)
    env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
    if trials % n_workers:
        sys.exit(f"--trials {trials} must be a multiple of every worker count ({n_workers})")
    cmd = [sys.executable, __file__, "--worker", "--trials", str(trials // n_workers)]
    cmd += ["--data", str(data), "--split", str(split), "--run-dir", str(run_dir)]
    log = (run_dir / "workers.log").open("w")
    procs = [subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)]
    time.sleep(5)  # the first worker creates the study and MLflow store; the others join
    procs += [
        subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
        for _ in range(n_workers - 1)
    ]
    if any(p.wait() for p in procs):
        sys.exit(f"a worker failed; see {run_dir / 'workers.log'}")
    load = os.getloadavg()[1]  # 5-min average: other jobs on this machine slow the trials
    study = optuna.load_study(
        study_name="benchmark", storage=open_storage(run_dir / "study.journal")
    )
    done = [t for t in study.trials if t.datetime_complete is not None]
    durations = [(t.datetime_complete - t.datetime_start).total_seconds() for t in done]
    span = max(t.datetime_complete for t in done) - min(t.datetime_start for t in done)
    rate = len(done) / span.total_seconds() * 3600
    states = sorted({t.state.name for t in done})
    print(
        f"{n_workers} worker(s) x {threads} thread(s): {len(done)} trials ({', '.join(states)}), "
        f"mean {statistics.mean(durations):.0f} s/trial, {rate:.0f} trials/hour "
        f"(load average {load:.1f})"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trials", type=int, default=4, help="trials per measurement")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--threads", type=int, help="torch threads a worker (cores / workers)")
    parser.add_argument("--work", type=Path, help="dataset and stores (default: a temp dir)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    for hidden in ("--data", "--split", "--run-dir"):
        parser.add_argument(hidden, type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args)
        return

    from drillpinn.config import load_params

    params = load_params(ROOT / "params.yaml")
    tune = params.tune
    print(
        f"per-trial budget: {tune.max_epochs} epochs on {tune.max_wells} train wells "
        f"(batch {params.train.batch_size}), dual PINN only; {os.cpu_count()} CPUs"
    )
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        data, split = dataset(work, params)
        for n in args.workers:
            measure(work, data, split, n, args.trials, args.threads)


if __name__ == "__main__":
    main()
