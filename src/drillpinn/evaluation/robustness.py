"""The out-of-distribution suites (`drillpinn.suites`): ratios to the paper suite, the robustness
table (reports/robustness.md) and plot (reports/figures/robustness.png).

Issue 14's criterion: on every suite but `omega_c` (a threshold outside the training range is
expected to cost accuracy) and issue 15's `unseen_shapes` (well shapes outside the training
ranges, by design), the μk and μs errors are at most `FACTOR` × the paper suite's.
Inputs are metrics_full.json's `suites` block, {suite: {estimator: block}}, where a block holds
point values and `intervals` ({key: {estimate, low, high, n}}) as for the splits.
"""

from __future__ import annotations

from typing import Any

from drillpinn.evaluation.report import fmt_interval

PAPER_SUITE = "paper"
FACTOR = 1.5
# suites outside the criterion: issue 14's "except ω_c", and unseen_shapes, whose geometry lies
# outside the training ranges on purpose (a measurement of extrapolation, not a pass/fail)
EXEMPT = ("omega_c", "unseen_shapes")
MU_KEYS = ("mu_k_rel_err", "mu_s_rel_err")
# (key, label, kind) of the table and the plot's panels
COLUMNS = (
    ("mu_k_rel_err", "μk rel. error", "pct"),
    ("mu_s_rel_err", "μs rel. error", "pct"),
    ("omega_rel_l2", "ω rel. L2", "pct"),
    ("tau_rel_l2", "τ rel. L2", "pct"),
    ("bit_rpm_mae", "bit speed MAE [RPM]", "num"),
    ("stuck_fraction_err_pp", "stuck fraction err. [pp]", "num"),
)


def add_ratios(suites: dict[str, dict[str, dict]]) -> dict[str, Any]:
    """Add `ratio_to_paper` and `within_factor` ({μ key: value}) to every estimator block with
    μ errors (in place) and return the criterion's verdict per estimator:
    {"factor", "paper_suite", "exempt", "estimators": {name: {"met", "failing": [suite/key]}}}."""
    met: dict[str, dict] = {}
    verdict = {
        "factor": FACTOR,
        "paper_suite": PAPER_SUITE,
        "exempt": list(EXEMPT),
        "estimators": met,
    }
    paper = suites.get(PAPER_SUITE, {})
    for suite, estimators in suites.items():
        for name, block in estimators.items():
            ref = paper.get(name, {})
            if not all(k in block and k in ref for k in MU_KEYS):
                continue
            ratio = {k: _ratio(block[k], ref[k]) for k in MU_KEYS}
            block["ratio_to_paper"] = ratio
            block["within_factor"] = {k: bool(ratio[k] <= FACTOR) for k in MU_KEYS}
            entry = met.setdefault(name, {"met": True, "failing": []})
            if suite in EXEMPT:
                continue
            for k in MU_KEYS:
                if not block["within_factor"][k]:
                    entry["met"] = False
                    entry["failing"].append(f"{suite}/{k}")
    return verdict


def _ratio(value: float, ref: float) -> float:
    if ref > 0:
        return float(value / ref)
    return 1.0 if value == ref else float("inf")


PAIRED = "dual_pinn_vs_paper_scenario"  # the default against the paper-trained reference


def robustness_markdown(
    suites: dict[str, dict[str, dict]],
    verdict: dict[str, Any],
    paired: dict[str, dict] | None = None,
) -> str:
    """reports/robustness.md: one table per estimator, a row per suite; with `paired`
    ({suite: `evaluate.comparisons`}) a table of the default minus the paper-trained
    reference per suite."""
    names = list(dict.fromkeys(e for block in suites.values() for e in block))
    lines = [
        "# Robustness: the out-of-distribution test suites",
        "",
        "Written by the `evaluate` stage. Each suite is its own seeded set of wells "
        "(data/suites/, docs/evaluation.md): the paper protocol with one condition changed. "
        "Cells: mean relative error (μ), pooled relative L2 (fields) or mean absolute error "
        "(driller's quantities) with the 95 % bootstrap interval over wells. "
        f"`μ / paper`: the suite's μk and μs errors over the `{PAPER_SUITE}` suite's; issue 14 "
        f"asks for at most {FACTOR:g}× on every suite except {', '.join(EXEMPT)} (conditions "
        "outside the training ranges by design).",
        "",
    ]
    for name in names:
        entry = verdict["estimators"].get(name)
        lines += [f"## {name}", ""]
        if entry is not None:
            failing = ", ".join(entry["failing"]) or "none"
            state = "met" if entry["met"] else f"not met (over {FACTOR:g}×: {failing})"
            lines += [f"Criterion (≤ {FACTOR:g}× paper): **{state}**.", ""]
        cols = [c for c in COLUMNS if any(c[0] in s.get(name, {}) for s in suites.values())]
        lines.append(
            "| suite | wells | " + " | ".join(c[1] for c in cols) + " | μk / paper | μs / paper |"
        )
        lines.append("|" + "---|" * (len(cols) + 4))
        for suite, estimators in suites.items():
            block = estimators.get(name)
            if block is None:
                continue
            cells = [fmt_interval(block, key, kind) for key, _, kind in cols]
            ratios = [_fmt_ratio(block, k, suite) for k in MU_KEYS]
            lines.append(f"| {suite} | {block['n_wells']} | " + " | ".join(cells + ratios) + " |")
        lines.append("")
    lines += _paired_lines(paired or {})
    lines += ["![robustness](figures/robustness.png)", ""]
    return "\n".join(lines)


def _paired_lines(paired: dict[str, dict]) -> list[str]:
    rows = {suite: block[PAIRED] for suite, block in paired.items() if PAIRED in block}
    if not rows:
        return []
    keys = [c for c in COLUMNS[:4] if any(c[0] in r for r in rows.values())]
    lines = [
        "## Field-trained minus paper-trained, paired per well",
        "",
        "The default dual PINN minus `paper_scenario` (the same network trained on the paper "
        "scenario) on the same wells: mean paired difference of the per-well error with its "
        "95 % bootstrap interval (negative: the default is better).",
        "",
        "| suite | " + " | ".join(label for _, label, _ in keys) + " |",
        "|" + "---|" * (len(keys) + 1),
    ]
    for suite, block in rows.items():
        cells = []
        for key, _, _ in keys:
            d = block.get(key)
            if d is None:
                cells.append("–")
                continue
            est, low, high = (100 * d[k] for k in ("estimate", "low", "high"))
            cells.append(f"{est:+.2f} pp [{low:+.2f}, {high:+.2f}]")
        lines.append(f"| {suite} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def _fmt_ratio(block: dict, key: str, suite: str) -> str:
    ratio = block.get("ratio_to_paper", {}).get(key)
    if ratio is None:
        return "–"
    mark = "" if suite in EXEMPT or ratio <= FACTOR else " ✗"
    return f"{ratio:.2f}×{mark}"


def robustness_plot(suites: dict[str, dict[str, dict]]):
    """μk, μs, ω and τ errors per suite with their 95 % intervals, one marker per estimator."""
    from drillpinn.evaluation.plots import plt

    keys = COLUMNS[:4]
    names = list(dict.fromkeys(e for block in suites.values() for e in block))
    labels = list(suites)
    fig, axes = plt.subplots(2, 2, figsize=(11.0, 7.6))
    for ax, (key, label, _) in zip(axes.ravel(), keys, strict=True):
        # the estimators with this metric share the slot (the fields are the dual PINN's only)
        present = [
            n
            for n in names
            if any(key in suites[s].get(n, {}).get("intervals", {}) for s in labels)
        ]
        width = 0.8 / max(len(present), 1)
        for j, name in enumerate(names):
            if name not in present:
                continue
            slot = present.index(name)
            xs, est, low, high = [], [], [], []
            for i, suite in enumerate(labels):
                iv = suites[suite].get(name, {}).get("intervals", {}).get(key)
                if iv is None:
                    continue
                xs.append(i + (slot - (len(present) - 1) / 2) * width)
                est.append(100 * iv["estimate"])
                low.append(100 * (iv["estimate"] - iv["low"]))
                high.append(100 * (iv["high"] - iv["estimate"]))
            if xs:
                ax.errorbar(
                    xs,
                    est,
                    yerr=[low, high],
                    fmt="osd^v"[j % 5],
                    capsize=3,
                    label=name,
                    color=f"C{j}",
                    linestyle="none",
                )
        if key in ("mu_k_rel_err", "mu_s_rel_err") and PAPER_SUITE in suites:
            for j, name in enumerate(names):
                ref = suites[PAPER_SUITE].get(name, {}).get(key)
                if ref is not None:
                    ax.axhline(100 * FACTOR * ref, color=f"C{j}", lw=0.8, ls=":")
        ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right", fontsize=8)
        ax.set_ylabel(f"{label} [%]")
        if key in ("mu_k_rel_err", "mu_s_rel_err"):
            # out of distribution an estimator can be off by factors (the CNN at 120 rpm):
            # a log axis keeps the in-distribution errors readable beside them
            ax.set_yscale("log")
        else:
            ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(
        f"Error per test suite with 95 % bootstrap intervals over wells (dotted: {FACTOR:g}× the "
        f"{PAPER_SUITE} suite's μ error)",
        fontsize=9,
    )
    fig.tight_layout()
    return fig
