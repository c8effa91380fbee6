"""DVC stage `train`: data/sim + data/split → models/ (dual PINN and CNN checkpoints).

A killed run is resumed from models/<estimator>/last.ckpt by the next `dvc repro` (the outs are
`persist: true`); `--no-resume` starts afresh.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from drillpinn import tracking
from drillpinn.config import ConfigError, load_params
from drillpinn.pipeline import DATA_DIR, SPLIT_DIR, run_train, tracked_stage

MODELS_DIR = Path("models")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--no-resume", action="store_true", help="ignore existing checkpoints")
    args = parser.parse_args(argv)
    work = Path.cwd()
    try:
        params = load_params(work / "params.yaml")
    except ConfigError as err:
        print(f"train: {err}", file=sys.stderr)
        return 2
    root = tracking.project_root(work)
    uri = tracking.tracking_uri(root, os.environ.get("MLFLOW_TRACKING_URI"))
    try:
        with tracked_stage(
            "train", params.train.model_dump(), root, uri, work / DATA_DIR
        ) as metrics:
            metrics.update(
                run_train(
                    params,
                    work / DATA_DIR,
                    work / SPLIT_DIR,
                    work / MODELS_DIR,
                    uri,
                    resume=not args.no_resume,
                )
            )
    except (ValueError, FileNotFoundError) as err:
        print(f"train: error: {err}", file=sys.stderr)
        return 2
    for key, value in sorted(metrics.items()):
        print(f"  {key}: {value:.6g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
