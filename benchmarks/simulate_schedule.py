"""Wall time of the simulate stage's data generation under two schedules of numba's parallel
loop over wells, and that both give the same data bit for bit.

The kernel runs the wells of a 64-well chunk in parallel (`sim.kernel.run_batch`). Numba's
default hands each thread one contiguous block of the chunk; the wells of the field scenario
differ in cost (record length × sub-steps: coefficient of variation 0.65 on the default data),
so one thread waits for the other at every chunk's end. `numba.set_parallel_chunksize(1)`
hands out one well at a time instead. Both schedules run in the same process, alternately, the
kernel loaded by a warm-up first; the figure is the best of `--repeats` per schedule (the least
disturbed run), and the ratio is default / one-at-a-time.

    NUMBA_NUM_THREADS=2 .venv/bin/python benchmarks/simulate_schedule.py --wells 256
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numba
import numpy as np

from drillpinn.config import load_params
from drillpinn.data.dataset import generate

ROOT = Path(__file__).resolve().parents[1]
SCHEDULES = {"default (blocks)": 0, "one well at a time": 1}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--wells", type=int, default=256, help="wells generated per run")
    ap.add_argument("--repeats", type=int, default=2, help="runs per schedule")
    args = ap.parse_args()
    sim = load_params(ROOT / "params.yaml").simulate
    cfg = sim.model_copy(update={"n_wells": args.wells})
    generate(cfg.model_copy(update={"n_wells": 2}))  # compile / load the kernel
    walls: dict[str, list[float]] = {name: [] for name in SCHEDULES}
    data: dict[str, object] = {}
    for _ in range(args.repeats):
        for name, chunk in SCHEDULES.items():
            numba.set_parallel_chunksize(chunk)
            t0 = time.perf_counter()
            data[name] = generate(cfg)
            walls[name].append(time.perf_counter() - t0)
    numba.set_parallel_chunksize(0)
    a, b = (data[name] for name in SCHEDULES)
    same = all(
        np.array_equal(np.asarray(getattr(a, k)), np.asarray(getattr(b, k)), equal_nan=True)
        for k in ("surface", "tau_m_full", "omega", "tau")
    )
    print(
        f"{args.wells} wells of the default field scenario, numba threads {numba.get_num_threads()}"
    )
    for name, w in walls.items():
        print(f"  {name:>20}: best {min(w):.1f} s of {len(w)} ({', '.join(f'{x:.1f}' for x in w)})")
    base, new = (min(walls[name]) for name in SCHEDULES)
    print(f"  default / one at a time: {base / new:.3f}x; data bit for bit the same: {same}")


if __name__ == "__main__":
    main()
