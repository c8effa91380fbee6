"""Stage entry points shared by `stages/*.py`, the `drillpinn` command and the tests.

Each `run_<stage>` takes its typed config and paths, does the work, writes its outputs
atomically (built in a temporary sibling, swapped in complete) and returns the figures it logs.
`tracked_stage` wraps one in an MLflow run with the stage's params, the git commit and the
dataset hash.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from drillpinn import tracking
from drillpinn.config import SimulateConfig, SplitConfig
from drillpinn.io import atomic_dir

DATA_DIR = Path("data/sim")
SPLIT_DIR = Path("data/split")


def run_simulate(cfg: SimulateConfig, out_dir: Path, progress: bool = True) -> dict[str, float]:
    """Generate the dataset into `out_dir` (replaced only once complete); returns sizes."""
    from tqdm import tqdm

    from drillpinn.data.dataset import dataset_sizes, generate, write_dataset

    t0 = time.perf_counter()
    with tqdm(total=cfg.n_wells, unit="well", desc="simulate", disable=not progress) as bar:
        ds = generate(cfg, on_progress=bar.update)
    sim_s = time.perf_counter() - t0
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    with atomic_dir(out_dir) as tmp:
        write_dataset(ds, tmp)
    sizes = dataset_sizes(ds)
    sizes.update(
        simulate_s=round(sim_s, 3),
        write_s=round(time.perf_counter() - t0 - sim_s, 3),
        cell_updates_per_s=ds.meta["cell_updates"] / sim_s,
    )
    return sizes


def run_split(cfg: SplitConfig, data_dir: Path, out_dir: Path) -> dict[str, float]:
    """Split the wells and fit the normaliser on the training wells."""
    from drillpinn.data.dataset import read_dataset
    from drillpinn.data.split import Normaliser, split_wells, write_split

    t0 = time.perf_counter()
    ds = read_dataset(data_dir)
    split = split_wells(ds.n_wells, cfg.val_fraction, cfg.seed)
    norm = Normaliser.fit(ds, split.train)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    with atomic_dir(out_dir) as tmp:
        write_split(tmp, split, norm)
    return {
        "n_train": len(split.train),
        "n_val": len(split.val),
        "split_s": round(time.perf_counter() - t0, 3),
    }


@contextlib.contextmanager
def tracked_stage(
    stage: str,
    section: dict[str, Any],
    root: Path,
    uri: str | None = None,
    data_dir: Path | None = None,
) -> Iterator[dict[str, float]]:
    """MLflow run for one stage; the caller fills the yielded dict with metrics to log.

    Tags: `stage`, `git_commit`, and `dataset_hash` of `data_dir` when it exists (at the end,
    so the simulate stage tags the data it just wrote).
    """
    import mlflow

    from drillpinn.data.dataset import directory_hash

    tracking.configure(tracking.tracking_uri(root, uri), root)
    metrics: dict[str, float] = {}
    t0 = time.perf_counter()
    with tracking.tracked_run(
        stage,
        params={stage: section},
        tags={"stage": stage, "git_commit": tracking.git_commit(root)},
    ):
        yield metrics
        metrics[f"{stage}_wall_s"] = round(time.perf_counter() - t0, 3)
        mlflow.log_metrics({k: float(v) for k, v in metrics.items()})
        if data_dir is not None and Path(data_dir).is_dir():
            mlflow.set_tag("dataset_hash", directory_hash(data_dir))


def run_train(
    params,
    data_dir: Path,
    split_dir: Path,
    models_dir: Path,
    uri: str,
    resume: bool = True,
    progress: bool = True,
    budget=None,
) -> dict[str, float]:
    """Train both estimators (inside the stage's MLflow run); flat `estimator/split/key` dict."""
    from drillpinn.training.fit import fit

    cfg = params.train
    if cfg.use_tuned:
        from drillpinn.config import apply_tuned

        cfg = apply_tuned(cfg, TUNED_FILE)
    models_dir.mkdir(parents=True, exist_ok=True)
    results = fit(
        cfg,
        params.simulate,
        data_dir,
        split_dir,
        models_dir,
        uri,
        resume=resume,
        progress=progress,
        budget=budget,
    )
    return {f"{name}/{key}": value for name, m in results.items() for key, value in m.items()}


TUNED_FILE = Path("reports/tuning/best_params.yaml")


REPORTS_DIR = Path("reports")


def run_evaluate(
    params, data_dir: Path, split_dir: Path, models_dir: Path, reports_dir: Path
) -> dict[str, float]:
    """Evaluate every estimator (inside the stage's MLflow run); logs figures and the report."""
    import mlflow

    from drillpinn.evaluation.evaluate import evaluate

    t0 = time.perf_counter()
    times = tracking.stage_wall_times(("simulate", "split", "train"))
    metrics = evaluate(params, data_dir, split_dir, models_dir, reports_dir, times)
    mlflow.log_artifacts(str(reports_dir / "figures"), artifact_path="figures")
    mlflow.log_artifact(str(reports_dir / "report.md"))
    mlflow.log_artifact(str(reports_dir / "metrics.json"))
    flat = {
        f"{name}/{key}": float(v)
        for name, block in metrics.items()
        if isinstance(block, dict)
        for key, v in block.items()
    }
    flat["n_val"] = metrics["n_val"]
    flat["evaluate_s"] = round(time.perf_counter() - t0, 3)
    return flat


MODELS_DIR = Path("models")
MAIN_STAGES = ("simulate", "split", "train", "evaluate")


def run_stage(
    stage: str, work: Path, uri_override: str | None = None, resume: bool = True
) -> dict[str, float]:
    """Run one DVC stage of the project at `work` (its params.yaml, its data/models/reports),
    tracked in MLflow; what `stages/<stage>.py` and `drillpinn <stage>` both call.

    Raises ConfigError for invalid params (before any work) and ValueError/FileNotFoundError
    for missing or bad inputs.
    """
    from drillpinn.config import load_params

    if stage not in MAIN_STAGES:
        raise ValueError(f"unknown stage {stage!r}; allowed: {', '.join(MAIN_STAGES)}")
    params = load_params(work / "params.yaml")
    root = tracking.project_root(work)
    uri = tracking.tracking_uri(root, uri_override)
    data, split = work / DATA_DIR, work / SPLIT_DIR
    section = getattr(params, stage).model_dump()
    with tracked_stage(stage, section, root, uri, data) as metrics:
        if stage == "simulate":
            metrics.update(run_simulate(params.simulate, data))
        elif stage == "split":
            metrics.update(run_split(params.split, data, split))
        elif stage == "train":
            metrics.update(run_train(params, data, split, work / MODELS_DIR, uri, resume=resume))
        else:
            metrics.update(run_evaluate(params, data, split, work / MODELS_DIR, work / REPORTS_DIR))
    return metrics


def stage_script(stage: str, argv: list[str] | None = None) -> int:
    """`main()` of stages/<stage>.py: run it in the current directory, print its figures."""
    import argparse
    import os
    import sys

    from drillpinn.config import ConfigError

    parser = argparse.ArgumentParser(
        prog=f"stages/{stage}.py", description=f"DVC stage `{stage}` (see dvc.yaml)"
    )
    if stage == "train":
        parser.add_argument(
            "--no-resume", action="store_true", help="ignore the checkpoints of an interrupted run"
        )
    args = parser.parse_args(argv)
    try:
        metrics = run_stage(
            stage,
            Path.cwd(),
            os.environ.get("MLFLOW_TRACKING_URI"),
            resume=not getattr(args, "no_resume", False),
        )
    except (ConfigError, ValueError, FileNotFoundError) as err:
        print(f"{stage}: error: {err}", file=sys.stderr)
        return 2
    if stage == "evaluate":
        print((Path.cwd() / REPORTS_DIR / "report.md").read_text().split("## Figures")[0])
    else:
        for key, value in sorted(metrics.items()):
            print(f"  {key}: {value:.6g}" if isinstance(value, float) else f"  {key}: {value}")
    return 0
