"""Errors by operating regime: wells binned by stuck fraction and by friction ratio μk/μs.

A mean error over all wells can hide that an estimator fails in one regime (a bit that sticks
most of the time, or nearly equal static and kinetic friction). Wells are put into quantile bins
of each regime variable and every error is reported per bin with its bootstrap interval
(`uncertainty.py`), together with the number of wells behind it.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from drillpinn.evaluation.uncertainty import Seed, bootstrap_mean, bootstrap_pooled_ratio

GROUPINGS = ("stuck_fraction", "friction_ratio")


def quantile_bins(x: np.ndarray, n_bins: int = 4) -> list[np.ndarray]:
    """Split wells into at most `n_bins` non-empty bins of `x` by rank (np.quantile edges).

    Ties are common: many wells never stick (stuck fraction 0) and some stick all the time (1).
    A value shared by enough wells to span a whole quantile step (two equal edges) becomes a bin
    of its own, the remaining wells fill the bins between the merged edges, and bins left empty
    are dropped; all-equal `x` gives one bin of every well.

    Args:
        x: (well,) the regime variable.

    Returns:
        Boolean masks (well,), in increasing order of `x`, that partition the wells.
    """
    x = np.asarray(x, dtype=float)
    q = np.quantile(x, np.linspace(0.0, 1.0, n_bins + 1))
    atoms = np.unique(q[1:][q[1:] == q[:-1]])  # tied values that fill a quantile step
    edges = np.unique(q)
    # half-open bins [e_j, e_j+1), the last closed
    which = np.searchsorted(edges[1:-1], x, side="right")  # (well,) bin index
    in_atom = np.isin(x, atoms)
    masks = [x == v for v in atoms] + [(which == k) & ~in_atom for k in np.unique(which)]
    # bins hold disjoint ranges of x, so their minima order them
    return sorted((m for m in masks if m.any()), key=lambda m: x[m].min())


def _label(k: int, x: np.ndarray) -> str:
    return f"Q{k + 1} [{x.min():.2f}, {x.max():.2f}]"


def _check_inputs(errors, stuck_fraction, friction_ratio, n_bins, field_terms) -> None:
    n = len(stuck_fraction)
    shapes = {
        "stuck_fraction": np.shape(stuck_fraction),
        "friction_ratio": np.shape(friction_ratio),
    }
    shapes |= {f"errors[{k!r}]": np.shape(v) for k, v in errors.items()}
    for k, (num, den) in field_terms.items():
        shapes |= {f"field_terms[{k!r}][0]": np.shape(num), f"field_terms[{k!r}][1]": np.shape(den)}
    if n == 0 or any(s != (n,) for s in shapes.values()):
        raise ValueError(f"every input must have shape (well,) with well > 0, got {shapes}")
    if not (np.isfinite(stuck_fraction).all() and np.isfinite(friction_ratio).all()):
        raise ValueError("stuck_fraction and friction_ratio must be finite")
    if set(errors) & set(field_terms):
        raise ValueError(
            f"names in both errors and field_terms: {sorted(set(errors) & set(field_terms))}"
        )
    if n_bins < 1:
        raise ValueError(f"n_bins must be >= 1, got {n_bins}")


def regime_table(
    errors: dict[str, np.ndarray],
    stuck_fraction: np.ndarray,
    friction_ratio: np.ndarray,
    n_bins: int = 4,
    field_terms: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
    n_boot: int = 2000,
    seed: Seed = 0,
    level: float = 0.95,
) -> pd.DataFrame:
    """Every error per quantile bin of stuck fraction and of friction ratio.

    Args:
        errors: name -> (well,) per-well errors averaged within a bin (e.g. μ relative errors).
        stuck_fraction: (well,) fraction of the time the bit is stuck, in [0, 1].
        friction_ratio: (well,) the friction ratio of each well (evaluate passes μk / μs).
        n_bins: bins wanted per grouping (fewer where ties merge edges).
        field_terms: name -> ((well,) Σ(ŝ − s)², (well,) Σ s²); pooled relative L2 per bin.
        n_boot, seed, level: bootstrap settings (`uncertainty.bootstrap_mean`).

    Returns:
        One row per (grouping, bin): columns `grouping`, `bin` (label "Q1 [0.00, 0.31]" with the
        range of the wells in it), `low`, `high`, `n`, then for each error `<name>`,
        `<name>_low`, `<name>_high` (fractions). Rows are in increasing order within a grouping.
    """
    field_terms = field_terms or {}
    _check_inputs(errors, stuck_fraction, friction_ratio, n_bins, field_terms)
    rng = np.random.default_rng(seed)
    rows = []
    for grouping, x in zip(GROUPINGS, (stuck_fraction, friction_ratio), strict=True):
        x = np.asarray(x, dtype=float)
        for k, mask in enumerate(quantile_bins(x, n_bins)):
            row = {"grouping": grouping, "bin": _label(k, x[mask]), "low": x[mask].min()}
            row |= {"high": x[mask].max(), "n": int(mask.sum())}
            cells = {
                name: bootstrap_mean(np.asarray(v)[mask], n_boot, rng, level)
                for name, v in errors.items()
            }
            cells |= {
                name: bootstrap_pooled_ratio(
                    np.asarray(num)[mask], np.asarray(den)[mask], n_boot, rng, level
                )
                for name, (num, den) in field_terms.items()
            }
            for name, iv in cells.items():
                row |= {name: iv.estimate, f"{name}_low": iv.low, f"{name}_high": iv.high}
            rows.append(row)
    return pd.DataFrame(rows)


def error_names(df: pd.DataFrame) -> list[str]:
    """The error columns of a `regime_table` frame (those with `_low` and `_high` partners)."""
    return [c for c in df.columns if f"{c}_low" in df.columns and f"{c}_high" in df.columns]


def regime_markdown(df: pd.DataFrame) -> str:
    """A markdown table of `regime_table`: errors in % with their intervals, and n per bin."""
    names = error_names(df)
    lines = ["| grouping | bin | n | " + " | ".join(names) + " |"]
    lines.append("|---|---|---:|" + "---:|" * len(names))
    for _, r in df.iterrows():
        cells = [
            f"{100 * r[c]:.2f} % [{100 * r[f'{c}_low']:.2f}, {100 * r[f'{c}_high']:.2f}]"
            for c in names
        ]
        lines.append(f"| {r['grouping']} | {r['bin']} | {r['n']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _is_field(name: str) -> bool:
    return "rel_l2" in name or "mae" in name


def regime_plot(df: pd.DataFrame) -> Figure:
    """Each error per bin (%) with its interval as error bars: one column per grouping, one row
    for the μ errors and one for the field errors (their scales differ tenfold), n on top."""
    names = error_names(df)
    rows = [
        r for r in ([n for n in names if not _is_field(n)], [n for n in names if _is_field(n)]) if r
    ]
    groupings = list(dict.fromkeys(df["grouping"]))
    fig, axes = plt.subplots(
        len(rows), len(groupings), figsize=(6.5 * len(groupings), 4.2 * len(rows)), squeeze=False
    )
    for row, row_names in zip(axes, rows, strict=True):
        width = 0.8 / len(row_names)
        for ax, grouping in zip(row, groupings, strict=True):
            g = df[df["grouping"] == grouping].reset_index(drop=True)
            pos = np.arange(len(g))
            for i, name in enumerate(row_names):
                y = 100 * g[name].to_numpy()
                yerr = 100 * np.abs(
                    np.stack([g[name] - g[f"{name}_low"], g[f"{name}_high"] - g[name]])
                )
                ax.errorbar(
                    pos + (i - (len(row_names) - 1) / 2) * width,
                    y,
                    yerr=yerr,
                    fmt="o",
                    capsize=3,
                    label=name,
                )
            for p, n in zip(pos, g["n"], strict=True):
                ax.annotate(
                    f"n={n}",
                    (p, 1.0),
                    xycoords=("data", "axes fraction"),
                    xytext=(0, -12),
                    textcoords="offset points",
                    ha="center",
                    fontsize=8,
                )
            ax.set_xticks(pos, g["bin"], rotation=20, fontsize=8)
            ax.set_xlabel(f"{grouping.replace('_', ' ')} (quantile bin)")
            ax.set_ylabel("error [%]  (bars: 95 % interval)")
            ax.set_title(f"errors by {grouping.replace('_', ' ')}")
            ax.set_ylim(0, 1.35 * ax.get_ylim()[1])  # headroom for the n labels and legend
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, ncol=min(3, len(row_names)), loc="upper left")
    fig.tight_layout()
    return fig
