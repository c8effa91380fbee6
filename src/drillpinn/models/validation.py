"""Checks shared by the model config dataclasses.

Every check raises ``ValueError`` whose message starts with ``<ConfigClass>.<field>`` so that a
bad value in ``params.yaml`` can be traced to its key.
"""

from __future__ import annotations

import math


def _is_int(value: object) -> bool:
    # bool is an int subclass; `n_layers: true` in YAML is a mistake, not 1 layer.
    return isinstance(value, int) and not isinstance(value, bool)


def require_int(owner: object, name: str, value: object, low: int, high: int | None = None) -> None:
    """Raise unless ``value`` is an int in ``[low, high]`` (``high`` None: no upper bound)."""
    bound = f"[{low}, {high}]" if high is not None else f">= {low}"
    if not _is_int(value) or value < low or (high is not None and value > high):
        raise ValueError(f"{type(owner).__name__}.{name} must be an int {bound}, got {value!r}")


def require_float(
    owner: object, name: str, value: object, low: float, high: float, *, open_low: bool = False
) -> None:
    """Raise unless ``value`` is a finite number in ``[low, high)`` (``(low, high)`` if open)."""
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value > low if open_low else value >= low) and value < high
    if not ok:
        bracket = "(" if open_low else "["
        raise ValueError(
            f"{type(owner).__name__}.{name} must be a finite number in "
            f"{bracket}{low:g}, {high:g}), got {value!r}"
        )
