"""Stage `evaluate`: data/sim + data/test + data/suites + data/split + models → reports/.

Validation and test wells side by side; the claims are the test figures. Timings (latency,
stage wall times) go to reports/timings.json, which is not a DVC output, so that every output
DVC hashes is reproducible to the bit.
"""

from __future__ import annotations

import time
from pathlib import Path

from drillpinn import tracking
from drillpinn.config import Params
from drillpinn.errors import InputError
from drillpinn.paths import (
    DATA_DIR,
    MODELS_DIR,
    REFERENCE_DIR,
    REPORTS_DIR,
    SPLIT_DIR,
    SUITES_DIR,
    TEST_DIR,
)
from drillpinn.pipeline.stage import set_threads, stage_main
from drillpinn.suites import suite_names


def suite_dirs(params: Params, suites_dir: Path | None) -> dict[str, Path] | None:
    """{suite: its directory under `suites_dir`} for every suite of `params`, in report order,
    each checked to hold a dataset (None without `suites_dir`)."""
    if suites_dir is None:
        return None
    dirs = {name: suites_dir / name for name in suite_names(params)}
    missing = [n for n, d in dirs.items() if not (d / "manifest.parquet").is_file()]
    if missing:
        raise InputError(
            f"the suites {', '.join(missing)} are missing from {suites_dir}; run "
            "`dvc repro simulate_suites`"
        )
    return dirs


def run_evaluate(
    params: Params,
    data_dir: Path,
    test_dir: Path,
    split_dir: Path,
    models_dir: Path,
    reports_dir: Path,
    reference_dir: Path,
    suites_dir: Path | None = None,
) -> dict[str, float]:
    """Evaluate every estimator (inside the stage's MLflow run); logs figures and the report.

    `reference_dir`: the frozen reference estimators (`evaluation.evaluate.REFERENCES`).
    `suites_dir`: data/suites/ (one directory per suite of `drillpinn.suites`), or None."""
    import mlflow

    from drillpinn.evaluation.evaluate import evaluate

    t0 = time.perf_counter()
    set_threads(params.train.num_threads)
    times = tracking.stage_wall_times(
        ("simulate", "simulate_test", "simulate_suites", "split", "train")
    )
    suites = suite_dirs(params, suites_dir)
    metrics = evaluate(
        params,
        data_dir,
        test_dir,
        split_dir,
        models_dir,
        reports_dir,
        times,
        reference_dir,
        suites=suites,
    )
    mlflow.log_artifacts(str(reports_dir / "figures"), artifact_path="figures")
    for name in ("report.md", "metrics.json", "metrics_full.json", "timings.json"):
        mlflow.log_artifact(str(reports_dir / name))
    if suites is not None:
        mlflow.log_artifact(str(reports_dir / "robustness.md"))
    flat = _flatten({k: v for k, v in metrics.items() if k != "suites"})
    flat |= _flatten(metrics.get("suites", {}), "suites/")
    flat["evaluate_s"] = round(time.perf_counter() - t0, 3)
    return flat


def _flatten(metrics: dict, prefix: str = "") -> dict[str, float]:
    """{group: {estimator: {key: value}}} -> {"<prefix>group/estimator/key": value}."""
    return {
        f"{prefix}{group}/{name}/{key}": float(v)
        for group, block in metrics.items()
        for name, values in block.items()
        for key, v in values.items()
    }


def run(params: Params, work: Path, uri: str, resume: bool = True) -> dict[str, float]:
    if not (work / TEST_DIR / "manifest.parquet").is_file():
        raise InputError(
            f"the test wells {work / TEST_DIR} are missing; run `dvc repro simulate_test`"
        )
    return run_evaluate(
        params,
        work / DATA_DIR,
        work / TEST_DIR,
        work / SPLIT_DIR,
        work / MODELS_DIR,
        work / REPORTS_DIR,
        work / REFERENCE_DIR,
        work / SUITES_DIR,
    )


def summary(work: Path) -> str:
    return (work / REPORTS_DIR / "report.md").read_text().split("## Figures")[0]


def main(argv: list[str] | None = None) -> int:
    return stage_main("evaluate", run, argv, data_dir=DATA_DIR, summary=summary)
