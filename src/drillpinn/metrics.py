"""Metrics shared by training, tuning and evaluation (numpy or torch arrays alike).

Definitions (design.md decision 8), over a set of wells:
    relative error of μ      δ(μ) = mean_i |μ̂_i − μ_i| / μ_i       (a fraction; paper: 2.3 %)
    error std                std_i (μ̂_i − μ_i)                    (absolute, paper: 5.2e-3)
    field relative L2        mean_i ‖ŝ_i − s_i‖₂ / ‖s_i‖₂ over each well's (t, x) grid
    field MAE                mean |ŝ − s| in physical units
Keys are `split/quantity` strings, identical in Lightning, MLflow, Optuna and metrics.json.
"""

from __future__ import annotations

from typing import Any

MU_NAMES = ("mu_k", "mu_s")  # column order of μ arrays: (…, 2) = (μk, μs)


def _abs(x: Any) -> Any:
    return x.abs() if hasattr(x, "abs") else abs(x)


def _key(prefix: str, name: str) -> str:
    return f"{prefix}/{name}" if prefix else name


def mu_metrics(true: Any, pred: Any, prefix: str = "val") -> dict[str, float]:
    """Relative error, error std and max error of μk and μs; true/pred (well, 2) physical.

    `prefix` "" gives bare keys (reports/metrics.json nests them under the estimator).
    """
    out = {}
    for c, name in enumerate(MU_NAMES):
        err = pred[:, c] - true[:, c]
        rel = _abs(err) / true[:, c]
        out[_key(prefix, f"{name}_rel_err")] = float(rel.mean())
        # population std (ddof 0) written out: numpy and torch disagree on the default
        out[_key(prefix, f"{name}_err_std")] = float(((err - err.mean()) ** 2).mean() ** 0.5)
        out[_key(prefix, f"{name}_max_err")] = float(_abs(err).max())
    return out


def partitioned_mu_metrics(true: Any, pred: Any, stuck: Any) -> dict[str, float]:
    """Relative errors of μk, μs over the wells whose bit stuck (`stuck` bool (well,)) and
    over the others; a partition with no well gets no key."""
    out = {}
    for mask, tag in ((stuck, "stuck"), (~stuck, "not_stuck")):
        if mask.any():
            for c, name in enumerate(MU_NAMES):
                rel = _abs(pred[mask, c] - true[mask, c]) / true[mask, c]
                out[f"{name}_rel_err_{tag}"] = float(rel.mean())
        out[f"n_{tag}"] = int(mask.sum())
    return out


def field_metrics(true: Any, pred: Any, name: str) -> dict[str, float]:
    """MAE (physical units) and relative L2 of one field (well, time, depth): over the whole
    field, at the surface (first depth) and at the bit (last depth).

    The relative L2 here is pooled over the wells, ‖ŝ − s‖₂ / ‖s‖₂ over all of them: a bit that
    never moves in a well has ‖s‖ = 0 there, which makes a per-well ratio meaningless.
    """
    out = {}
    for part, sl in (("", slice(None)), ("_surface", slice(0, 1)), ("_bit", slice(-1, None))):
        diff = pred[:, :, sl] - true[:, :, sl]
        ref = (true[:, :, sl] ** 2).sum() ** 0.5
        out[f"{name}_rel_l2{part}"] = float((diff**2).sum() ** 0.5 / ref) if ref > 0 else 0.0
        out[f"{name}_mae{part}"] = float(_abs(diff).mean())
    return out


def field_errors(true: Any, pred: Any) -> tuple[Any, Any]:
    """Per-well relative L2 and MAE of fields (well, …): returns arrays of shape (well,)."""
    diff = (pred - true).reshape(len(true), -1)
    ref = true.reshape(len(true), -1)
    sq = (diff * diff).sum(1) ** 0.5
    norm = (ref * ref).sum(1) ** 0.5
    return sq / norm, _abs(diff).mean(1)


def score(metrics: dict[str, float], prefix: str = "val") -> float:
    """One number to rank runs and Optuna trials (lower is better).

    Mean of the two μ relative errors plus half the mean of the two field relative L2 errors;
    the μ terms dominate because friction is the paper's headline result.
    """
    mu = 0.5 * (metrics[_key(prefix, "mu_k_rel_err")] + metrics[_key(prefix, "mu_s_rel_err")])
    fields = [metrics.get(_key(prefix, "omega_rel_l2")), metrics.get(_key(prefix, "tau_rel_l2"))]
    fields = [f for f in fields if f is not None]
    return mu + (0.5 * sum(fields) / len(fields) if fields else 0.0)
