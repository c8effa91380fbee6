"""Stages `simulate` (train + validation wells → data/sim/), `simulate_test` (the held-out
test wells → data/test/) and `simulate_calibration` (the μ intervals' calibration wells →
data/calibration/): the same scenario, each with its own seed and count."""

from __future__ import annotations

import time
from pathlib import Path

from drillpinn.config import Params, SimulateConfig
from drillpinn.files import atomic_dir
from drillpinn.paths import CALIBRATION_DIR, DATA_DIR, TEST_DIR
from drillpinn.pipeline.stage import stage_main


def held_out_scenario(params: Params, section: str = "test") -> SimulateConfig:
    """The `simulate` scenario with the own seed and number of wells of a held-out section
    (`test` or `calibration`)."""
    cfg = getattr(params, section)
    return params.simulate.model_copy(update={"seed": cfg.seed, "n_wells": cfg.n_wells})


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


def run_dev(params: Params, work: Path, uri: str, resume: bool = True) -> dict[str, float]:
    return run_simulate(params.simulate, work / DATA_DIR)


def run_test(params: Params, work: Path, uri: str, resume: bool = True) -> dict[str, float]:
    return run_simulate(held_out_scenario(params), work / TEST_DIR)


def run_calibration(params: Params, work: Path, uri: str, resume: bool = True) -> dict[str, float]:
    return run_simulate(held_out_scenario(params, "calibration"), work / CALIBRATION_DIR)


def main(argv: list[str] | None = None) -> int:
    return stage_main("simulate", run_dev, argv, data_dir=DATA_DIR)


def main_test(argv: list[str] | None = None) -> int:
    return stage_main("simulate_test", run_test, argv, section="test", data_dir=TEST_DIR)


def main_calibration(argv: list[str] | None = None) -> int:
    return stage_main(
        "simulate_calibration",
        run_calibration,
        argv,
        section="calibration",
        data_dir=CALIBRATION_DIR,
    )
