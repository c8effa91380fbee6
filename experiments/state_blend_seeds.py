"""The state blend over training seeds: each seed's dual PINN exported with and without it, scored
on the claim sets (issue 13; the blend's form and its fit were chosen on validation wells,
experiments/tau_blend.py and docs/state_blend.md).

    python experiments/state_blend_seeds.py CKPT[,CKPT...] [NAME]

For each exported checkpoint (e.g. models/dual_pinn.ckpt for seed 42 and
experiments/runs/lc_dual_pinn_800_s43/models/dual_pinn.ckpt for seed 43): the estimator as the
train stage exports it (`train.inference_smoothing`), its blend fitted on the 200 validation
wells of data/sim exactly as the train stage fits it (`pipeline.train.fit_state_blend`), and
on each of the paper suite (100 wells), the test wells (200), the unseen_shapes suite (100)
and the noise and logger suites (100 each; the blend's weights were fitted on clean windows):
ω and τ relative L2 pooled over the label grid (the evaluate stage's figure), over the whole
field, at the surface and at the bit, for the blended and the bare field, and the per-well
difference blended − bare with its 95 % paired bootstrap interval. Then the mean over the
seeds. Writes experiments/results/state_blend_seeds[_NAME].json.
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SETS = (("paper", "data/suites/paper", 100), ("test", "data/test", 200),
        ("unseen_shapes", "data/suites/unseen_shapes", 100),
        ("noise_0.02", "data/suites/noise_0.02", 100), ("noise_0.1", "data/suites/noise_0.1", 100),
        ("logger", "data/suites/logger", 100))  # fmt: skip


def _fields(est, data: str, n: int):
    from drillpinn.data.dataset import read_dataset

    ds = read_dataset(ROOT / data)
    ids = list(range(min(n, ds.n_wells)))
    surface, length = np.asarray(ds.surface[ids]), ds.manifest["length_m"].to_numpy()[ids]
    f = est.field(surface, length, None, ds.omega.shape[2], ds.wells(ids))
    true = [np.asarray(getattr(ds, k)[ids], dtype=np.float64) for k in ("omega", "tau")]
    return (f.omega, f.tau), true


def _pooled(pred: np.ndarray, true: np.ndarray, sl: slice) -> float:
    return float(np.linalg.norm(pred[..., sl] - true[..., sl]) / np.linalg.norm(true[..., sl]))


def score(ckpt: str) -> dict:
    import torch

    from drillpinn.config import load_params
    from drillpinn.estimator import Estimator
    from drillpinn.evaluation.uncertainty import paired_difference
    from drillpinn.pipeline.train import blend_wells, fit_state_blend

    torch.set_num_threads(1)
    params = load_params(ROOT / "params.yaml")
    bare = Estimator.from_lightning_checkpoint(ROOT / ckpt)
    blend = fit_state_blend(bare, blend_wells(params, ROOT / "data/sim", ROOT / "data/split"))
    blended = replace(bare, blend=blend)
    out: dict = {"checkpoint": ckpt, "blend": blend.to_dict()}
    for name, data, n in SETS:
        (bw, bt), true = _fields(blended, data, n)
        (nw, nt), _ = _fields(bare, data, n)
        row: dict = {"n_wells": len(true[0])}
        for key, b, a, y in (("omega", bw, nw, true[0]), ("tau", bt, nt, true[1])):
            for part, sl in (
                ("", slice(None)),
                ("_surface", slice(0, 1)),
                ("_bit", slice(-1, None)),
            ):
                row[f"{key}_rel_l2{part}"] = {
                    "blended": round(_pooled(b, y, sl), 5),
                    "bare": round(_pooled(a, y, sl), 5),
                }
            per = [np.linalg.norm((p - y).reshape(len(y), -1), axis=1)
                   / np.linalg.norm(y.reshape(len(y), -1), axis=1) for p in (b, a)]  # fmt: skip
            d = paired_difference(per[0], per[1], n_boot=2000, seed=0)
            row[f"{key}_per_well_blended_minus_bare"] = [
                round(d.estimate, 5), round(d.low, 5), round(d.high, 5)
            ]  # fmt: skip
        out[name] = row
    return out


def main(argv: list[str]) -> None:
    ckpts = argv[0].split(",")
    name = f"_{argv[1]}" if len(argv) > 1 else ""
    runs = [score(c) for c in ckpts]
    mean: dict = {}
    for set_name, _, _ in SETS:
        keys = [f"{k}_rel_l2{p}" for k in ("omega", "tau") for p in ("", "_surface", "_bit")]
        mean[set_name] = {
            key: {
                side: round(float(np.mean([r[set_name][key][side] for r in runs])), 5)
                for side in ("blended", "bare")
            }
            for key in keys
        }
    out = {"seeds": runs, "mean_over_seeds": mean}
    print(json.dumps(out, indent=1))
    path = ROOT / f"experiments/results/state_blend_seeds{name}.json"
    path.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
