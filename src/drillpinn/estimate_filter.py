"""The model-based methods of `drillpinn estimate`: the ensemble Kalman filter of
`drillpinn.assimilation` run on the window the network reads.

- `assimilation`: the filter from its own prior (docs/assimilation.md);
- `hybrid`: the filter started from the network's (μk, μs), with a relative 1σ spread of
  `PRIOR_REL_STD` by default: the dual PINN's validation mean relative errors (2.3 % for μk,
  8.8 % for μs) rounded up and taken as its spread.

The filter simulates the string of the simulate defaults (the reference variant, 1000 cells,
ω_c = 1.5 rad/s: what the estimator's training data were simulated with unless params.yaml said
otherwise; the estimator file does not store them) on the survey stored in the estimator's
envelope. Its fields come on the network's grid (the label times × `n_depths` depths), so the
driller's quantities, the `.npz` and the plot are made from them as from the network's.

The assimilation package (numba, the typed params.yaml) is imported only inside
`assimilate_window`: the default network method never loads it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from drillpinn.errors import InputError
from drillpinn.estimate import Estimate, Window
from drillpinn.sim.params import NumericsParams, StringParams

if TYPE_CHECKING:
    from collections.abc import Callable

    from drillpinn.assimilation import EnKFSettings, MuPrior
    from drillpinn.sim.well import WellProfile

METHODS = ("network", "assimilation", "hybrid")
FILTER_METHODS = ("assimilation", "hybrid")
# (μk, μs): the dual PINN's validation mean relative errors 2.3 % and 8.8 %, taken as 1σ
PRIOR_REL_STD = (0.03, 0.11)
SPREAD_MEANING = (
    "ensemble std of the filter's members after the last analysis: a spread, not a calibrated "
    "interval (it is smaller than the filter's error on validation wells, docs/assimilation.md)"
)


@dataclass(frozen=True)
class FilterString:
    """The string the filter simulates. It offers what `assimilate` reads of a simulate config
    (`string_params()`, `well`, `omega_c`), without the dataset's ranges and seed, which a
    single record has none of.

    Attributes:
        well: the survey (the estimator's envelope: that of the training wells).
        variant, n_cells, omega_c: the simulate defaults (params.yaml: reference, 1000, 1.5).
    """

    well: WellProfile
    variant: str = "reference"
    n_cells: int = field(default_factory=lambda: NumericsParams().n_cells)
    omega_c: float = field(default_factory=lambda: StringParams().omega_c)

    def string_params(self) -> StringParams:
        return StringParams.for_variant(
            self.variant, omega_c=self.omega_c, numerics=NumericsParams(n_cells=self.n_cells)
        )

    def describe(self) -> dict[str, Any]:
        return {
            "variant": self.variant,
            "n_cells": self.n_cells,
            "omega_c_rad_per_s": self.omega_c,
            "well": self.well.name,
        }


@dataclass(frozen=True)
class FilterEstimate:
    """The filter's estimate on the network's grid, its spread and what it cost.

    Attributes:
        estimate: the ensemble-mean (μk, μs) and fields (time, depth), as the network's.
        mu_std: ensemble std of (μk, μs) after the last analysis (a spread, not an interval).
        cost_s: wall time of the filter [s].
        info: the settings, seed, string and prior, for the JSON.
    """

    estimate: Estimate
    mu_std: tuple[float, float]
    cost_s: float
    info: dict[str, Any]

    def spread(self) -> dict[str, Any]:
        return {"mu_k": self.mu_std[0], "mu_s": self.mu_std[1], "meaning": SPREAD_MEANING}


def filter_settings(n_members: int | None = None) -> EnKFSettings:
    """The filter's settings of docs/assimilation.md, with `n_members` members if given."""
    from drillpinn.assimilation import EnKFSettings

    return EnKFSettings() if n_members is None else EnKFSettings(n_members=n_members)


def check_prior_rel_std(rel: tuple[float, float] | list[float]) -> tuple[float, float]:
    """The hybrid's relative prior std of (μk, μs), each in (0, 1].

    Raises:
        InputError: naming the bad value.
    """
    if len(rel) != 2:
        raise InputError(f"the prior's relative std needs 2 values (μk, μs), got {len(rel)}")
    for name, value in zip(("μk", "μs"), rel, strict=True):
        if not (math.isfinite(value) and 0 < value <= 1):
            raise InputError(
                f"the prior's relative std of {name} is {value:g}; allowed: 0 < value <= 1"
            )
    return float(rel[0]), float(rel[1])


def hybrid_prior(mu_k: float, mu_s: float, rel: tuple[float, float] = PRIOR_REL_STD) -> MuPrior:
    """The filter's prior around the network's (μk, μs): std = rel · μ.

    Raises:
        InputError: a relative std outside (0, 1], or a network estimate outside 0 < μk < μs
            (the filter's parameters cannot represent it).
    """
    from drillpinn.assimilation import MuPrior

    rel = check_prior_rel_std(rel)
    if not (0 < mu_k < mu_s):
        raise InputError(
            f"the network's estimate μk = {mu_k:.4g}, μs = {mu_s:.4g} violates 0 < μk < μs, so "
            "the hybrid cannot start from it; use --method assimilation"
        )
    mean = np.array([[mu_k, mu_s]])
    return MuPrior(mean=mean, std=mean * np.array(rel))


def label_offsets(t_hat: np.ndarray, duration: float, dt: float = 0.01) -> np.ndarray:
    """Times t/T of the field grid as seconds from the window's start, on the simulator's
    `dt` steps (the filter samples its fields there); the last is the window's end."""
    steps = np.rint(np.asarray(t_hat, dtype=float) * duration / dt)
    return steps * dt


def assimilate_window(
    window: Window,
    length: float,
    string: FilterString,
    t_hat: np.ndarray,
    n_depths: int,
    *,
    seed: int = 0,
    settings: EnKFSettings | None = None,
    prior: MuPrior | None = None,
    on_progress: Callable[[float], None] | None = None,
) -> FilterEstimate:
    """Run the filter on `window` and return its estimate on the grid t_hat × n_depths.

    Args:
        window: the network's input (`estimate.select_window`), evenly sampled on a multiple of
            the simulator's 0.01-s step (20 Hz for the default model).
        length: L [m]. string: the filter's string and survey.
        t_hat: (time,) field times t/T in [0, 1] (`estimate.field_times`); n_depths: depths 0 … L.
        seed: seeds every draw of the filter (the same seed, the same numbers).
        settings: the filter's settings (default `EnKFSettings()`); prior: e.g. `hybrid_prior`.
        on_progress: called with the fraction of the window assimilated.

    Raises:
        InputError: a window the filter cannot step (interval not a multiple of 0.01 s), or
            what `assimilate` refuses.
    """
    from drillpinn.assimilation import EnKFSettings, assimilate

    settings = EnKFSettings() if settings is None else settings
    dt = string.string_params().numerics.dt_out
    t_rel = window.t - window.t[0]
    interval = float(t_rel[1] - t_rel[0])
    if abs(interval / dt - round(interval / dt)) > 1e-6 or round(interval / dt) < 1:
        raise InputError(
            f"the window's sample interval {interval:g} s is not a multiple of the simulator's "
            f"{dt:g}-s step; the filter cannot assimilate it"
        )
    duration = float(t_rel[-1])
    t_label = label_offsets(t_hat, duration, dt)
    x = np.linspace(0.0, float(length), n_depths)
    res = assimilate(
        window.surface[None],
        t_rel,
        np.array([float(length)]),
        string,  # type: ignore[arg-type]  # offers what assimilate reads of a SimulateConfig
        settings,
        seed,
        t_label=t_label,
        x_label=x[None],
        prior=prior,
        on_progress=on_progress,
    )
    mu_k, mu_s = (float(v) for v in res.mu[0])
    estimate = Estimate(
        mu_k,
        mu_s,
        window.t_start + t_label,
        x,
        res.omega[0].astype(np.float64),
        res.tau[0].astype(np.float64),
    )
    info = {
        "seed": int(seed),
        "settings": asdict(settings),
        "string": string.describe(),
        "prior": _describe_prior(prior, settings),
        "n_analyses": int(res.t_update.size),
    }
    mu_std = (float(res.mu_std[0, 0]), float(res.mu_std[0, 1]))
    return FilterEstimate(estimate, mu_std, float(res.cost_s), info)


def _describe_prior(prior: MuPrior | None, settings: EnKFSettings) -> dict[str, Any]:
    if prior is None:
        return {
            "kind": "default",
            "mu_s_median": settings.prior_mu_s,
            "log_mu_s_std": settings.prior_log_mu_s_std,
            "ratio_median": settings.prior_ratio,
            "logit_ratio_std": settings.prior_logit_ratio_std,
        }
    mean = np.asarray(prior.mean, dtype=float).reshape(2)
    std = np.asarray(prior.std, dtype=float).reshape(2)
    return {
        "kind": "network",
        "mu_k": float(mean[0]),
        "mu_s": float(mean[1]),
        "mu_k_std": float(std[0]),
        "mu_s_std": float(std[1]),
        "rel_std": [float(std[0] / mean[0]), float(std[1] / mean[1])],
    }


def filter_warnings(fe: FilterEstimate, window: Window, omega_c: float) -> list[str]:
    """A warning when the window holds no information on μs for the filter: its bit never
    sticks and the window does not start from rest (docs/assimilation.md, where it fails)."""
    est = fe.estimate
    if est.omega is None or window.surface[0, 0] <= 0.1 * omega_c:
        return []
    if np.any(np.abs(est.omega[:, -1]) < omega_c):
        return []
    return [
        "the filter's bit never sticks in this window and the window does not start from rest: "
        "μs is hardly observed and stays near its prior"
    ]
