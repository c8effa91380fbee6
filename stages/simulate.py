"""DVC stage `simulate`: params.yaml `simulate` section → the dataset in data/sim/."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from drillpinn import tracking
from drillpinn.config import ConfigError, load_params
from drillpinn.pipeline import DATA_DIR, run_simulate, tracked_stage


def main() -> int:
    work = Path.cwd()  # dvc runs stages at the project root (or a queued experiment's copy)
    try:
        cfg = load_params(work / "params.yaml").simulate
    except ConfigError as err:
        print(f"simulate: {err}", file=sys.stderr)
        return 2
    root = tracking.project_root(work)
    try:
        with tracked_stage(
            "simulate",
            cfg.model_dump(),
            root,
            os.environ.get("MLFLOW_TRACKING_URI"),
            work / DATA_DIR,
        ) as metrics:
            metrics.update(run_simulate(cfg, work / DATA_DIR))
    except ValueError as err:
        print(f"simulate: error: {err}", file=sys.stderr)
        return 2
    for key, value in metrics.items():
        print(f"  {key}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
