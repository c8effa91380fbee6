"""Speed and memory of the batched simulator against the readable single-well scheme.

Simulates N wells with the paper's dataset distribution (L ~ U[2500, 4000] m, μs ~ U[0.2, 0.8],
μk = r·μs with r ~ U[0.3, 0.9], 60 RPM, reference variant, seeded) and prints the wall time,
cell updates per second, peak memory, the time projected for the paper's 1000-well dataset and for
the default out-of-distribution suites (the `simulate_suites` stage), and
the speed-up over `drillpinn.sim.scheme.simulate_well` measured in the same process on the first
well. The kernel is loaded (compiled or read from numba's cache) by a warm-up run first, so no
compile time enters the figures.

    .venv/bin/python benchmarks/simulate.py --wells 128 --duration 100
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import time

import numpy as np

from drillpinn.sim.grid import build_grid
from drillpinn.sim.params import StringParams
from drillpinn.sim.scheme import simulate_well
from drillpinn.sim.simulate import simulate, steps_for
from drillpinn.sim.well import wellB

PAPER_WELLS, PAPER_DURATION = 1000, 100.0  # the paper's dataset: 1000 wells x 100 s
# the default out-of-distribution suites (params.yaml `suites`, the simulate_suites stage): seven
# suites of 100 wells x 100 s and mid_operation's 100 wells x 300 s, in well-seconds
SUITES_WELL_S = 7 * 100 * 100.0 + 100 * 300.0


def sample_wells(n: int, seed: int) -> dict[str, np.ndarray]:
    """The paper's dataset distribution (design.md, decision 4)."""
    rng = np.random.default_rng(seed)
    lengths = rng.uniform(2500.0, 4000.0, n)
    mu_s = rng.uniform(0.2, 0.8, n)
    mu_k = rng.uniform(0.3, 0.9, n) * mu_s
    return {"lengths": lengths, "mu_s": mu_s, "mu_k": mu_k}


def peak_rss_mib() -> float:
    """Peak resident set size of this process so far [MiB] (ru_maxrss is KiB on Linux)."""
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / 1024 / (1024 if platform.system() == "Darwin" else 1)


def row(label: str, value: str) -> None:
    print(f"{label + ':':<28}{value}")


def best_of(repeat: int, fn):
    """(result of the last call, wall times [s] of `repeat` calls)."""
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
    return out, walls


def spread(walls: list[float]) -> str:
    if len(walls) == 1:
        return f"{walls[0]:.3g} s"
    return f"best {min(walls):.3g} s, median {statistics.median(walls):.3g} s of {len(walls)}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--wells", type=int, default=64)
    ap.add_argument("--duration", type=float, default=100.0, help="[s] per well")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--chunk-size", type=int, default=64, help="wells per kernel call")
    ap.add_argument(
        "--depths", type=int, default=100, help="stored field depths per well (0: every cell node)"
    )
    ap.add_argument("--field-dt", type=float, default=0.1, help="[s] between stored fields")
    ap.add_argument(
        "--readable-duration",
        type=float,
        default=20.0,
        help="[s] simulated by the readable scheme (0: skip it)",
    )
    ap.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="time every measurement this many times; rates use the best (least disturbed)",
    )
    args = ap.parse_args()

    params = StringParams()  # reference variant
    well = wellB()
    wells = sample_wells(args.wells, args.seed)
    dt_out = params.numerics.dt_out
    n_steps = steps_for(args.duration, dt_out)
    t_field = np.arange(0, n_steps, round(args.field_dt / dt_out)) * dt_out
    depths = None
    if args.depths:
        depths = np.stack([np.linspace(0.0, L, args.depths) for L in wells["lengths"]])
    try:
        import numba

        threads = numba.get_num_threads()
    except ImportError:  # pragma: no cover - numba is a dependency
        threads = 1
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    row(
        "machine",
        f"{platform.machine()}, {os.cpu_count()} CPUs, numba threads {threads}, "
        f"load average {load} at start",
    )
    row(
        "run",
        f"{args.wells} wells x {args.duration:g} s, chunk {args.chunk_size}, fields every "
        f"{args.field_dt:g} s at {args.depths or 'every node'} depths, seed {args.seed}",
    )

    t0 = time.perf_counter()
    simulate(params, well, 3000.0, 0.5, 0.3, 60.0, 0.1)  # load / compile the kernel
    row("kernel warm-up (excluded)", f"{time.perf_counter() - t0:.2f} s (numba load or compile)")
    rss_before = peak_rss_mib()

    def batch():
        return simulate(
            params,
            well,
            wells["lengths"],
            wells["mu_s"],
            wells["mu_k"],
            60.0,
            args.duration,
            t_field=t_field,
            depths=depths,
            chunk_size=args.chunk_size,
        )

    result, walls = best_of(args.repeat, batch)
    rss_after = peak_rss_mib()
    wall = min(walls)
    rate = result.cell_updates / wall
    arrays = (result.omega_td, result.tau_m, result.omega_sp, result.omega, result.tau)
    out_mib = sum(a.nbytes for a in arrays) / 2**20
    row("batched wall time", f"{spread(walls)} ({wall / args.wells * 1e3:.1f} ms/well)")
    row("cell updates", f"{result.cell_updates:.3e}")
    row("cell updates per second", f"{rate:.3e}")
    row(
        "peak RSS (ru_maxrss)",
        f"{rss_after:.0f} MiB (before the batch {rss_before:.0f} MiB; "
        f"output arrays {out_mib:.0f} MiB)",
    )
    projected = wall * PAPER_WELLS / args.wells * PAPER_DURATION / args.duration
    row(f"projected {PAPER_WELLS} x {PAPER_DURATION:g} s", f"{projected:.0f} s")
    suites = wall / (args.wells * args.duration) * SUITES_WELL_S
    row("projected default suites", f"{suites:.0f} s (simulate_suites: 8 suites, 800 wells)")

    if args.readable_duration <= 0:
        return
    # Same first well, same duration: the readable numpy scheme, then the kernel alone.
    L, ms, mk = (float(wells[k][0]) for k in ("lengths", "mu_s", "mu_k"))
    grid = build_grid(params, L, well)
    n_ref = steps_for(args.readable_duration, dt_out)
    ref, ref_walls = best_of(args.repeat, lambda: simulate_well(params, grid, ms, mk, 60.0, n_ref))
    ref_rate = n_ref * grid.n_sub * grid.n_cells / min(ref_walls)
    one, one_walls = best_of(
        args.repeat, lambda: simulate(params, well, L, ms, mk, 60.0, args.readable_duration)
    )
    one_rate = one.cell_updates / min(one_walls)
    diff = np.max(np.abs(one.tau_m[0] - ref.tau_m)) / np.max(np.abs(ref.tau_m))
    row(
        "readable scheme, 1 well",
        f"L = {L:.0f} m, {args.readable_duration:g} s: {spread(ref_walls)}, "
        f"{ref_rate:.3e} cell updates/s",
    )
    row(
        "kernel, same well alone",
        f"{spread(one_walls)}, {one_rate:.3e} cell updates/s, "
        f"{one_rate / ref_rate:.0f}x readable (max rel. torque difference {diff:.1e})",
    )
    row("batched vs readable", f"{rate / ref_rate:.0f}x (cell updates per second)")


if __name__ == "__main__":
    main()
