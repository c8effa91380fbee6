"""DVC stage `evaluate`: data + models → reports/ (metrics.json, figures, report.md)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from drillpinn import tracking
from drillpinn.config import ConfigError, load_params
from drillpinn.pipeline import DATA_DIR, REPORTS_DIR, SPLIT_DIR, run_evaluate, tracked_stage

MODELS_DIR = Path("models")


def main() -> int:
    work = Path.cwd()
    try:
        params = load_params(work / "params.yaml")
    except ConfigError as err:
        print(f"evaluate: {err}", file=sys.stderr)
        return 2
    root = tracking.project_root(work)
    try:
        with tracked_stage(
            "evaluate",
            params.evaluate.model_dump(),
            root,
            os.environ.get("MLFLOW_TRACKING_URI"),
            work / DATA_DIR,
        ) as metrics:
            metrics.update(
                run_evaluate(
                    params, work / DATA_DIR, work / SPLIT_DIR, work / MODELS_DIR, work / REPORTS_DIR
                )
            )
    except (ValueError, FileNotFoundError) as err:
        print(f"evaluate: error: {err}", file=sys.stderr)
        return 2
    print((work / REPORTS_DIR / "report.md").read_text().split("## Figures")[0])
    return 0


if __name__ == "__main__":
    sys.exit(main())
