"""Does `estimate --well`'s survey warning single out the wells it gets wrong? (issue 15 item 3)

    python experiments/shape_warnings.py [MODEL] [DATA ...]

For each well of each DATA set (default: data/suites/unseen_shapes, data/test and
data/suites/paper), the survey warnings `drillpinn estimate --well` would give for that well's
own survey and L with MODEL (default the shipped estimator): T₁ outside the training wells'
range, or a shape outside theirs (`plausibility.physics_survey_check`). Then the μk and μs
mean relative errors of the warned and the unwarned wells, each with its 95 % bootstrap
interval, their difference (each group resampled on its own, 2000 times), and which shape
numbers fired. Prints a markdown table and writes experiments/results/shape_warnings.json.
Reads evaluation sets: a report of the shipped model, nothing is chosen on it.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_MODEL = ROOT / "src/drillpinn/shipped/dual_pinn.estimator"
DEFAULT_DATA = ("data/suites/unseen_shapes", "data/test", "data/suites/paper")


def one_set(estimator, data: str) -> dict:
    import torch

    from drillpinn.data.dataset import read_dataset
    from drillpinn.evaluation.uncertainty import bootstrap_mean
    from drillpinn.plausibility import survey_check

    torch.set_num_threads(1)
    ds = read_dataset(ROOT / data)
    ids = list(range(ds.n_wells))
    wells = ds.wells(ids)
    man = ds.manifest
    length = man["length_m"].to_numpy(dtype=float)
    mu_true = man[["mu_k", "mu_s"]].to_numpy(dtype=float)
    mu = estimator.mu(np.asarray(ds.surface, dtype=float), length, wells)
    rel = np.abs(mu - mu_true) / mu_true
    fired: Counter[str] = Counter()
    warned = np.zeros(len(ids), dtype=bool)
    for i, (well, n) in enumerate(zip(wells, length, strict=True)):
        _, notes = survey_check(well, estimator.envelope, float(n), estimator.physics_inputs)
        warned[i] = bool(notes)
        for note in notes:
            if "friction torque per unit" in note:
                fired["unit torque T₁"] += 1
            for phrase in ("largest inclination", "kick-off depth", "sharpest build or drop"):
                if phrase in note:
                    fired[phrase] += 1
    out: dict = {"n_wells": len(ids), "n_warned": int(warned.sum()), "fired": dict(fired)}
    for label, mask in (("warned", warned), ("unwarned", ~warned)):
        block: dict = {"n": int(mask.sum())}
        for c, key in enumerate(("mu_k_rel_err", "mu_s_rel_err")):
            if mask.sum() >= 2:
                iv = bootstrap_mean(rel[mask, c], n_boot=2000, seed=0)
                block[key] = [round(iv.estimate, 5), round(iv.low, 5), round(iv.high, 5)]
            elif mask.sum() == 1:
                block[key] = [round(float(rel[mask, c][0]), 5), None, None]
        out[label] = block
    if 2 <= warned.sum() <= len(ids) - 2:  # warned − unwarned, resampling each group
        rng = np.random.default_rng(0)
        a, b = rel[warned], rel[~warned]
        boot = np.array(
            [
                a[rng.integers(0, len(a), len(a))].mean(0)
                - b[rng.integers(0, len(b), len(b))].mean(0)
                for _ in range(2000)
            ]
        )
        for c, key in enumerate(("mu_k_rel_err", "mu_s_rel_err")):
            low, high = np.percentile(boot[:, c], [2.5, 97.5])
            diff = float(a[:, c].mean() - b[:, c].mean())
            out.setdefault("warned_minus_unwarned", {})[key] = [
                round(diff, 5),
                round(float(low), 5),
                round(float(high), 5),
            ]
    return out


def _cell(block: dict, key: str) -> str:
    if key not in block:
        return "–"
    mean, low, high = block[key]
    return f"{100 * mean:.2f} %" + ("" if low is None else f" [{100 * low:.2f}, {100 * high:.2f}]")


def _diff(result: dict, key: str) -> str:
    if "warned_minus_unwarned" not in result:
        return "–"
    mean, low, high = result["warned_minus_unwarned"][key]
    return f"{100 * mean:+.2f} pp [{100 * low:+.2f}, {100 * high:+.2f}]"


def main(argv: list[str]) -> None:
    from drillpinn.estimator import Estimator

    model = Path(argv[0]) if argv else DEFAULT_MODEL
    sets = argv[1:] or list(DEFAULT_DATA)
    estimator = Estimator.load(model)
    results = {"model": str(model.relative_to(ROOT) if model.is_absolute() else model)}
    print("| set | warned / n | warned μk / μs | unwarned μk / μs | warned − unwarned | fired |")
    print("|---|---|---|---|---|---|")
    for data in sets:
        r = one_set(estimator, data)
        results[data] = r
        fired = ", ".join(f"{k} {v}" for k, v in sorted(r["fired"].items())) or "–"
        print(
            f"| {data} | {r['n_warned']} / {r['n_wells']} | "
            f"{_cell(r['warned'], 'mu_k_rel_err')} / {_cell(r['warned'], 'mu_s_rel_err')} | "
            f"{_cell(r['unwarned'], 'mu_k_rel_err')} / {_cell(r['unwarned'], 'mu_s_rel_err')} | "
            f"{_diff(r, 'mu_k_rel_err')} / {_diff(r, 'mu_s_rel_err')} | {fired} |"
        )
    out = ROOT / "experiments/results/shape_warnings.json"
    out.write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
