"""Does the product's interval coverage hold for another training seed? Claims only.

    python experiments/interval_seeds.py

The calibrate stage's method (`drillpinn.pipeline.calibrate.predict_pair`, the groups of
`intervals.RULE`, the pair's calibration beside the dual PINN's own) fitted on all 1000
calibration wells for two training seeds: 42, the pipeline's models/{dual_pinn,cnn}.estimator,
and 43, the same configs retrained (the dual PINN run experiments/runs/sw_omega_full_s43 read
with `train.inference_smoothing` as the train stage exports it, the CNN
experiments/runs/lc_cnn_800_s43). Each is scored, as the evaluate stage scores it
(`evaluation.coverage.coverage_block`), on the validation wells, the 200 test wells and the
paper suite, at every calibrated level. Seed 42 reproduces the evaluate stage's figures
(a check). Nothing is chosen here: the method was fixed on validation before (docs/intervals.md).
Written to experiments/results/interval_seeds.json.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "experiments" / "runs"


def _models(seed: int):
    from drillpinn.config import load_params
    from drillpinn.estimator import Estimator

    if seed == 42:
        return (
            Estimator.load(ROOT / "models" / "dual_pinn.estimator"),
            Estimator.load(ROOT / "models" / "cnn.estimator"),
        )
    smoothing = load_params(ROOT / "params.yaml").train.inference_smoothing
    dual = Estimator.from_lightning_checkpoint(
        RUNS / f"sw_omega_full_s{seed}" / "models" / "dual_pinn.ckpt", smoothing
    )
    cnn = Estimator.from_lightning_checkpoint(RUNS / f"lc_cnn_800_s{seed}" / "models" / "cnn.ckpt")
    return dual, cnn


def _run(dual, cnn, ds, ids):
    """(pair μ, dual μ, the dual PINN's ω at top and bit, the windows' ω_TD, true μ)."""
    from drillpinn import intervals as iv
    from drillpinn.pipeline.calibrate import predict_pair

    surface = np.asarray(ds.surface[ids])
    length = ds.manifest["length_m"].to_numpy()[ids]
    mu, mu_cnn, omega = predict_pair(dual, cnn, surface, length, ds.wells(ids))
    true = ds.manifest[["mu_k", "mu_s"]].to_numpy()[ids]
    return iv.combine([mu, mu_cnn]), mu, omega, surface[:, :, 0], true


def main() -> None:
    import torch

    from drillpinn import intervals as iv
    from drillpinn.data.dataset import read_dataset
    from drillpinn.data.split import read_split
    from drillpinn.evaluation.coverage import coverage_block

    torch.set_num_threads(1)
    cal_ds = read_dataset(ROOT / "data" / "calibration")
    dev = read_dataset(ROOT / "data" / "sim")
    split, _ = read_split(ROOT / "data" / "split")
    test = read_dataset(ROOT / "data" / "test")
    paper = read_dataset(ROOT / "data" / "suites" / "paper")
    where = {
        "val": (dev, split.val),
        "test": (test, list(range(test.n_wells))),
        "paper": (paper, list(range(paper.n_wells))),
    }
    out: dict = {}
    for seed in (42, 43):
        dual, cnn = _models(seed)
        pair, mu, omega, speed, true = _run(dual, cnn, cal_ds, list(range(cal_ds.n_wells)))
        groups = iv.groups_of(omega, np.asarray(cal_ds.t_label), speed, iv.RULE).names
        cal = iv.Calibration.fit(mu, true, groups, "experiment", "calibration", iv.RULE)
        cal = cal.with_pair(pair, true, groups, iv.COMPANION, "experiment")
        out[seed] = {"n_wells": cal.n_wells}
        for name, (ds, ids) in where.items():
            p, m, w, s, t = _run(dual, cnn, ds, ids)
            t_label = np.asarray(ds.t_label)
            out[seed][name] = {
                source: coverage_block(cal.for_mu(source), mu_hat, w, t_label, t, s)
                for source, mu_hat in ((iv.PAIR, p), ("dual_pinn", m))
            }
            for source in (iv.PAIR, "dual_pinn"):
                at = out[seed][name][source]["levels"]["0.9"]
                cells = "  ".join(
                    f"{c} {100 * at[c]['covered']:5.1f} % [{100 * at[c]['low']:.1f}, "
                    f"{100 * at[c]['high']:.1f}] w {100 * at[c]['mean_width_rel']:.1f} %"
                    for c in iv.COEFFICIENTS
                )
                print(f"seed {seed}  {name:6s} {source:9s} n={at['mu_k']['n']:3d}  {cells}")
    path = ROOT / "experiments" / "results" / "interval_seeds.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
