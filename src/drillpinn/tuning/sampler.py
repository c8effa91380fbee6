"""Seeded TPE that stays seeded when several workers share one study.

A plain `TPESampler(seed=s)` in each of two workers started together draws the same random
start-up points, so half the start-up trials are duplicates. `TrialSeededTPESampler` builds a
fresh TPE sampler for each trial, seeded by (seed, trial number): the number is unique in the
study (the storage assigns it atomically), so every trial draws its own points; one worker
repeats a study exactly; TPE itself keeps no state between trials but its random stream (it
reads the finished trials from the storage each time). `constant_liar` makes workers avoid the
region of each other's running trials.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from optuna.distributions import BaseDistribution
from optuna.samplers import BaseSampler, TPESampler
from optuna.study import Study
from optuna.trial import FrozenTrial, TrialState


def trial_seed(seed: int, number: int) -> int:
    return (seed * 1_000_003 + number) % 2**32


class TrialSeededTPESampler(BaseSampler):
    """TPE with a random stream seeded by (`seed`, trial number); kwargs go to TPESampler."""

    def __init__(self, seed: int, **tpe_kwargs: Any):
        self.seed = seed
        self._kwargs = {"constant_liar": True, **tpe_kwargs}
        self._tpe = TPESampler(seed=seed, **self._kwargs)

    def before_trial(self, study: Study, trial: FrozenTrial) -> None:
        self._tpe = TPESampler(seed=trial_seed(self.seed, trial.number), **self._kwargs)
        self._tpe.before_trial(study, trial)

    def infer_relative_search_space(
        self, study: Study, trial: FrozenTrial
    ) -> dict[str, BaseDistribution]:
        return self._tpe.infer_relative_search_space(study, trial)

    def sample_relative(
        self, study: Study, trial: FrozenTrial, search_space: dict[str, BaseDistribution]
    ) -> dict[str, Any]:
        return self._tpe.sample_relative(study, trial, search_space)

    def sample_independent(
        self,
        study: Study,
        trial: FrozenTrial,
        param_name: str,
        param_distribution: BaseDistribution,
    ) -> Any:
        return self._tpe.sample_independent(study, trial, param_name, param_distribution)

    def after_trial(
        self,
        study: Study,
        trial: FrozenTrial,
        state: TrialState,
        values: Sequence[float] | None,
    ) -> None:
        self._tpe.after_trial(study, trial, state, values)

    def reseed_rng(self) -> None:
        self._tpe.reseed_rng()
