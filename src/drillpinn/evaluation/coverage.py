"""How often the calibrated μ intervals (`drillpinn.intervals`) hold the truth, and the figure.

Coverage is scored per coefficient as the fraction of wells whose true μ lies in its interval,
with the Wilson score 95 % interval of that binomial proportion (n = wells): a calibration is
consistent at a level when that interval contains the level. Every calibrated level is scored
(the calibration plot's points), and at the reported level (`intervals.LEVEL`) also per regime
(does the bit stick, by the estimator's own field) and per start (does the window start from
rest), the two keys of the calibration's groups.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from drillpinn import intervals as iv


def coverage_block(
    cal: iv.Calibration,
    mu_hat: np.ndarray,
    omega: np.ndarray,
    t: np.ndarray,
    mu_true: np.ndarray,
    speed: np.ndarray,
) -> dict[str, Any]:
    """{"levels": {level: {coef: coverage}}, "by_regime": {regime: {"n": n, coef: coverage}},
    "by_start": {start: …}} of the estimates mu_hat (well, 2) that `cal` calibrates, in the
    groups of its rule (`intervals.groups_of`: the regimes read off the dual PINN's fields ω,
    the start off the windows' top-drive speeds (well, time)), against mu_true (well, 2)."""
    found = iv.groups_of(omega, t, speed, cal.rule)
    groups, regimes, starts = found.names, found.regimes, found.starts
    block: dict[str, Any] = {"levels": {}, "by_regime": {}, "by_start": {}}
    for level in iv.LEVELS:
        cov = iv.coverage(cal.interval(mu_hat, groups, level), mu_true, level)
        block["levels"][f"{level:g}"] = {c: v.as_dict() for c, v in cov.items()}
    bounds = cal.interval(mu_hat, groups, iv.LEVEL)
    for key, names, values in (
        ("by_regime", iv.REGIMES, regimes),
        ("by_start", iv.STARTS, starts),
    ):
        for name in names:
            sel = values == name
            entry: dict[str, Any] = {"n": int(sel.sum())}
            if sel.any():
                cov = iv.coverage(bounds[sel], mu_true[sel], iv.LEVEL)
                entry |= {c: v.as_dict() for c, v in cov.items()}
            block[key][name] = entry
    return block


def headline(block: dict[str, Any]) -> dict[str, float]:
    """The reported level's coverage per coefficient, for metrics.json."""
    at = block["levels"][f"{iv.LEVEL:g}"]
    pct = round(100 * iv.LEVEL)
    return {f"{c}_coverage_{pct}": at[c]["covered"] for c in iv.COEFFICIENTS}


def _fmt(cov: dict[str, Any]) -> str:
    width = cov["mean_width_rel"]
    w = "∞" if width is None else f"{100 * width:.1f} %"
    return f"{100 * cov['covered']:.0f} % [{100 * cov['low']:.0f}, {100 * cov['high']:.0f}], ±{w}"


SOURCE_LABELS = {
    iv.PAIR: "the pair's μ (`pinn_cnn`, the geometric mean of the dual PINN's and the CNN's: "
    "what `drillpinn estimate` returns)",
    "dual_pinn": "the dual PINN's own μ (`drillpinn estimate --mu-from dual_pinn`)",
}


def coverage_markdown(
    by_source: dict[str, dict[str, dict[str, Any]]], cal: iv.Calibration
) -> list[str]:
    """Report lines: per μ source ({source: {wells: block}}, the product first), the reported
    level's coverage on each set of wells, then per regime and for the windows from rest."""
    pct = round(100 * iv.LEVEL)
    lines = [
        f"## μ intervals: {pct} % coverage",
        "",
        f"Split-conformal intervals (`drillpinn.intervals`, groups by {cal.rule}), calibrated on "
        f"{cal.source} "
        f"({', '.join(f'{n}: {k} wells' for n, k in cal.n_wells.items())}"
        + (f"; pooled for {', '.join(cal.pooled)}" if cal.pooled else "")
        + f"), for each μ source on its own residuals. Each cell: the fraction of wells whose "
        f"true μ lies in its {pct} % interval, its Wilson 95 % interval, and the interval's "
        "mean full width relative to the true μ (± w: hi − lo). A calibration holds at a level "
        "when the bracket contains it; it is guaranteed only on windows like the calibration "
        "ones (the test wells), not on the out-of-distribution suites.",
        "",
    ]
    for source, blocks in by_source.items():
        lines += [
            f"**{SOURCE_LABELS.get(source, source)}**",
            "",
            "| wells | n | μk | μs | sticks: n, μk, μs | turns: n, μk, μs | from rest: n, μk, μs |",
            "|---|---:|---|---|---|---|---|",
        ]
        for name, block in blocks.items():
            at = block["levels"][f"{iv.LEVEL:g}"]
            cells = []
            for key, group in (*(("by_regime", r) for r in iv.REGIMES), ("by_start", "from_rest")):
                r = block[key][group]
                cells.append(
                    f"{r['n']}" + (f", {_fmt(r['mu_k'])}, {_fmt(r['mu_s'])}" if r["n"] else "")
                )
            lines.append(
                f"| {name} | {at['mu_k']['n']} | {_fmt(at['mu_k'])} | {_fmt(at['mu_s'])} | "
                + " | ".join(cells)
                + " |"
            )
        lines.append("")
    lines += [f"![calibration of the μ intervals ({iv.PAIR})](figures/coverage.png)", ""]
    return lines


def coverage_plot(blocks: dict[str, dict[str, Any]]):
    """Empirical against nominal coverage, one panel per coefficient; the test wells drawn
    with their Wilson intervals, each other set of wells as a line."""
    import matplotlib.pyplot as plt

    levels = np.array(iv.LEVELS)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6), sharey=True)
    for ax, coef, label in zip(axes, iv.COEFFICIENTS, ("μk", "μs"), strict=True):
        ax.plot([0.4, 1.0], [0.4, 1.0], "k--", lw=1, label="nominal")
        for name, block in blocks.items():
            covs = [block["levels"][f"{lv:g}"][coef] for lv in iv.LEVELS]
            y = np.array([c["covered"] for c in covs])
            if name == "test":
                err = np.array([[c["covered"] - c["low"], c["high"] - c["covered"]] for c in covs])
                err = err.T
                ax.errorbar(levels, y, yerr=err, fmt="o-", lw=2, color="k", label="test", zorder=5)
            else:
                ax.plot(levels, y, ".-", lw=1, alpha=0.8, label=name)
        ax.set_title(f"{label}: coverage of the calibrated intervals")
        ax.set_xlabel("nominal level")
        ax.set_ylabel("fraction of wells covered")
        ax.set_xlim(0.45, 1.0)
        ax.set_ylim(0.0, 1.02)
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig
