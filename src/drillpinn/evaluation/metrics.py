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


def mu_metrics(true: Any, pred: Any, prefix: str = "val") -> dict[str, float]:
    """Relative error, error std and max error of μk and μs; true/pred (well, 2) physical."""
    out = {}
    for c, name in enumerate(MU_NAMES):
        err = pred[:, c] - true[:, c]
        rel = _abs(err) / true[:, c]
        out[f"{prefix}/{name}_rel_err"] = float(rel.mean())
        # population std (ddof 0) written out: numpy and torch disagree on the default
        out[f"{prefix}/{name}_err_std"] = float(((err - err.mean()) ** 2).mean() ** 0.5)
        out[f"{prefix}/{name}_max_err"] = float(_abs(err).max())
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
    mu = 0.5 * (metrics[f"{prefix}/mu_k_rel_err"] + metrics[f"{prefix}/mu_s_rel_err"])
    fields = [metrics.get(f"{prefix}/omega_rel_l2"), metrics.get(f"{prefix}/tau_rel_l2")]
    fields = [f for f in fields if f is not None]
    return mu + (0.5 * sum(fields) / len(fields) if fields else 0.0)
