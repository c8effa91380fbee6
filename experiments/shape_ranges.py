"""Wider training shapes against the unseen-shapes gap, on development sets (issue 15).

    python experiments/shape_ranges.py dev_suites [N_WELLS] [SEED]
        the `paper` and `unseen_shapes` suites of params.yaml drawn again with suites.seed =
        SEED (default 8128, a development seed: never the suites' 31415) and N_WELLS (200)
        wells each, into experiments/runs/dev_suites/{paper,unseen_shapes}/; the noise scale
        is data/split's training std, as the simulate_suites stage uses it.
    python experiments/shape_ranges.py wide_data [DIR]
        data/sim's wells (same seed and count: the same L, μ and schedules) on surveys drawn
        from WIDE below, into DIR (experiments/runs/wide_data); data/split's normaliser and
        split are used with it, as for the other variant data of reduced_protocol.py.

Then (reduced protocol, docs/state_head.md):

    python experiments/reduced_protocol.py train base '{}' 15 400
    python experiments/reduced_protocol.py train wide '{}' 15 400 experiments/runs/wide_data
    python experiments/reduced_protocol.py compare \
        experiments/runs/wide/models/dual_pinn/latest.ckpt \
        experiments/runs/base/models/dual_pinn/latest.ckpt \
        experiments/runs/dev_suites/unseen_shapes 200
    (and the same on experiments/runs/dev_suites/paper)

No test well and no suite well is read: the development suites have their own seed.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Wider than params.yaml's simulate.survey.drawn, still inside the unseen_shapes suite's ranges
# on every axis but one end each (builds of 6–8 °/30 m, kick-offs above 150 m or below 1300 m,
# final inclinations of 5–10°, second changes of 45–60° stay outside), so the suite stays partly
# outside training. Final inclinations to horizontal, as issue 15 item 1 names.
WIDE = {
    "kickoff_m": [150.0, 1300.0],
    "build_deg_per_30m": [0.5, 6.0],
    "final_inc_deg": [10.0, 90.0],
    "second_p": 0.5,
    "drop_p": 0.5,
    "tangent_m": [150.0, 1200.0],
    "second_change_deg": [10.0, 45.0],
}


def dev_suites(n: int, seed: int) -> dict:
    import numpy as np

    from drillpinn.config import load_params
    from drillpinn.data.dataset import read_dataset, write_dataset
    from drillpinn.data.split import read_split
    from drillpinn.files import atomic_dir
    from drillpinn.suites import generate_suite, suite_specs

    params = load_params(ROOT / "params.yaml")
    if seed == params.suites.seed:
        raise SystemExit(f"seed {seed} is the suites' own; pick a development seed")
    params = params.model_copy(
        update={"suites": params.suites.model_copy(update={"seed": seed, "n_wells": n})}
    )
    ds = read_dataset(ROOT / "data/sim")
    split, _ = read_split(ROOT / "data/split")
    std = np.asarray(ds.surface[split.train], dtype=np.float64).reshape(-1, 2).std(axis=0)
    out = ROOT / "experiments/runs/dev_suites"
    written = []
    for spec in suite_specs(params):
        if spec.name not in ("paper", "unseen_shapes"):
            continue
        target = out / spec.name
        target.parent.mkdir(parents=True, exist_ok=True)
        with atomic_dir(target) as tmp:
            write_dataset(generate_suite(spec, (float(std[0]), float(std[1]))), tmp)
        written.append(str(target))
    return {"written": written, "n_wells": n, "seed": seed}


def wide_data(directory: str) -> dict:
    sys.path.insert(0, str(ROOT / "experiments"))
    from reduced_protocol import paper_data

    return paper_data(directory, {"survey": {"mode": "drawn", "drawn": WIDE}})


def main(argv: list[str]) -> None:
    what, rest = argv[0], argv[1:]
    if what == "dev_suites":
        n = int(rest[0]) if rest else 200
        result = dev_suites(n, int(rest[1]) if len(rest) > 1 else 8128)
    elif what == "wide_data":
        result = wide_data(rest[0] if rest else "experiments/runs/wide_data")
    else:
        raise SystemExit(f"unknown experiment {what!r}; allowed: dev_suites, wide_data")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main(sys.argv[1:])
