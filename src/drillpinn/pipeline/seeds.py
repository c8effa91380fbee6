"""Headline metrics as mean ± std over training seeds (`drillpinn evaluate --seeds N`).

Pipeline-level: it trains (`training.fit`), exports like the train stage and evaluates
(`evaluation.evaluate`), so it lives above both.

Trains both estimators N times on the same dataset and split with `train.seed + i`, evaluates
each run with the evaluate stage's code, and aggregates its test-set figures. Each seed's models
and reports live in `<work_dir>/seed_<s>/`; the summary is written to `<work_dir>/seeds.json`
(mean, std and the per-seed values), `seeds.md` (a table) and `seeds.png` (per-seed μ errors
against the paper).
A seed whose models already finished training with the same config and data (an interrupted or
repeated run) is not retrained, only re-evaluated; delete its directory to retrain it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from drillpinn import files, tracking
from drillpinn.config import Params
from drillpinn.errors import InputError
from drillpinn.evaluation.report import PAPER, ROWS, fmt_value

HEADLINE = {
    "dual_pinn": (
        "mu_k_rel_err",
        "mu_s_rel_err",
        "mu_k_err_std",
        "mu_s_err_std",
        "omega_rel_l2",
        "tau_rel_l2",
        "omega_mae",
        "tau_mae",
        "omega_rel_l2_surface",
        "tau_rel_l2_surface",
        "bit_rpm_mae",
        "stuck_fraction_err_pp",
        "severity_err",
        "peak_torque_rel_err",
        "settling_omega_rel_l2",
    ),
    "cnn": ("mu_k_rel_err", "mu_s_rel_err", "mu_k_err_std", "mu_s_err_std"),
    "pinn_cnn": ("mu_k_rel_err", "mu_s_rel_err"),  # the pair `drillpinn estimate` returns
    "replay": ("omega_rel_l2", "tau_rel_l2"),
}
# the out-of-distribution suites summarised beside the test wells in seeds.md (all of them are
# in seeds.json): the paper protocol (issue 13's wells) and the shapes outside training
SHOWN_SUITES = ("paper", "unseen_shapes")


def aggregate(runs: list[dict[str, Any]]) -> dict[str, dict[str, dict[str, float]]]:
    """{estimator: {key: {"mean", "std", "n"}}} over per-seed metrics.json contents."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    for name, keys in HEADLINE.items():
        out[name] = {}
        for key in keys:
            values = np.array([r[name][key] for r in runs if key in r.get(name, {})])
            if values.size:
                out[name][key] = {
                    "mean": float(values.mean()),
                    "std": float(values.std()),
                    "n": int(values.size),
                }
    return out


def summarise(
    seeds: list[int], runs: list[dict[str, Any]], suite_runs: list[dict[str, Any]]
) -> dict[str, Any]:
    """seeds.json's content: per-seed test-set metrics (`runs`) and suite metrics (`suite_runs`,
    {suite: metrics} per seed) aggregated; a suite counts only if every seed has it."""
    summary: dict[str, Any] = {
        "seeds": seeds,
        "metrics": aggregate(runs),
        "per_seed": per_seed(runs),
    }
    suites = sorted(set.intersection(*(set(r) for r in suite_runs))) if suite_runs else []
    if suites:
        summary["suites"] = {
            s: {
                "metrics": aggregate([r[s] for r in suite_runs]),
                "per_seed": per_seed([r[s] for r in suite_runs]),
            }
            for s in suites
        }
    return summary


def evaluate_seeds(
    params: Params,
    n_seeds: int,
    data_dir: Path,
    test_dir: Path,
    split_dir: Path,
    work_dir: Path,
    uri: str,
    progress: bool = True,
    *,
    calibration_dir: Path,
    suites_dir: Path | None = None,
) -> dict[str, Any]:
    """Train and evaluate `n_seeds` times (each seed's μ intervals calibrated on the wells of
    `calibration_dir`, as the calibrate stage does; with `suites_dir`, data/suites/, each seed
    also on every suite of `params`); returns and writes the aggregate."""
    from drillpinn.evaluation.evaluate import evaluate
    from drillpinn.pipeline.calibrate import run_calibrate
    from drillpinn.pipeline.evaluate import suite_dirs
    from drillpinn.pipeline.stage import set_threads
    from drillpinn.pipeline.train import blend_wells, export_estimator
    from drillpinn.training.fit import ESTIMATORS, fit, is_trained

    if n_seeds < 1:
        raise InputError(f"--seeds {n_seeds} must be at least 1")
    suites = suite_dirs(params, suites_dir)  # checked before any training
    # the stages' torch thread count: training and evaluation as the pipeline does them, bit for
    # bit (without it torch's own default oversubscribes the cores beside the CNN's process)
    set_threads(params.train.num_threads)
    runs: list[dict[str, Any]] = []
    suite_runs: list[dict[str, Any]] = []
    seeds = [params.train.seed + i for i in range(n_seeds)]
    for seed in seeds:
        # the frozen references (evaluate.references) are the same for every seed: not rerun
        p = params.model_copy(
            update={
                "train": params.train.model_copy(update={"seed": seed}),
                "evaluate": params.evaluate.model_copy(update={"references": []}),
            }
        )
        out = work_dir / f"seed_{seed}"
        (out / "models").mkdir(parents=True, exist_ok=True)
        reuse = is_trained(p.train, data_dir, split_dir, out / "models")
        with tracking.tracked_run(
            f"seeds/seed-{seed}",
            params={"train": p.train.model_dump()},
            tags={"reused_models": str(reuse)},
            nested=True,
        ):
            if not reuse:
                fit(
                    p.train,
                    p.simulate,
                    data_dir,
                    split_dir,
                    out / "models",
                    uri,
                    progress=progress,
                )
            blend = blend_wells(p, data_dir, split_dir)
            for name in ESTIMATORS:  # the files evaluate reads, as the train stage writes them
                export_estimator(out / "models", name, blend=blend)
            # … and the μ-interval calibration, as the calibrate stage writes it
            models = out / "models"
            run_calibrate(calibration_dir, models / "dual_pinn.estimator", models / "cnn.estimator")
            evaluate(
                p, data_dir, test_dir, split_dir, out / "models", out / "reports", suites=suites
            )
            # the claims are test-set figures (design.md decision 13), and the suites'
            full = json.loads((out / "reports" / "metrics_full.json").read_text())
            runs.append(full["test"])
            suite_runs.append(full.get("suites", {}))
    summary = summarise(seeds, runs, suite_runs)
    files.write_json(work_dir / "seeds.json", summary)
    files.write_text(work_dir / "seeds.md", summary_markdown(summary))
    from drillpinn.evaluation import plots

    plots.save(plots.seed_errors(summary, PAPER), work_dir / "seeds.png")
    return summary


def per_seed(runs: list[dict[str, Any]]) -> list[dict[str, dict[str, float]]]:
    """Each seed's headline values (the HEADLINE keys its metrics hold)."""
    return [
        {
            name: {k: r[name][k] for k in keys if k in r.get(name, {})}
            for name, keys in HEADLINE.items()
        }
        for r in runs
    ]


LABELS = {key: (label, kind) for key, label, kind in ROWS}


def _table(block: dict[str, Any], seeds: list[int]) -> list[str]:
    """One markdown table: estimator, metric, mean ± std, each seed's value, the paper's."""
    lines = [
        f"| estimator | metric | mean ± std | {' | '.join(f'seed {s}' for s in seeds)} | paper |",
        "|---|---|---|" + "---|" * len(seeds) + "---|",
    ]
    for name, stats in block["metrics"].items():
        for key, stat in stats.items():
            label, kind = LABELS.get(key, (key, "num"))
            per = [fmt_value(r.get(name, {}).get(key), kind) for r in block["per_seed"]]
            paper = fmt_value(PAPER.get(key), kind) if name == "dual_pinn" else "–"
            mean_std = f"{fmt_value(stat['mean'], kind)} ± {fmt_value(stat['std'], kind)}"
            lines.append(f"| {name} | {label} | {mean_std} | " + " | ".join(per) + f" | {paper} |")
    return lines


def summary_markdown(summary: dict[str, Any]) -> str:
    """seeds.md: mean ± std and the per-seed values of every headline metric, on the test wells
    and on the SHOWN_SUITES."""
    seeds = summary["seeds"]
    lines = [
        "# Headline metrics over training seeds",
        "",
        f"Written by `drillpinn evaluate --seeds {len(seeds)}`: both estimators trained with "
        f"train.seed = {', '.join(map(str, seeds))} on the same data and split as the pipeline, "
        "each evaluated like the `evaluate` stage on the held-out test wells and the "
        "out-of-distribution suites (`pinn_cnn`: the pair `drillpinn estimate` returns). std is "
        "the population standard deviation over the seeds; every suite's figures are in "
        "seeds.json.",
        "",
        "## Test wells",
        "",
        *_table(summary, seeds),
    ]
    for suite in SHOWN_SUITES:
        if suite in summary.get("suites", {}):
            lines += ["", f"## Suite `{suite}`", "", *_table(summary["suites"][suite], seeds)]
    lines += ["", "![per-seed μ errors](seeds.png)", ""]
    return "\n".join(lines)


def format_summary(summary: dict[str, Any]) -> str:
    """A plain-text table: estimator, metric, mean ± std."""
    lines = [f"seeds: {summary['seeds']}"]
    for name, block in summary["metrics"].items():
        for key, s in block.items():
            lines.append(f"{name:12s} {key:14s} {s['mean']:.4g} ± {s['std']:.2g}  (n={s['n']})")
    return "\n".join(lines)
