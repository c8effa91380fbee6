"""Bootstrap intervals over wells for every reported error, and paired comparisons of estimators.

The unit of resampling is the well: wells are simulated independently, whereas the (t, x) samples
of one well are strongly correlated. Intervals are percentile bootstraps. The field relative L2 of
`metrics.field_metrics` is pooled over wells, sqrt(Σ_i sq_err_i / Σ_i sq_ref_i), so its bootstrap
resamples wells and recomputes the pooled ratio rather than averaging per-well ratios.

numpy only, pure functions; randomness comes from an int seed or a `numpy.random.Generator`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

Seed = int | np.random.Generator
# One error of one estimator over a set of wells, as evaluate and the ablation hold it: (well,)
# values whose mean is the error, or a pair ((well,) Σ(ŝ − s)², (well,) Σ s²) pooled into a
# relative L2.
PerWell = np.ndarray | tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True)
class Interval:
    """A point estimate with its bootstrap interval over `n` wells at confidence `level`."""

    estimate: float
    low: float
    high: float
    n: int
    level: float = 0.95

    def as_dict(self) -> dict[str, float]:
        """Plain floats and ints, ready for JSON."""
        return asdict(self)


@dataclass(frozen=True)
class Difference(Interval):
    """mean(a − b) over wells with a paired bootstrap interval."""

    @property
    def is_significant(self) -> bool:
        """True when the interval excludes zero."""
        return self.low > 0.0 or self.high < 0.0

    def verdict(self, name_a: str, name_b: str, lower_is_better: bool = True) -> str:
        """'<name_a> better', '<name_b> better' or 'no significant difference'."""
        if not self.is_significant:
            return "no significant difference"
        a_lower = self.high < 0.0
        return f"{name_a} better" if a_lower == lower_is_better else f"{name_b} better"

    def as_dict(self) -> dict[str, float]:
        return {**super().as_dict(), "is_significant": self.is_significant}


def _check_wells(name: str, x: np.ndarray, ndim: int) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim != ndim or x.shape[0] == 0 or x.size == 0:
        raise ValueError(
            f"{name} must be a non-empty {ndim}-D array (well, …), got shape {x.shape}"
        )
    if not np.isfinite(x).all():
        raise ValueError(f"{name} of shape {x.shape} contains non-finite values")
    return x


def _check_pair(names: tuple[str, str], a, b, ndim: int) -> tuple[np.ndarray, np.ndarray]:
    a, b = _check_wells(names[0], a, ndim), _check_wells(names[1], b, ndim)
    if a.shape != b.shape:
        raise ValueError(f"{names[0]} and {names[1]} differ in shape: {a.shape} vs {b.shape}")
    return a, b


def per_well_mu_errors(true: np.ndarray, pred: np.ndarray) -> np.ndarray:
    """Relative errors |μ̂ − μ| / μ per well.

    Args:
        true, pred: (well, 2) friction coefficients (μk, μs), dimensionless.

    Returns:
        (well, 2) relative errors (fractions); their column means are `metrics.mu_metrics`'
        `mu_k_rel_err`, `mu_s_rel_err`.
    """
    true, pred = _check_pair(("true", "pred"), true, pred, 2)
    if true.shape[1] != 2:
        raise ValueError(f"true and pred must have shape (well, 2), got {true.shape}")
    return np.abs(pred - true) / true


def per_well_field_terms(true: np.ndarray, pred: np.ndarray) -> dict[str, np.ndarray]:
    """Per-well pieces of `metrics.field_metrics` for one field, so wells can be resampled.

    Args:
        true, pred: (well, time, depth) one field in physical units.

    Returns:
        Arrays of shape (well,) under keys `sq_err` Σ(ŝ − s)², `sq_ref` Σ s² and `abs_err_mean`
        mean |ŝ − s| over each well's grid, and the same with suffix `_surface` (depth index 0)
        and `_bit` (last depth). Pooled rel L2 = sqrt(Σ sq_err / Σ sq_ref); the MAE is the mean
        of `abs_err_mean` (every well has the same grid).
    """
    true, pred = _check_pair(("true", "pred"), true, pred, 3)
    out = {}
    for part, sl in (("", slice(None)), ("_surface", slice(0, 1)), ("_bit", slice(-1, None))):
        s, diff = true[:, :, sl], pred[:, :, sl] - true[:, :, sl]
        out[f"sq_err{part}"] = (diff**2).sum(axis=(1, 2))
        out[f"sq_ref{part}"] = (s**2).sum(axis=(1, 2))
        out[f"abs_err_mean{part}"] = np.abs(diff).mean(axis=(1, 2))
    return out


def _resample_index(n: int, n_boot: int, seed: Seed) -> np.ndarray:
    if n_boot < 1:
        raise ValueError(f"n_boot must be >= 1, got {n_boot}")
    return np.random.default_rng(seed).integers(0, n, size=(n_boot, n))  # (boot, well)


def _interval(cls, estimate: float, stats: np.ndarray, n: int, level: float):
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1), got {level}")
    low, high = np.quantile(stats, [(1 - level) / 2, (1 + level) / 2])
    return cls(float(estimate), float(low), float(high), int(n), float(level))


def bootstrap_mean(
    values: np.ndarray, n_boot: int = 2000, seed: Seed = 0, level: float = 0.95
) -> Interval:
    """Mean over wells with a percentile bootstrap interval.

    Args:
        values: (well,) one error per well.
        n_boot: number of resamples. seed: int or Generator. level: confidence level.
    """
    values = _check_wells("values", values, 1)
    idx = _resample_index(len(values), n_boot, seed)
    return _interval(Interval, values.mean(), values[idx].mean(axis=1), len(values), level)


def _pooled(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    # a reference of zero energy (e.g. only wells whose bit never turns) gives 0, as field_metrics
    ratio = np.divide(num, den, out=np.zeros_like(num), where=den > 0)
    return np.sqrt(ratio)


def bootstrap_pooled_ratio(
    num: np.ndarray, den: np.ndarray, n_boot: int = 2000, seed: Seed = 0, level: float = 0.95
) -> Interval:
    """sqrt(Σ num / Σ den) over wells (the pooled field relative L2) with a bootstrap interval.

    Args:
        num: (well,) Σ(ŝ − s)² per well. den: (well,) Σ s² per well.
        n_boot: number of resamples. seed: int or Generator. level: confidence level.
    """
    num, den = _check_pair(("num", "den"), num, den, 1)
    idx = _resample_index(len(num), n_boot, seed)
    estimate = _pooled(np.array(num.sum()), np.array(den.sum()))
    stats = _pooled(num[idx].sum(axis=1), den[idx].sum(axis=1))
    return _interval(Interval, estimate, stats, len(num), level)


def paired_difference(
    a: np.ndarray, b: np.ndarray, n_boot: int = 2000, seed: Seed = 0, level: float = 0.95
) -> Difference:
    """mean(a − b) over wells, the same resampled wells for both (a paired bootstrap).

    Args:
        a, b: (well,) the same error of two estimators on the same wells, in the same order.
        n_boot: number of resamples. seed: int or Generator. level: confidence level.
    """
    a, b = _check_pair(("a", "b"), a, b, 1)
    d = a - b
    idx = _resample_index(len(d), n_boot, seed)
    return _interval(Difference, d.mean(), d[idx].mean(axis=1), len(d), level)


def bootstrap(values: PerWell, n_boot: int = 2000, seed: Seed = 0, level: float = 0.95) -> Interval:
    """`bootstrap_mean` of per-well values, or `bootstrap_pooled_ratio` of a (num, den) pair."""
    if isinstance(values, tuple):
        return bootstrap_pooled_ratio(*values, n_boot=n_boot, seed=seed, level=level)
    return bootstrap_mean(values, n_boot=n_boot, seed=seed, level=level)


def point(values: PerWell) -> float:
    """The error itself: the mean of per-well values, or the pooled ratio of a pair."""
    if isinstance(values, tuple):
        return float(_pooled(np.array(values[0].sum()), np.array(values[1].sum())))
    return float(np.mean(values))


def per_well_values(values: PerWell) -> np.ndarray:
    """(well,) values to pair between estimators: a pair becomes each well's own relative L2."""
    if not isinstance(values, tuple):
        return values
    num, den = values
    return np.sqrt(num / np.where(den > 0, den, 1.0))
