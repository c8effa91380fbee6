"""DVC stage `split`: data/sim/ → data/split/ (indices and train-only normalisation stats)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from drillpinn import tracking
from drillpinn.config import ConfigError, load_params
from drillpinn.pipeline import DATA_DIR, SPLIT_DIR, run_split, tracked_stage


def main() -> int:
    work = Path.cwd()
    try:
        cfg = load_params(work / "params.yaml").split
    except ConfigError as err:
        print(f"split: {err}", file=sys.stderr)
        return 2
    root = tracking.project_root(work)
    try:
        with tracked_stage(
            "split", cfg.model_dump(), root, os.environ.get("MLFLOW_TRACKING_URI"), work / DATA_DIR
        ) as metrics:
            metrics.update(run_split(cfg, work / DATA_DIR, work / SPLIT_DIR))
    except (ValueError, FileNotFoundError) as err:
        print(f"split: error: {err}", file=sys.stderr)
        return 2
    for key, value in metrics.items():
        print(f"  {key}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
