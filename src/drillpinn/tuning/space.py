"""The search space of the Optuna sweep and the objective it minimises.

The space is the `tune` section of params.yaml (`TuneConfig`), in three groups of `train` keys:

    log_uniform   float in [low, high], sampled log-uniformly      lr, w_l2, w_data, w_pde, w_bc
    int_range     integer in [low, high], sampled uniformly         n_layers, n_modes, patch_len, …
    choices       categorical                                       balancing, d_model, n_heads, …

A `train` key the space leaves out keeps its params.yaml value. Trial parameters are named like
the `train` keys they set, so a trial's `params` are directly the overrides that
`config.apply_tuned` merges into `train` (reports/tuning/best_params.yaml).

Two rules keep every sampled configuration valid and the search meaningful:

* **Loss weights or adaptive balancing.** `balancing` is drawn first. The four loss weights are
  drawn only in trials with `balancing = none`; with `relobralo` the adaptive weights do that
  job and the w_* keep their params.yaml values (a conditional space, which TPE handles).
* **Heads divide the width.** `n_heads` and `d_model` are categorical and the config loader
  refuses any pair of choices (or a choice and the fixed `train` value) where the head count does
  not divide `d_model`, so no trial can draw an invalid attention layout.

Objective (lower is better): `metrics.score` of the dual PINN's validation metrics
after its last epoch, the same function the LightningModule logs as `val/score` every
validation epoch (the intermediate values the pruner sees) and the evaluate stage ranks by:

    score = ½ (δμk + δμs) + ½ · ½ (relL2(ω) + relL2(τ))

with δ the mean relative error of μ over the validation wells and relL2 the mean relative L2
error of the state fields (design.md decision 8).
"""

from __future__ import annotations

from typing import Any

from drillpinn.config import TrainConfig, TuneConfig
from drillpinn.metrics import score

WEIGHTS = ("w_l2", "w_data", "w_pde", "w_bc")
OBJECTIVE_KEY = "val/score"  # the metric the pruner watches; objective() recomputes it


def suggest(trial: Any, tune: TuneConfig, base: TrainConfig) -> TrainConfig:
    """The `train` config of one trial: `base` with the space's keys drawn from `trial`.

    Args:
        trial: an `optuna.Trial` (or `optuna.trial.FixedTrial` for a given point).
        tune: the search space.
        base: the `train` section the sweep starts from.
    """
    space = tune.space()
    values: dict[str, Any] = {}
    if "balancing" in space:
        values["balancing"] = trial.suggest_categorical("balancing", space["balancing"][1])
    adaptive = values.get("balancing", base.balancing) != "none"
    for name, (group, spec) in space.items():
        if name == "balancing" or (adaptive and name in WEIGHTS):
            continue
        if group == "log_uniform":
            values[name] = trial.suggest_float(name, spec[0], spec[1], log=True)
        elif group == "int_range":
            values[name] = trial.suggest_int(name, spec[0], spec[1])
        else:
            values[name] = trial.suggest_categorical(name, spec)
    return TrainConfig.model_validate({**base.model_dump(), **values})


def objective(metrics: dict[str, float]) -> float:
    """The value a trial reports: the validation score of its final metrics (lower is better)."""
    return float(score(metrics, "val"))
