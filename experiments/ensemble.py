"""Issue 16 item 3, a deep ensemble for μ: is it worth building? Validation wells only.

    python experiments/ensemble.py [N_SPLITS]
    python experiments/ensemble.py seeds DATA [N_WELLS]
    python experiments/ensemble.py intervals

Members: the pipeline's dual PINN and CNN (models/*.estimator, train.seed 42) and the CNN
retrained with seeds 43–45 (`python experiments/learning_curve.py run cnn 800 5000 SEED`: the
default CNN's 5000 optimiser steps on all 800 training wells, runs
experiments/runs/lc_cnn_800_s<SEED>/). Every member is scored on all 200 validation wells of
data/sim, each well on its own survey; an ensemble's μ is the geometric mean of its members'
(the mean of log μ̂: the errors are relative, and the conformal score is a log ratio).

Prints the correlation of the dual PINN's and the CNN's signed log errors per coefficient,
and per estimator the mean relative μk, μs error with its 95 % bootstrap interval (2000
resamples, seed 0), and for the ensembles the paired difference per well against the dual
PINN and against the CNN. Then the intervals: the validation wells split N_SPLITS (200) times
at random into a calibration half and a scored half (seed 0, as experiments/interval_scores.py
does), split conformal at 90 % on |log(μ/μ̂)| of the five-member ensemble (a) as the calibrate
stage scores it and (b) divided by the members' spread (the standard deviation of their log μ̂;
a normalised score, Lei et al. 2018 section 5.2), with the coverage and the mean relative
width of each. Written to experiments/results/ensemble_val.json.

`seeds` scores the pair (dual PINN + CNN) against its members for two training seeds, 42 (the
pipeline's models) and 43 (the dual PINN run sw_omega_full_s43, the pipeline's config with
train.seed 43; the CNN lc_cnn_800_s43), on the first N_WELLS (200) wells of DATA (data/test or
data/suites/paper: the claims, after the choice was made on validation), with the mean over the
seeds; written to experiments/results/ensemble_seeds_<DATA name>.json.

`intervals` fits the calibrate stage's intervals (per-regime split conformal, the regime from
the dual PINN's own bit) on every calibration well (data/calibration) for the pair's μ and for
the dual PINN's alone, and scores both on the 200 validation wells at every calibrated level:
coverage with its Wilson interval and mean relative width
(experiments/results/ensemble_intervals_val.json). Not part of the pipeline.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CNN_SEEDS = (43, 44, 45)
LEVEL = 0.9


def _files() -> dict[str, Path]:
    files = {"dual_pinn": ROOT / "models/dual_pinn.estimator", "cnn": ROOT / "models/cnn.estimator"}
    for s in CNN_SEEDS:
        files[f"cnn_s{s}"] = ROOT / f"experiments/runs/lc_cnn_800_s{s}/models/cnn.ckpt"
    return files


def _members(files: dict[str, Path], data: str = "data/sim", n: int = 0) -> dict[str, np.ndarray]:
    """{member: (well, 2) μ̂} and "true": on the validation wells of data/sim, or on the first
    n wells of another dataset (data/test, a suite)."""
    import torch

    from drillpinn.data.dataset import read_dataset
    from drillpinn.data.split import read_split
    from drillpinn.estimator import Estimator

    torch.set_num_threads(1)
    ds = read_dataset(ROOT / data)
    if Path(data).name == "sim":
        split, _ = read_split(ROOT / "data/split")
        ids = list(split.val)
    else:
        ids = list(range(min(n, ds.n_wells)))
    surface = np.asarray(ds.surface[ids])
    length = ds.manifest["length_m"].to_numpy()[ids]
    wells = ds.wells(ids)
    out = {"true": ds.manifest[["mu_k", "mu_s"]].to_numpy()[ids]}
    for name, path in files.items():
        est = (
            Estimator.load(path)
            if path.suffix == ".estimator"
            else Estimator.from_lightning_checkpoint(path)
        )
        out[name] = est.mu(surface, length, wells)
    return out


def _geomean(preds: list[np.ndarray]) -> np.ndarray:
    return np.exp(np.mean([np.log(p) for p in preds], axis=0))


def _interval(values: np.ndarray) -> list[float]:
    from drillpinn.evaluation.uncertainty import bootstrap_mean

    iv = bootstrap_mean(values, n_boot=2000, seed=0)
    return [round(iv.estimate, 5), round(iv.low, 5), round(iv.high, 5)]


def _paired(a: np.ndarray, b: np.ndarray) -> list[float]:
    from drillpinn.evaluation.uncertainty import paired_difference

    d = paired_difference(a, b, n_boot=2000, seed=0)
    return [round(d.estimate, 5), round(d.low, 5), round(d.high, 5)]


def _conformal(score_cal: np.ndarray, n: int) -> float:
    """The split-conformal quantile of absolute scores at LEVEL (rank ⌈(n + 1) LEVEL⌉)."""
    k = int(np.ceil((n + 1) * LEVEL))
    return float(np.sort(score_cal)[min(k, n) - 1])


def intervals(mu: np.ndarray, members: list[np.ndarray], n_splits: int) -> dict:
    logs = np.log(np.stack(members))  # (member, well, 2)
    centre = logs.mean(0)
    spread = logs.std(0, ddof=1)
    r = np.abs(np.log(mu) - centre)  # (well, 2)
    rng = np.random.default_rng(0)
    n = len(mu)
    out: dict = {}
    for name, score, scale in (
        ("log_ratio", r, np.ones_like(r)),
        ("spread_normalised", r / spread, spread),
    ):
        cover, width = [], []
        for _ in range(n_splits):
            perm = rng.permutation(n)
            cal, test = perm[: n // 2], perm[n // 2 :]
            q = np.array([_conformal(score[cal, c], len(cal)) for c in range(2)])
            half = q * scale[test]  # in log μ
            cover.append((r[test] <= half).mean(0))
            width.append(
                (np.exp(centre[test] + half) - np.exp(centre[test] - half))
                .__truediv__(mu[test])
                .mean(0)
            )
        cover_a, width_a = np.array(cover), np.array(width)
        out[name] = {
            c: {
                "coverage": round(float(cover_a[:, j].mean()), 4),
                "coverage_sd_over_splits": round(float(cover_a[:, j].std()), 4),
                "mean_width_rel": round(float(width_a[:, j].mean()), 4),
            }
            for j, c in enumerate(("mu_k", "mu_s"))
        }
    return out


SEED_PAIRS = {  # training seed -> (dual PINN, CNN) of that seed
    42: ("models/dual_pinn.estimator", "models/cnn.estimator"),
    43: (
        "experiments/runs/sw_omega_full_s43/models/dual_pinn.ckpt",
        "experiments/runs/lc_cnn_800_s43/models/cnn.ckpt",
    ),
}


def seeds(data: str, n: int) -> None:
    """The pair against its members for two training seeds, on the first n wells of `data`
    (the claims: data/test, data/suites/paper; the choice was made on validation)."""
    result: dict = {"data": data, "seeds": {}}
    per_seed = []
    for seed, (dual, cnn) in SEED_PAIRS.items():
        p = _members({"dual_pinn": ROOT / dual, "cnn": ROOT / cnn}, data, n)
        mu = p.pop("true")
        rel = {k: np.abs(v - mu) / mu for k, v in p.items()}
        rel["pinn_cnn"] = np.abs(_geomean([p["dual_pinn"], p["cnn"]]) - mu) / mu
        per_seed.append(rel)
        block: dict = {"n_wells": len(mu)}
        for name, e in rel.items():
            block[name] = {c: _interval(e[:, j]) for j, c in enumerate(("mu_k", "mu_s"))}
        for ref in ("dual_pinn", "cnn"):
            block[f"pinn_cnn_minus_{ref}"] = {
                c: _paired(rel["pinn_cnn"][:, j], rel[ref][:, j])
                for j, c in enumerate(("mu_k", "mu_s"))
            }
        result["seeds"][str(seed)] = block
    result["mean_over_seeds"] = {
        name: {
            c: round(float(np.mean([r[name][:, j].mean() for r in per_seed])), 5)
            for j, c in enumerate(("mu_k", "mu_s"))
        }
        for name in ("dual_pinn", "cnn", "pinn_cnn")
    }
    out = ROOT / f"experiments/results/ensemble_seeds_{Path(data).name}.json"
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


def _fields(est, ds, ids) -> tuple[np.ndarray, np.ndarray]:
    """The dual PINN's (μ (well, 2), ω at the top drive and the bit (well, time, 2)) on ids, as
    the calibrate stage reads them (16 wells at a time)."""
    surface, length = np.asarray(ds.surface[ids]), ds.manifest["length_m"].to_numpy()[ids]
    wells = ds.wells(ids)
    parts = [
        est.field(surface[i : i + 16], length[i : i + 16], None, 2, wells[i : i + 16])
        for i in range(0, len(ids), 16)
    ]
    return np.concatenate([p.mu for p in parts]), np.concatenate([p.omega for p in parts])


def pair_intervals() -> None:
    """The calibrate stage's method (per-regime split conformal on log(μ/μ̂), the regime from
    the dual PINN's own bit) fitted on every calibration well for the pair's μ and for the dual
    PINN's alone; coverage and width at each level on the 200 validation wells."""
    import torch

    from drillpinn import intervals as iv
    from drillpinn.data.dataset import read_dataset
    from drillpinn.data.split import read_split
    from drillpinn.estimator import Estimator

    torch.set_num_threads(1)
    dual = Estimator.load(ROOT / "models/dual_pinn.estimator")
    cnn = Estimator.load(ROOT / "models/cnn.estimator")
    sets = {}
    for name, data in (("calibration", "data/calibration"), ("val", "data/sim")):
        ds = read_dataset(ROOT / data)
        if name == "val":
            split, _ = read_split(ROOT / "data/split")
            ids = list(split.val)
        else:
            ids = list(range(ds.n_wells))
        mu_d, omega = _fields(dual, ds, ids)
        surface, length = np.asarray(ds.surface[ids]), ds.manifest["length_m"].to_numpy()[ids]
        mu_c = cnn.mu(surface, length, ds.wells(ids))
        regimes, _ = iv.regimes_of(omega, np.asarray(ds.t_label))
        sets[name] = {
            "dual_pinn": mu_d,
            "pinn_cnn": _geomean([mu_d, mu_c]),
            "regimes": regimes,
            "true": ds.manifest[["mu_k", "mu_s"]].to_numpy()[ids],
        }
    result: dict = {"calibration_wells": len(sets["calibration"]["true"]), "val_wells": 200}
    for name in ("dual_pinn", "pinn_cnn"):
        c = sets["calibration"]
        cal = iv.Calibration.fit(c[name], c["true"], c["regimes"], "experiment", "calibration")
        v = sets["val"]
        block = {}
        for level in iv.LEVELS:
            bounds = cal.interval(v[name], v["regimes"], level)
            cover = iv.coverage(bounds, v["true"], level)
            block[f"{level:g}"] = {
                k: {
                    "covered": round(c_.covered, 4),
                    "wilson": [round(c_.low, 4), round(c_.high, 4)],
                    "mean_width_rel": round(c_.mean_width_rel, 4),
                }
                for k, c_ in cover.items()
            }
        result[name] = block
    out = ROOT / "experiments/results/ensemble_intervals_val.json"
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


def main(argv: list[str]) -> None:
    if argv and argv[0] == "intervals":
        pair_intervals()
        return
    if argv and argv[0] == "seeds":
        seeds(argv[1], int(argv[2]) if len(argv) > 2 else 200)
        return
    n_splits = int(argv[0]) if argv else 200
    p = _members(_files())
    mu = p.pop("true")
    cnns = ["cnn", *[f"cnn_s{s}" for s in CNN_SEEDS]]
    candidates = {name: p[name] for name in p}
    candidates["ensemble dual_pinn + cnn"] = _geomean([p["dual_pinn"], p["cnn"]])
    candidates["ensemble 4 cnns"] = _geomean([p[c] for c in cnns])
    candidates["ensemble dual_pinn + 4 cnns"] = _geomean([p["dual_pinn"], *[p[c] for c in cnns]])
    rel = {k: np.abs(v - mu) / mu for k, v in candidates.items()}
    result: dict = {"n_wells": len(mu), "members": list(p), "estimators": {}}
    # how alike the two architectures' errors are: correlation of the signed log errors
    result["corr_log_errors_dual_pinn_cnn"] = {
        c: round(
            float(
                np.corrcoef(
                    np.log(p["dual_pinn"][:, j] / mu[:, j]), np.log(p["cnn"][:, j] / mu[:, j])
                )[0, 1]
            ),
            3,
        )
        for j, c in enumerate(("mu_k", "mu_s"))
    }
    for name, e in rel.items():
        row = {c: _interval(e[:, j]) for j, c in enumerate(("mu_k_rel_err", "mu_s_rel_err"))}
        if name.startswith("ensemble"):
            for ref in ("dual_pinn", "cnn"):
                row[f"minus_{ref}"] = {
                    c: _paired(e[:, j], rel[ref][:, j])
                    for j, c in enumerate(("mu_k_rel_err", "mu_s_rel_err"))
                }
        result["estimators"][name] = row
    five = [p["dual_pinn"], *[p[c] for c in cnns]]
    result["intervals_90_dual_pinn_plus_4_cnns"] = {
        "n_splits": n_splits,
        **intervals(mu, five, n_splits),
    }
    out = ROOT / "experiments/results/ensemble_val.json"
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main(sys.argv[1:])
