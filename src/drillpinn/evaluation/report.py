"""reports/report.md: our numbers beside the paper's, the goals, figures, hashes and timings."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from drillpinn import driller, files

# Redaud et al. (IGARSS 2024) §3.3, on 200 validation wells. The paper gives the state error
# as "an average absolute error of 2.3" without units or normalisation.
PAPER = {
    "mu_k_rel_err": 0.023,
    "mu_s_rel_err": 0.033,
    "mu_k_err_std": 5.2e-3,
    "mu_s_err_std": 1.8e-2,
}
GOALS = (
    ("mu_k_rel_err", 0.01, "μk mean relative error ≤ 1 %"),
    ("mu_s_rel_err", 0.015, "μs mean relative error ≤ 1.5 %"),
    ("omega_rel_l2", 0.05, "ω field relative L2 ≤ 5 %"),
    ("tau_rel_l2", 0.05, "τ field relative L2 ≤ 5 %"),
)
ROWS = (
    ("mu_k_rel_err", "μk mean relative error", "pct"),
    ("mu_s_rel_err", "μs mean relative error", "pct"),
    ("mu_k_err_std", "μk error std", "sci"),
    ("mu_s_err_std", "μs error std", "sci"),
    ("mu_k_max_err", "μk max abs error", "sci"),
    ("mu_s_max_err", "μs max abs error", "sci"),
    ("omega_rel_l2", "ω relative L2, field", "pct"),
    ("omega_rel_l2_surface", "ω relative L2, surface", "pct"),
    ("omega_rel_l2_bit", "ω relative L2, bit", "pct"),
    ("omega_mae", "ω MAE, field [rad/s]", "num"),
    ("tau_rel_l2", "τ relative L2, field", "pct"),
    ("tau_rel_l2_surface", "τ relative L2, surface", "pct"),
    ("tau_mae_bit", "τ MAE, bit [N·m] (τ(t, L) = 0: no relative error)", "num"),
    ("tau_mae", "τ MAE, field [N·m]", "num"),
    ("pde_residual", "PDE residual (RMS, dimensionless)", "sci"),
    ("bc_residual", "boundary residual (RMS, dimensionless)", "sci"),
    ("bit_rpm_mae", "bit speed MAE after start-up [RPM]", "num"),
    ("stuck_fraction_err_pp", "bit stuck fraction, abs. error [pp]", "num"),
    ("severity_err", "stick-slip severity index, abs. error", "num"),
    ("peak_torque_rel_err", "peak torque along the string, rel. error", "pct"),
    ("settling_omega_rel_l2", f"ω relative L2, settling well, last {driller.SETTLE_S:g} s", "pct"),
    ("settling_tau_rel_l2", f"τ relative L2, settling well, last {driller.SETTLE_S:g} s", "pct"),
)
ESTIMATORS = (
    "dual_pinn",
    "fourier_head",
    "paper_scenario",
    "untuned",
    "surface_lift",
    "sideways",
    "cnn",
    "pinn_cnn",
    "torque_drag",
    "replay",
    "replay_cnn",
    "replay_torque_drag",
    "model_based",
    "hybrid",
)
# the first evaluate.assimilation.n_wells test wells, where the filters run (evaluate.SUBSET)
SUBSET = "test_subset"
# rows compared point by point between the filters and the dual PINN
FILTER_ROWS = (
    "mu_k_rel_err",
    "mu_s_rel_err",
    "omega_rel_l2",
    "tau_rel_l2",
    "bit_rpm_mae",
    "stuck_fraction_err_pp",
    "severity_err",
    "peak_torque_rel_err",
)


def fmt_value(value: Any, kind: str) -> str:
    if value is None:
        return "–"
    if kind == "pct":
        return f"{100 * value:.2f} %"
    if kind == "sci":
        return f"{value:.2e}"
    return f"{value:.4g}"


def fmt_interval(block: dict[str, Any], key: str, kind: str) -> str:
    """`value [low, high]` where the metric has a bootstrap interval, else the bare value."""
    iv = block.get("intervals", {}).get(key)
    if iv is None:
        return fmt_value(block.get(key), kind)
    if kind == "pct":
        return f"{100 * iv['estimate']:.2f} % [{100 * iv['low']:.2f}, {100 * iv['high']:.2f}]"
    low, high = fmt_value(iv["low"], kind), fmt_value(iv["high"], kind)
    return f"{fmt_value(iv['estimate'], kind)} [{low}, {high}]"


def split_table(split: dict[str, Any], truth: dict[str, float] | None = None) -> str:
    """Markdown table of one split: every metric row, one column per estimator (95 % intervals
    over wells in brackets), plus the paper's."""
    names = [e for e in ESTIMATORS if e in split]
    head = "| metric | " + " | ".join(names) + " | paper (dual PINN) |"
    lines = [head, "|" + "---|" * (len(names) + 2)]
    lines.append(
        "| wells (n) | " + " | ".join(str(split[e]["n_wells"]) for e in names) + " | 200 |"
    )
    for key, label, kind in ROWS:
        cells = [fmt_interval(split[e], key, kind) for e in names]
        if all(c == "–" for c in cells):
            continue
        lines.append(
            f"| {label} | " + " | ".join(cells) + f" | {fmt_value(PAPER.get(key), kind)} |"
        )
    if truth:
        lines.append(
            f"| PDE / boundary residual of the simulated labels (floor of this grid) | "
            f"{truth['pde_residual']:.2e} / {truth['bc_residual']:.2e} |" + " |" * len(names)
        )
    return "\n".join(lines)


def paired_table(paired: dict[str, dict]) -> str:
    lines = ["| comparison (a − b) | metric | mean per-well difference [95 % interval] | verdict |"]
    lines.append("|---|---|---|---|")
    for comp, block in paired.items():
        for key, d in block.items():
            lines.append(
                f"| {comp.replace('_vs_', ' − ')} | {key} | {100 * d['estimate']:+.2f} pp "
                f"[{100 * d['low']:+.2f}, {100 * d['high']:+.2f}] | {d['verdict']} |"
            )
    return "\n".join(lines)


def goal_lines(full: dict[str, Any]) -> list[str]:
    """The goals and the paper, judged on the test wells."""
    d = full["test"]["dual_pinn"]
    out = []
    for key, bound, text in GOALS:
        if key in d:
            ok = d[key] <= bound
            out.append(
                f"- {text}: {fmt_interval(d, key, 'pct')} — {'reached' if ok else 'NOT reached'}"
            )
    for key in ("mu_k_rel_err", "mu_s_rel_err"):
        iv = d["intervals"][key]
        verdict = (
            "better"
            if iv["high"] < PAPER[key]
            else "NOT better"
            if iv["low"] > PAPER[key]
            else "not distinguishable"
        )
        out.append(
            f"- {key} vs the paper's {fmt_value(PAPER[key], 'pct')}: "
            f"{fmt_interval(d, key, 'pct')}, "
            f"{verdict} (the paper gives no interval; judged by ours)"
        )
    for comp in ("dual_pinn_vs_cnn", "dual_pinn_vs_torque_drag"):
        for key, diff in full["paired"]["test"].get(comp, {}).items():
            out.append(
                f"- {comp}, {key}: {diff['verdict']} ({100 * diff['estimate']:+.2f} pp "
                f"[{100 * diff['low']:+.2f}, {100 * diff['high']:+.2f}])"
            )
    return out


def filter_lines(full: dict[str, Any]) -> list[str]:
    """The filters' section: the like-for-like table on their wells, the point-by-point
    comparison with the dual PINN and the cost (none without the subset)."""
    if SUBSET not in full:
        return []
    sub, proto = full[SUBSET], full["subset_protocol"]
    cfg, n = proto["settings"], proto["n_wells"]
    lines = [
        f"## Model-based estimation: the ensemble Kalman filter (first {n} test wells)",
        "",
        f"`model_based` is the ensemble Kalman filter of `drillpinn.assimilation` "
        f"(docs/assimilation.md) from its own prior; `hybrid` the same filter started from the "
        f"dual PINN's μ with a std of {cfg['prior_rel_std'][0]:g} × μk and "
        f"{cfg['prior_rel_std'][1]:g} × μs. Both keep the simulator in step with the measured "
        f"surface signals over the whole {proto['window_s']:g}-s window ({cfg['n_members']} "
        f"members, an analysis every {cfg['update_s']:g} s, torque observation error "
        f"{cfg['torque_obs_std']:g} N·m, inflation {cfg['inflation']:g}, parameter jitter "
        f"{cfg['param_jitter']:g}, seed {cfg['seed']}; params.yaml `evaluate.assimilation`) "
        f"and run on the first {n} test wells only, so every other estimator is scored again "
        f"on those wells below. The filters use ω_c = {proto['omega_c']:g} rad/s "
        "(`simulate.omega_c`) for every well: a field well's own stick/slip threshold is "
        "unknown to every estimator. The `replay` rows are open-loop replays from rest, "
        "not filters. The filters' fields are the ensemble mean, causal (the forecast between "
        "analyses); their μ is the ensemble mean after the last analysis.",
        "",
        split_table(sub),
        "",
        "Point by point against the dual PINN on the same wells (paired per-well difference "
        "a − b, negative: a has the smaller error):",
        "",
    ]
    paired = full["paired"].get(SUBSET, {})
    for key in FILTER_ROWS:
        label, kind = next((lab, k) for r, lab, k in ROWS if r == key)
        if key not in sub.get("dual_pinn", {}):
            continue
        cells = [
            f"{e} {fmt_interval(sub[e], key, kind)}"
            for e in ("dual_pinn", "model_based", "hybrid")
            if e in sub
        ]
        diffs = [
            f"{comp.split('_vs_')[0]} − dual_pinn {_diff(paired[comp][key], kind)}"
            for comp in ("model_based_vs_dual_pinn", "hybrid_vs_dual_pinn")
            if key in paired.get(comp, {})
        ]
        lines.append(f"- {label}: " + "; ".join(cells + diffs))
    cost = proto["cost"]
    lines += [
        "",
        f"Cost per well and {proto['window_s']:g}-s window: "
        + "; ".join(
            f"{e} {c['simulations']} simulator run{'s' * (c['simulations'] != 1)} of the window"
            + (f" and {c['analyses']} analyses" if c["analyses"] else "")
            for e, c in cost.items()
            if c["simulations"]
        )
        + "; the networks one forward pass, torque-and-drag one formula. The wall time in "
        "seconds per well and window is in timings.json (`subset_wall_s_per_well_window`; "
        "not hashed, it differs from run to run).",
        "",
    ]
    return lines


def _diff(d: dict[str, Any], kind: str) -> str:
    """A paired difference and its interval, with its verdict."""
    scale, unit = (100, " pp") if kind == "pct" else (1, "")
    return (
        f"{scale * d['estimate']:+.2f}{unit} [{scale * d['low']:+.2f}, "
        f"{scale * d['high']:+.2f}] ({d['verdict']})"
    )


def driller_lines(full: dict[str, Any]) -> list[str]:
    """The driller's quantities: definitions, the truth's scale and the example wells."""
    truth = full["truth"].get("test", {})
    lines = [
        "From each estimated field and from the true one, per well: the bit speed ω(t, L) "
        "(MAE in RPM), the bit's stuck fraction (times with |ω_bit| < ω_c; error in percentage "
        "points), the stick-slip severity index (max − min) / (2 · mean) of the bit speed "
        "(mean floored at ω_c; absolute error) — all three over the times after the "
        f"{driller.STARTUP_S:g}-s start-up — and the peak torque along the string, max |τ| over "
        "every time and depth (relative error). Rows in the tables above, intervals over "
        "wells in brackets.",
    ]
    if "stuck_fraction" in truth:
        lines += [
            "",
            f"True values, mean over the test wells: stuck fraction "
            f"{100 * truth['stuck_fraction']:.1f} %, severity index "
            f"{truth['severity_index']:.3g}, peak torque {truth['peak_torque_Nm'] / 1e3:.3g} kN·m.",
        ]
    wells = full.get("example_wells", {})
    if wells:
        lines += ["", "Wells drawn as space-time maps (figures below):", ""]
        for role, w in wells.items():
            lines.append(
                f"- {driller.ROLES.get(role, role)}: test well {w['well_id']}, bit stuck "
                f"{100 * w['bit_stuck_fraction']:.0f} % of the time, true bit speed varying by "
                f"{w['bit_rpm_variation_last_s']:.3g} RPM over the last {w['last_s']:g} s"
            )
    if "settles" in wells:
        errs = [
            f"{e} ω {fmt_value(b.get('settling_omega_rel_l2'), 'pct')}, "
            f"τ {fmt_value(b.get('settling_tau_rel_l2'), 'pct')}"
            for e, b in full["test"].items()
            if "settling_omega_rel_l2" in b
        ]
        lines += [
            "",
            f"Field relative L2 over the settling well's last {wells['settles']['last_s']:g} s: "
            + "; ".join(errs)
            + ".",
        ]
    return lines


def robustness_lines(full: dict[str, Any]) -> list[str]:
    """The out-of-distribution suites' summary and the link to robustness.md (none without)."""
    verdict = full.get("suites_criterion")
    if not verdict:
        return []
    factor, paper = verdict["factor"], verdict["paper_suite"]
    lines = [
        "## Robustness: out-of-distribution test suites",
        "",
        f"Suites: {', '.join(full['suites'])} (data/suites/, their own seeded wells). μ errors "
        f"at most {factor:g}× the {paper} suite's on every suite except "
        f"{', '.join(verdict['exempt'])}, outside the training ranges by design (issue 14):",
        "",
    ]
    for name, entry in verdict["estimators"].items():
        state = "met" if entry["met"] else f"not met ({', '.join(entry['failing'])})"
        lines.append(f"- {name}: {state}")
    lines += [
        "",
        "Table per suite and estimator with intervals: [robustness.md](robustness.md).",
        "",
        "![robustness](figures/robustness.png)",
        "",
    ]
    return lines


def write_report(
    path: Path,
    full: dict[str, Any],
    hashes: dict[str, str],
    state_figures: list[str],
    regimes_md: str,
) -> None:
    n_val = full["val"]["dual_pinn"]["n_wells"]
    n_test = full["test"]["dual_pinn"]["n_wells"]
    cal = full.get("torque_drag_calibration", {})
    lines = [
        "# drillpinn evaluation report",
        "",
        "Generated by the `evaluate` stage (`dvc repro`); do not edit by hand.",
        f"**Test wells: {n_test}** (data/test, their own seed; never read by training, model "
        f"selection or tuning) — the claims. Validation wells: {n_val} (every choice was made "
        "on them). Relative errors are means over the wells of |estimate − truth| / truth; field "
        "errors are pooled over each well's label grid. Brackets: 95 % percentile bootstrap "
        "interval over wells. `torque_drag` is the engineer's soft-string back-calculation "
        "(Johancsik et al. 1984) with one linear calibration fitted on the training wells; "
        "`untuned` is the dual PINN with the defaults before Optuna's best trial was promoted "
        "into `train` (frozen in reports/reference/): `dual_pinn − untuned` below is the tuned "
        "versus default comparison, one training seed each. "
        "`replay` is an open-loop replay from rest: it re-simulates each well from rest with "
        "the dual PINN's μ and the measured motor torque, `replay_cnn` with the CNN's μ, "
        "`replay_torque_drag` with the torque-and-drag μ (the cnn and torque_drag rows estimate "
        "μ only: their fields are those replays). `sideways` is no network: the state marched "
        "from the measured surface speed and torque down the string through the wave "
        "equation's characteristics, with the steady torque profile of the dual PINN's μk "
        "(docs/sideways.md). `pinn_cnn` is μ only: the geometric mean of the dual PINN's and the "
        "CNN's μ (docs/ensemble.md), the μ that `drillpinn estimate` returns (the field is the "
        "dual PINN's). `model_based` (the ensemble Kalman filter) "
        "and `hybrid` (the filter started from the dual PINN's μ) run on a subset of the test "
        "wells: their own section below. Latencies and wall times are in timings.json (not "
        "hashed).",
        "",
        "## Test wells (the claims)",
        "",
        split_table(full["test"], full["truth"].get("test")),
        "",
        "Paired per-well differences (negative: a has the smaller error); 'better' only where "
        "the interval excludes zero:",
        "",
        paired_table(full["paired"]["test"]),
        "",
        *filter_lines(full),
        "## Goals and the paper (test wells)",
        "",
        *goal_lines(full),
        "",
        "## Validation wells (for comparison; not a claim)",
        "",
        split_table(full["val"], full["truth"].get("val")),
        "",
        paired_table(full["paired"]["val"]),
        "",
        "## What a driller reads (test wells)",
        "",
        *driller_lines(full),
        "",
        "## Error by regime (test wells)",
        "",
        regimes_md,
        "",
        *robustness_lines(full),
        "## Figures",
        "",
        "![intervals](figures/intervals.png)",
        "",
        "![μ estimates](figures/mu_scatter.png)",
        "",
        "![errors by regime](figures/regimes.png)",
        "",
        *[f"![state maps]({f})\n" for f in state_figures],
        "![bit speed](figures/bit_speed.png)",
        "",
        "![surface torque](figures/surface_torque.png)",
        "",
        "![training curves](figures/training_curves.png)",
        "",
        "## Provenance",
        "",
        *[f"- {k}: `{v}`" for k, v in hashes.items()],
        f"- torque-and-drag calibration (fitted on the training wells): `{cal}`",
        "",
    ]
    files.write_text(path, "\n".join(lines))
