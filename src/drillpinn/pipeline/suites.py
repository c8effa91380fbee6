"""Stage `simulate_suites`: params + data/split (the noise scale) → data/suites/<suite>/.

The out-of-distribution test suites of `drillpinn.suites`, read by the evaluate stage only.
"""

from __future__ import annotations

import time
from pathlib import Path

from drillpinn.config import Params
from drillpinn.paths import SPLIT_DIR, SUITES_DIR
from drillpinn.pipeline.stage import stage_main


def run_suites(params: Params, split_dir: Path, out_dir: Path) -> dict[str, float]:
    """Generate every suite into `out_dir` (replaced only once all are complete); returns the
    wells and the simulation wall time per suite."""
    from drillpinn.data.split import read_split
    from drillpinn.suites import write_suites

    _, norm = read_split(split_dir)  # the noise suites' scale: the training wells' std
    metrics: dict[str, float] = {}
    t0 = last = time.perf_counter()

    def on_suite(spec, ds) -> None:
        nonlocal last
        now = time.perf_counter()
        metrics[f"{spec.name}/n_wells"] = ds.n_wells
        metrics[f"{spec.name}/simulate_s"] = round(now - last, 3)
        last = now

    write_suites(params, tuple(norm.surface_std), out_dir, on_suite=on_suite)
    metrics["simulate_suites_s"] = round(time.perf_counter() - t0, 3)
    return metrics


def run(params: Params, work: Path, uri: str, resume: bool = True) -> dict[str, float]:
    return run_suites(params, work / SPLIT_DIR, work / SUITES_DIR)


def main(argv: list[str] | None = None) -> int:
    return stage_main("simulate_suites", run, argv, section="suites")
