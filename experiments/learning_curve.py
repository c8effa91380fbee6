"""Learning curve (issue 16 item 1): μ error against the number of training wells, at a fixed
optimiser-step budget, scored on all 200 validation wells of data/sim.

    python experiments/learning_curve.py run cnn|dual_pinn N[,N...] [STEPS] [SEED]
    python experiments/learning_curve.py rescore KIND N [STEPS] [SEED]
    python experiments/learning_curve.py default KIND
    python experiments/learning_curve.py report
    python experiments/learning_curve.py paired RUN_A RUN_B    (run directory names)
    python experiments/learning_curve.py simulate_extra  (training wells beyond data/sim's 800)
    python experiments/learning_curve.py extend
    python experiments/learning_curve.py run_extended KIND N[,N...] [STEPS]

`simulate_extra` simulates 800 more wells of the default scenario with seed 7777; `extend`
merges them after data/sim's into experiments/runs/lc_data (split: data/split's 800 training
wells then the new ones, its validation wells and normaliser).

`run` trains the estimator on the first N training wells of data/split (nested subsets: each
larger set contains the smaller) for STEPS optimiser steps (default 5000, the default
pipeline's 100 epochs × 50 batches of 16 at N = 800), i.e. ceil(STEPS / batches per epoch)
epochs, with the default `train` params; the split's normaliser (fitted on all 800 training
wells) is kept so that the points differ in their wells only. Validation during training sees
one batch (it selects nothing: the final model is the last epoch). The model is then scored on
all 200 validation wells, each on its own survey: mean relative μ error with its 95 % bootstrap
interval over wells. Results: experiments/runs/lc_<kind>_<N>/result.json.

`report` writes reports/learning_curve/: table.csv, learning_curve.md and learning_curve.png,
with a power-law fit err = a·N^(−b) per coefficient and estimator (least squares in log-log
over the points) and what it predicts at 2× and 4× the largest N. Nothing here reads the test
wells.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "experiments" / "runs"
OUT = ROOT / "reports" / "learning_curve"
DEFAULT_STEPS = 5000
EXTRA_SEED, EXTRA_WELLS = 7777, 800
EXTRA_NOTE = f"`run_extended`: data/sim + {EXTRA_WELLS} wells of seed {EXTRA_SEED}"
EXTRA_SIM = RUNS / "lc_extra_sim"  # more training wells: `extend` simulates them with
EXTRA_DATA = RUNS / "lc_data"  # another seed and merges them after data/sim's wells ...
EXTRA_SPLIT = RUNS / "lc_split"  # ... with data/split's validation wells and normaliser


def run_name(kind: str, n_wells: int, steps: int = DEFAULT_STEPS, seed: int | None = None) -> str:
    """The run directory under RUNS: lc_<kind>_<N>[_s<seed>][_st<steps>]."""
    return (
        f"lc_{kind}_{n_wells}"
        + (f"_s{seed}" if seed is not None else "")
        + (f"_st{steps}" if steps != DEFAULT_STEPS else "")
    )


def simulate_extra() -> dict:
    """EXTRA_WELLS wells of the default `simulate` section with seed EXTRA_SEED into EXTRA_SIM."""
    from drillpinn.config import load_params
    from drillpinn.pipeline.simulate import run_simulate

    sim = load_params(ROOT / "params.yaml").simulate
    cfg = sim.model_copy(update={"seed": EXTRA_SEED, "n_wells": EXTRA_WELLS})
    return run_simulate(cfg, EXTRA_SIM)


def extend() -> dict:
    """Merge data/sim with EXTRA_SIM (`simulate_extra`) into
    EXTRA_DATA; EXTRA_SPLIT: training ids = data/split's, then every extra well; validation
    ids and the normaliser = data/split's. The first 800 training wells are those of `run`."""
    # by simulate_extra
    import dataclasses

    import pandas as pd

    from drillpinn.data.dataset import read_dataset, write_dataset
    from drillpinn.data.split import SplitIndices, read_split, write_split

    a, b = read_dataset(ROOT / "data/sim", mmap=False), read_dataset(EXTRA_SIM, mmap=False)
    manifest_b = b.manifest.copy()
    manifest_b["survey"] = manifest_b["survey"] + len(a.surveys)
    if "well_id" in manifest_b:
        manifest_b["well_id"] = manifest_b["well_id"] + len(a.manifest)
    merged = dataclasses.replace(
        a,
        manifest=pd.concat([a.manifest, manifest_b], ignore_index=True),
        surface=np.concatenate([a.surface, b.surface]),
        tau_m_full=np.concatenate([a.tau_m_full, b.tau_m_full]),
        x_label=np.concatenate([a.x_label, b.x_label]),
        omega=np.concatenate([a.omega, b.omega]),
        tau=np.concatenate([a.tau, b.tau]),
        surveys=a.surveys + b.surveys,
        meta={**a.meta, "merged_with": b.meta.get("config")},
    )
    EXTRA_DATA.mkdir(parents=True, exist_ok=True)
    write_dataset(merged, EXTRA_DATA)
    split, norm = read_split(ROOT / "data/split")
    extra = list(range(len(a.manifest), len(a.manifest) + len(b.manifest)))
    EXTRA_SPLIT.mkdir(parents=True, exist_ok=True)
    write_split(
        EXTRA_SPLIT, SplitIndices(list(split.train) + extra, list(split.val), split.seed), norm
    )
    return {"n_wells": len(merged.manifest), "n_train": len(split.train) + len(extra)}


def run(
    kind: str,
    n_wells: int,
    steps: int = DEFAULT_STEPS,
    seed: int | None = None,
    data: Path = ROOT / "data/sim",
    split_dir: Path = ROOT / "data/split",
    note: str | None = None,
) -> dict:
    import torch

    from drillpinn import tracking
    from drillpinn.config import load_params
    from drillpinn.training.fit import FitBudget, fit

    torch.set_num_threads(1)
    name = run_name(kind, n_wells, steps, seed)
    out = RUNS / name
    out.mkdir(parents=True, exist_ok=True)
    params = load_params(ROOT / "params.yaml")
    cfg = params.train if seed is None else params.train.model_copy(update={"seed": seed})
    batches = math.ceil(n_wells / cfg.batch_size)
    epochs = math.ceil(steps / batches)
    uri = f"sqlite:///{out / 'mlflow.db'}"
    tracking.configure(uri, out)
    t0 = time.time()
    with tracking.tracked_run(f"learning_curve/{name}"):
        fit(
            cfg,
            params.simulate,
            data,
            split_dir,
            out / "models",
            uri,
            resume=False,
            progress=False,
            budget=FitBudget(max_epochs=epochs, max_wells=n_wells, limit_val_batches=1),
            estimators=(kind,),
        )
    steps = epochs * batches
    return rescore(out, kind, n_wells, steps, epochs, cfg.seed, time.time() - t0, note)


def rescore(
    out: Path,
    kind: str,
    n_wells: int,
    steps: int,
    epochs: int,
    seed: int,
    seconds: float | None = None,
    note: str | None = None,
) -> dict:
    """Score the final checkpoint of the run in `out` and write its result.json (`note`, if
    any, is the report's source column)."""
    result = {
        "kind": kind,
        "n_wells": n_wells,
        "steps": steps,
        "epochs": epochs,
        "seed": seed,
        "minutes": None if seconds is None else seconds / 60,
        **score(out / "models" / f"{kind}.ckpt"),
        **({"note": note} if note else {}),
    }
    (out / "result.json").write_text(json.dumps(result, indent=1))
    return result


def relative_errors(path: Path) -> np.ndarray:
    """(200, 2) relative μk, μs errors on the validation wells of the final checkpoint at
    `path`, exported as the train stage exports it (`Estimator.from_lightning_checkpoint`),
    each well read on its own survey."""
    from drillpinn.data.dataset import read_dataset
    from drillpinn.data.split import read_split
    from drillpinn.estimator import Estimator

    est = Estimator.from_lightning_checkpoint(path)
    ds = read_dataset(ROOT / "data/sim")
    split, _ = read_split(ROOT / "data/split")
    ids = [int(i) for i in split.val]
    surface, length = np.asarray(ds.surface[ids]), ds.manifest["length_m"].to_numpy()[ids]
    mu = ds.manifest[["mu_k", "mu_s"]].to_numpy()[ids]
    return np.abs(est.mu(surface, length, ds.wells(ids)) - mu) / mu


def score(path: Path) -> dict:
    """Mean relative μ errors of the checkpoint at `path` on the 200 validation wells."""
    from drillpinn.evaluation.uncertainty import bootstrap_mean

    rel = relative_errors(path)
    out: dict = {"n_val": len(rel)}
    for c, key in enumerate(("mu_k_rel_err", "mu_s_rel_err")):  # [mean, 95 % low, high]
        iv = bootstrap_mean(rel[:, c], n_boot=2000, seed=0)
        out[key] = [iv.estimate, iv.low, iv.high]
    return out


def paired(a: str, b: str) -> dict:
    """Per-well paired difference a − b of the μ errors of two runs (directory names under
    RUNS, same validation wells), with its 95 % bootstrap interval."""
    from drillpinn.evaluation.uncertainty import paired_difference

    errors = [relative_errors(next((RUNS / r / "models").glob("*.ckpt"))) for r in (a, b)]
    out: dict = {"a": a, "b": b, "n_val": len(errors[0])}
    for c, key in enumerate(("mu_k_rel_err", "mu_s_rel_err")):
        d = paired_difference(errors[0][:, c], errors[1][:, c], n_boot=2000, seed=0)
        out[key] = {"a_minus_b": [d.estimate, d.low, d.high], "significant": d.is_significant}
    return out


def _power_law(n: np.ndarray, err: np.ndarray) -> tuple[float, float]:
    """(a, b) of err = a·n^(−b), least squares in log-log."""
    slope, intercept = np.polyfit(np.log(n), np.log(err), 1)
    return float(math.exp(intercept)), float(-slope)


def report() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    rows = [json.loads(p.read_text()) for p in sorted(RUNS.glob("lc_*/result.json"))]
    if not rows:
        raise SystemExit("no learning-curve runs in experiments/runs/lc_*; run `run` first")
    table = pd.DataFrame(
        [
            {
                "estimator": r["kind"],
                "n_train_wells": r["n_wells"],
                "seed": r["seed"],
                "steps": r["steps"],
                "epochs": r["epochs"],
                "minutes": None if r["minutes"] is None else round(r["minutes"], 1),
                "source": r.get("note", "`run`"),
                **{
                    f"{key}_{part}": r[key][i]
                    for key in ("mu_k_rel_err", "mu_s_rel_err")
                    for i, part in enumerate(("mean", "low", "high"))
                },
            }
            for r in rows
        ]
    ).sort_values(["estimator", "n_train_wells", "seed"])
    OUT.mkdir(parents=True, exist_ok=True)
    table.to_csv(OUT / "table.csv", index=False)
    lines = [
        "# Learning curve (issue 16 item 1)",
        "",
        "Written by `python experiments/learning_curve.py report` from the runs of "
        "`python experiments/learning_curve.py run KIND N STEPS`: the default `train` params on "
        "the first N training wells of data/split (nested), a fixed optimiser-step budget, scored "
        "on all 200 validation wells (drawn surveys, field scenario); mean relative error with "
        "its 95 % bootstrap interval over wells; the plot and the fit average the seeds of a "
        "point. No test well is read.",
        "",
        "| estimator | N train wells | seed | steps (epochs) | μk | μs | minutes | source |",
        "|---|---:|---:|---|---|---|---:|---|",
    ]
    for r in table.itertuples():
        lines.append(
            f"| {r.estimator} | {r.n_train_wells} | {r.seed} | {r.steps} ({r.epochs}) | "
            f"{100 * r.mu_k_rel_err_mean:.2f} % [{100 * r.mu_k_rel_err_low:.2f}, "
            f"{100 * r.mu_k_rel_err_high:.2f}] | {100 * r.mu_s_rel_err_mean:.2f} % "
            f"[{100 * r.mu_s_rel_err_low:.2f}, {100 * r.mu_s_rel_err_high:.2f}] | "
            f"{'–' if pd.isna(r.minutes) else r.minutes} | {r.source} |"
        )
    lines += ["", "## Power-law fit err = a·N^(−b) (least squares in log-log)", ""]
    lines += [
        "| estimator | coefficient | b | predicted at 2× / 4× the largest N |",
        "|---|---|---:|---|",
    ]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharex=True)
    table["budget"] = (table["steps"] / 1000).round().astype(int) * 1000
    for (name, budget), group in table.groupby(["estimator", "budget"]):
        kind = f"{name}, {budget} steps"
        mean = group.groupby("n_train_wells").mean(numeric_only=True)
        n = mean.index.to_numpy(dtype=float)
        for ax, key, label in zip(
            axes, ("mu_k_rel_err", "mu_s_rel_err"), ("μk", "μs"), strict=True
        ):
            m = mean[f"{key}_mean"].to_numpy()
            lo, hi = mean[f"{key}_low"].to_numpy(), mean[f"{key}_high"].to_numpy()
            ax.errorbar(
                n, 100 * m, yerr=[100 * (m - lo), 100 * (hi - m)], marker="o", capsize=3, label=kind
            )
            if len(n) >= 2:
                a, b = _power_law(n, m)
                grid = np.geomspace(n.min(), 4 * n.max(), 50)
                ax.plot(grid, 100 * a * grid ** (-b), "--", alpha=0.6)
                pred = [100 * a * (k * n.max()) ** (-b) for k in (2, 4)]
                lines.append(f"| {kind} | {label} | {b:.2f} | {pred[0]:.2f} % / {pred[1]:.2f} % |")
            ax.set_title(f"{label} mean relative error (validation, n = 200)")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("training wells (fixed step budget)")
        ax.set_ylabel("%")
        ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "learning_curve.png", dpi=120)
    lines += ["", "![learning curve](learning_curve.png)", ""]
    (OUT / "learning_curve.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    what, rest = sys.argv[1], sys.argv[2:]
    if what == "run":
        steps = int(rest[2]) if len(rest) > 2 else DEFAULT_STEPS
        seed = int(rest[3]) if len(rest) > 3 else None
        for n in (int(v) for v in rest[1].split(",")):
            print(json.dumps(run(rest[0], n, steps, seed)), flush=True)
    elif what == "simulate_extra":
        print(json.dumps(simulate_extra()))
    elif what == "extend":  # after simulate_extra
        print(json.dumps(extend()))
    elif what == "run_extended":  # run_extended KIND N[,N...] [STEPS]: on EXTRA_DATA / EXTRA_SPLIT
        steps = int(rest[2]) if len(rest) > 2 else DEFAULT_STEPS
        for n in (int(v) for v in rest[1].split(",")):
            result = run(rest[0], n, steps, data=EXTRA_DATA, split_dir=EXTRA_SPLIT, note=EXTRA_NOTE)
            print(json.dumps(result), flush=True)
    elif what == "rescore":  # rescore KIND N [STEPS] [SEED]: a run whose scoring failed
        from drillpinn.config import load_params

        kind, n = rest[0], int(rest[1])
        steps = int(rest[2]) if len(rest) > 2 else DEFAULT_STEPS
        train = load_params(ROOT / "params.yaml").train
        given_seed = int(rest[3]) if len(rest) > 3 else None
        batches = math.ceil(n / train.batch_size)
        epochs = math.ceil(steps / batches)
        out = RUNS / run_name(kind, n, steps, given_seed)
        seed = train.seed if given_seed is None else given_seed
        print(json.dumps(rescore(out, kind, n, epochs * batches, epochs, seed)))
    elif what == "default":  # default KIND: the default pipeline's model as the N = 800 point
        from drillpinn.config import load_params

        kind, train = rest[0], load_params(ROOT / "params.yaml").train
        out = RUNS / run_name(kind, 800)
        (out / "models").mkdir(parents=True, exist_ok=True)
        link = out / "models" / f"{kind}.ckpt"
        link.unlink(missing_ok=True)
        link.symlink_to(ROOT / "models" / f"{kind}.ckpt")
        steps = train.epochs * math.ceil(800 / train.batch_size)
        note = f"the default pipeline's models/{kind}.ckpt (dvc repro train)"
        print(json.dumps(rescore(out, kind, 800, steps, train.epochs, train.seed, note=note)))
    elif what == "paired":
        print(json.dumps(paired(rest[0], rest[1]), indent=1))
    elif what == "report":
        report()
    else:
        raise SystemExit(
            f"unknown command {what!r}; allowed: run, rescore, default, paired, simulate_extra, "
            "extend, run_extended, report"
        )
