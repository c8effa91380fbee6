"""Where the pair's μ intervals under-cover: conditional coverage on the calibration wells.

    python experiments/interval_conditions.py [N_FOLDS]

The calibrate stage's method (split conformal per regime, `drillpinn.intervals`) is fitted on
all but one fold of the 1000 calibration wells and scored on the held-out fold, N_FOLDS (5)
times, so every calibration well is scored once by a calibration that did not see it. Coverage
at 90 % is then split by what the window looks like at the surface, each group with its
Wilson 95 % interval:

- whether the window starts from rest (`intervals.start_of`: |ω_TD| at its first sample
  below 0.1 of its median |ω_TD|, what `drillpinn estimate` can see; its agreement with the
  manifest's window_start_s = 0 is printed, on the clean windows and with white noise of
  0.1 × ω_TD's std added, seed 0), the paper protocol's kind of window;
- the window's mean surface speed (set point) in three bins;
- the length L in three bins.

Then the same with a second Mondrian key, from rest or not, beside the regime (the group
rule "regime/start", which this experiment led to and the calibrate stage now uses): each of
the four groups gets its own quantiles (pooled where a group has fewer than
`intervals.MIN_WELLS`).
The validation wells (200, data/sim's split) are scored with both rules fitted on all 1000
calibration wells. Nothing here reads a test well or a suite. Writes
experiments/results/interval_conditions.json.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RULES = ("regime", "regime/start")  # the rule before, the rule this experiment chose


def _predict(ds, ids, dual, cnn):
    """(pair μ, dual μ, the dual PINN's ω at top and bit on the label times, surface, L), as
    the calibrate stage computes them."""
    from drillpinn import intervals as iv
    from drillpinn.pipeline.calibrate import predict_pair

    surface = np.asarray(ds.surface[ids])
    length = ds.manifest["length_m"].to_numpy()[ids]
    mu, mu_cnn, omega = predict_pair(dual, cnn, surface, length, ds.wells(ids))
    return iv.combine([mu, mu_cnn]), mu, omega, surface, length


def _features(ds, ids, surface, length) -> dict[str, np.ndarray]:
    from drillpinn import intervals as iv

    rpm = surface[:, :, 0].mean(axis=1) * 60 / (2 * np.pi)
    return {
        "from_rest": iv.start_of(surface[:, :, 0]),
        "mean_rpm": np.digitize(rpm, [60.0, 100.0]).astype(str),
        "length": np.digitize(length, [3000.0, 4500.0]).astype(str),
        "_truth_from_rest": ds.manifest["window_start_s"].to_numpy()[ids] == 0,
    }


LABELS = {
    "mean_rpm": {"0": "< 60 rpm", "1": "60-100 rpm", "2": "> 100 rpm"},
    "length": {"0": "L < 3000 m", "1": "3000-4500 m", "2": "> 4500 m"},
}


def _agrees_noisy(surface: np.ndarray, truth: np.ndarray) -> int:
    """Wells whose start the rule still gets right with white noise of 0.1 × ω_TD's std (over
    these windows) on ω_TD, seed 0."""
    from drillpinn import intervals as iv

    speed = surface[:, :, 0]
    noisy = speed + 0.1 * speed.std() * np.random.default_rng(0).normal(size=speed.shape)
    return int((truth == (iv.start_of(noisy) == "from_rest")).sum())


def _coverage(bounds: np.ndarray, mu_true: np.ndarray) -> np.ndarray:
    return (bounds[..., 0] <= mu_true) & (mu_true <= bounds[..., 1])  # (well, 2)


def _table(inside: np.ndarray, width: np.ndarray, groups: dict[str, np.ndarray]) -> dict:
    from drillpinn import intervals as iv

    out = {}
    for name, values in groups.items():
        if name.startswith("_"):
            continue
        block = {}
        for v in sorted(set(values)):
            sel = values == v
            label = LABELS.get(name, {}).get(v, v)
            row = {"n": int(sel.sum())}
            for c, coef in enumerate(iv.COEFFICIENTS):
                k = int(inside[sel, c].sum())
                lo, hi = iv.wilson(k, int(sel.sum()))
                row[coef] = {
                    "covered": round(k / sel.sum(), 4),
                    "low": round(lo, 4),
                    "high": round(hi, 4),
                    "width": round(float(width[sel, c].mean()), 4),
                }
            block[label] = row
        out[name] = block
    return out


def _fit_interval(mu_fit, true_fit, keys_fit, mu_new, keys_new, rule):
    """The calibrate stage's method (`intervals.Calibration`) with the group `rule`."""
    from drillpinn import intervals as iv

    cal = iv.Calibration.fit(mu_fit, true_fit, keys_fit, "experiment", "calibration", rule)
    return cal.interval(mu_new, keys_new, 0.9)


def main(n_folds: int = 5) -> None:
    from drillpinn import intervals as iv
    from drillpinn.data.dataset import read_dataset
    from drillpinn.data.split import read_split
    from drillpinn.estimator import Estimator

    dual = Estimator.load(ROOT / "models" / "dual_pinn.estimator")
    cnn = Estimator.load(ROOT / "models" / "cnn.estimator")
    cal_ds = read_dataset(ROOT / "data" / "calibration")
    cal_ids = list(range(cal_ds.n_wells))
    pair, _, omega, surface, length = _predict(cal_ds, cal_ids, dual, cnn)
    mu_true = cal_ds.manifest[["mu_k", "mu_s"]].to_numpy()
    t_label = np.asarray(cal_ds.t_label)
    regimes = iv.groups_of(omega, t_label, surface[:, :, 0], "regime").names
    feats = _features(cal_ds, cal_ids, surface, length)
    agree = feats["_truth_from_rest"] == (feats["from_rest"] == "from_rest")
    print(f"from-rest rule agrees with window_start_s = 0 on {agree.sum()} of {len(agree)}")
    agree_noisy = _agrees_noisy(surface, feats["_truth_from_rest"])
    print(f"... with noise 0.1 x std: {agree_noisy} of {len(agree)}")
    rules = {rule: iv.groups_of(omega, t_label, surface[:, :, 0], rule).names for rule in RULES}
    rng = np.random.default_rng(0)
    fold = rng.permutation(len(cal_ids)) % n_folds
    result = {
        "n_calibration_wells": len(cal_ids),
        "n_folds": n_folds,
        "start_rule_agrees_calibration": {"clean": int(agree.sum()), "noise_0.1": agree_noisy},
        "cv": {},
        "val": {},
    }
    for rule, keys in rules.items():
        bounds = np.empty((len(cal_ids), 2, 2))
        for f in range(n_folds):
            fit, new = fold != f, fold == f
            bounds[new] = _fit_interval(
                pair[fit], mu_true[fit], keys[fit], pair[new], keys[new], rule
            )
        inside = _coverage(bounds, mu_true)
        width = (bounds[..., 1] - bounds[..., 0]) / mu_true
        groups = {"all": np.array(["all"] * len(cal_ids)), "regime": regimes, **feats}
        result["cv"][rule] = _table(inside, width, groups)

    dev = read_dataset(ROOT / "data" / "sim")
    split, _ = read_split(ROOT / "data" / "split")
    v_pair, _, v_omega, v_surface, v_length = _predict(dev, split.val, dual, cnn)
    v_true = dev.manifest[["mu_k", "mu_s"]].to_numpy()[split.val]
    v_t = np.asarray(dev.t_label)
    v_regimes = iv.groups_of(v_omega, v_t, v_surface[:, :, 0], "regime").names
    v_feats = _features(dev, split.val, v_surface, v_length)
    v_agree = v_feats["_truth_from_rest"] == (v_feats["from_rest"] == "from_rest")
    result["start_rule_agrees_val"] = {
        "clean": int(v_agree.sum()),
        "noise_0.1": _agrees_noisy(v_surface, v_feats["_truth_from_rest"]),
        "n": len(v_agree),
    }
    print(f"validation: the start rule agrees on {result['start_rule_agrees_val']}")
    v_rules = {rule: iv.groups_of(v_omega, v_t, v_surface[:, :, 0], rule).names for rule in RULES}
    for rule, keys in rules.items():
        bounds = _fit_interval(pair, mu_true, keys, v_pair, v_rules[rule], rule)
        inside = _coverage(bounds, v_true)
        width = (bounds[..., 1] - bounds[..., 0]) / v_true
        groups = {"all": np.array(["all"] * len(split.val)), "regime": v_regimes, **v_feats}
        result["val"][rule] = _table(inside, width, groups)

    for where in ("cv", "val"):
        print(f"\n== {where} ==")
        for rule, table in result[where].items():
            print(f"-- {rule}")
            for name, block in table.items():
                for label, row in block.items():
                    cells = "  ".join(
                        f"{c} {100 * row[c]['covered']:5.1f} [{100 * row[c]['low']:.0f}, "
                        f"{100 * row[c]['high']:.0f}] w {100 * row[c]['width']:.1f}"
                        for c in iv.COEFFICIENTS
                    )
                    print(f"   {name:10s} {label:14s} n={row['n']:4d}  {cells}")
    out = ROOT / "experiments" / "results" / "interval_conditions.json"
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:2]))
