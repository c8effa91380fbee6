"""`run_stage`: any main stage by name, for the `drillpinn` command and the tests (the stage
scripts import their own module instead, to keep their import closures narrow)."""

from __future__ import annotations

import importlib
from pathlib import Path

from drillpinn.errors import InputError
from drillpinn.paths import DATA_DIR, TEST_DIR
from drillpinn.pipeline.stage import run_tracked

# stage -> (module in drillpinn.pipeline, its run function, params section, dataset it tags)
STAGES = {
    "simulate": ("simulate", "run_dev", "simulate", DATA_DIR),
    "simulate_test": ("simulate", "run_test", "test", TEST_DIR),
    "split": ("split", "run", "split", DATA_DIR),
    "train": ("train", "run", "train", DATA_DIR),
    "evaluate": ("evaluate", "run", "evaluate", DATA_DIR),
}
MAIN_STAGES = tuple(STAGES)


def run_stage(
    stage: str, work: Path, uri_override: str | None = None, resume: bool = True
) -> dict[str, float]:
    """Run one DVC stage of the project at `work` (its params.yaml, data, models, reports),
    tracked in MLflow; the same work as `stages/<stage>.py`."""
    if stage not in STAGES:
        raise InputError(f"unknown stage {stage!r}; allowed: {', '.join(MAIN_STAGES)}")
    module, func, section, data = STAGES[stage]
    run = getattr(importlib.import_module(f"drillpinn.pipeline.{module}"), func)
    return run_tracked(stage, run, work, uri_override, resume, section, work / data)
