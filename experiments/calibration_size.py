"""How many calibration wells the μ intervals need: the spread of split conformal coverage.

    python experiments/calibration_size.py [N_TEST]

Given its calibration wells, a split-conformal interval's coverage on new windows is itself
random: for n residuals and the equal-tailed ranks of ``drillpinn.intervals`` it is distributed
Beta(k_hi − k_lo, n + 1 − (k_hi − k_lo)) (Vovk 2012, "Conditional validity of inductive
conformal predictors"; Angelopoulos & Bates 2021, "A gentle introduction to conformal
prediction", section 3.2). Prints, per calibration size (wells per regime, two regimes of equal
size), that Beta's standard deviation at 90 %, and by simulation (seed 0) how often a test set
of N_TEST (200) wells then gets a Wilson 95 % interval for its coverage that excludes 90 %
(issue 16's criterion) although the method is exact. Not part of the pipeline; no well is read.
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from drillpinn.intervals import _ranks, wilson

LEVEL = 0.9


def spread(n_per_regime: int, n_test: int, rng: np.random.Generator, draws: int = 20000) -> dict:
    k_lo, k_hi = _ranks(n_per_regime, LEVEL)
    a, b = k_hi - k_lo, n_per_regime + 1 - (k_hi - k_lo)
    sd = math.sqrt(a * b / ((a + b) ** 2 * (a + b + 1)))
    # two regimes, each with its own calibration draw; the test wells split evenly
    cover = rng.beta(a, b, size=(draws, 2))
    hits = rng.binomial(n_test // 2, cover).sum(axis=1)
    misses = 0
    for h in hits:
        low, high = wilson(int(h), n_test)
        misses += not (low <= LEVEL <= high)
    return {
        "calibration_wells": 2 * n_per_regime,
        "coverage_mean": round(a / (a + b), 4),
        "coverage_sd_per_regime_pp": round(100 * sd, 2),
        "coverage_sd_pooled_pp": round(100 * sd / math.sqrt(2), 2),
        "test_interval_excludes_90_pct": round(100 * misses / draws, 1),
    }


def main(argv: list[str]) -> None:
    n_test = int(argv[0]) if argv else 200
    rng = np.random.default_rng(0)
    rows = [spread(n, n_test, rng) for n in (100, 250, 500, 1000)]
    print(json.dumps({"n_test": n_test, "level": LEVEL, "rows": rows}, indent=1))


if __name__ == "__main__":
    main(sys.argv[1:])
