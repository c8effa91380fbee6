"""`drillpinn split|train|evaluate`: the pipeline's stages outside DVC, the same code as
`stages/*.py`; `evaluate --seeds N` trains and evaluates N seeds (drillpinn.pipeline.seeds)."""

from __future__ import annotations

import argparse
from pathlib import Path

from drillpinn.argtypes import positive_int


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "split", help="split data/sim into train/validation wells (the `split` stage, no DVC)"
    )
    p.set_defaults(run=lambda args: run_stage("split"))
    p = subparsers.add_parser(
        "train",
        help="train the dual PINN and the CNN (the `train` stage, no DVC)",
        description="Train both estimators on data/sim + data/split of the current directory "
        "with params.yaml. An interrupted run continues from models/<estimator>/latest.ckpt.",
    )
    p.add_argument(
        "--resume",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="continue an interrupted run from its last checkpoint (default: yes)",
    )
    p.set_defaults(run=lambda args: run_stage("train", resume=args.resume))
    p = subparsers.add_parser(
        "evaluate",
        help="compare the estimators on the validation wells (the `evaluate` stage, no DVC)",
        description="Without --seeds: evaluate models/ into reports/. With --seeds N: train "
        "both estimators N times (seeds train.seed … train.seed+N−1; a seed already trained "
        "with the same config and data is only re-evaluated) and report the headline metrics "
        "as mean ± std, on the test wells and every suite of data/suites, in reports/seeds/ "
        "(seeds.json, seeds.md, seeds.png).",
    )
    p.add_argument(
        "--seeds", type=positive_int, metavar="N", help="train and evaluate N times and aggregate"
    )
    p.set_defaults(run=run_evaluate)


def run_stage(stage: str, resume: bool = True) -> int:
    """Run one stage in the current directory and print its figures."""
    import os

    from drillpinn.pipeline.run import run_stage as run_named

    metrics = run_named(stage, Path.cwd(), os.environ.get("MLFLOW_TRACKING_URI"), resume=resume)
    for key, value in sorted(metrics.items()):
        print(f"  {key}: {value}")
    return 0


def run_evaluate(args: argparse.Namespace) -> int:
    """The evaluate stage, or with `--seeds` the evaluation of that many training seeds."""
    if args.seeds is None:
        return run_stage("evaluate")
    import os

    from drillpinn import tracking
    from drillpinn.config import load_params
    from drillpinn.paths import (
        CALIBRATION_DIR,
        DATA_DIR,
        REPORTS_DIR,
        SPLIT_DIR,
        SUITES_DIR,
        TEST_DIR,
    )
    from drillpinn.pipeline.seeds import evaluate_seeds, format_summary
    from drillpinn.tracking_check import check_tracking_uri

    work = Path.cwd()
    params = load_params(work / "params.yaml")
    root = tracking.project_root(work)
    uri = tracking.tracking_uri(root, os.environ.get("MLFLOW_TRACKING_URI"))
    check_tracking_uri(uri)
    tracking.configure(uri, root)
    with tracking.tracked_run("evaluate/seeds", params={"seeds": args.seeds}):
        summary = evaluate_seeds(
            params,
            args.seeds,
            work / DATA_DIR,
            work / TEST_DIR,
            work / SPLIT_DIR,
            work / REPORTS_DIR / "seeds",
            uri,
            calibration_dir=work / CALIBRATION_DIR,
            suites_dir=work / SUITES_DIR,
        )
    print(format_summary(summary))
    return 0
