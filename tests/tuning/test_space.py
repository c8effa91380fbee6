"""The search space: every sampled configuration lies in its ranges and is a valid TrainConfig."""

from __future__ import annotations

import json
import math

import optuna
import pytest
from optuna.trial import FixedTrial

from drillpinn.config import load_params
from drillpinn.metrics import score
from drillpinn.tuning.sampler import TrialSeededTPESampler
from drillpinn.tuning.space import WEIGHTS, objective, suggest

ROOT_PARAMS = load_params()  # the real space of params.yaml


def _check(cfg, params, trial_params):
    tune, base = params.tune, params.train
    for name, (group, spec) in tune.space().items():
        value = getattr(cfg, name)
        if name in WEIGHTS and cfg.balancing != "none":
            assert name not in trial_params and value == getattr(base, name)
        elif group == "choices":
            assert value in spec
        else:
            assert spec[0] <= value <= spec[1], (name, value)
            assert isinstance(value, float if group == "log_uniform" else int)
    assert cfg.d_model % cfg.n_heads == 0
    untouched = set(type(base).model_fields) - set(tune.space())
    assert {k: getattr(cfg, k) for k in untouched} == {k: getattr(base, k) for k in untouched}
    assert set(trial_params) <= set(tune.space())


@pytest.mark.parametrize(("kind", "n"), [("random", 200), ("tpe", 30)])
def test_sampled_configs_respect_the_space(kind, n):
    params = ROOT_PARAMS
    sampler = (
        optuna.samplers.RandomSampler(seed=0)
        if kind == "random"
        else TrialSeededTPESampler(0, n_startup_trials=5)
    )
    study = optuna.create_study(sampler=sampler)
    seen = {"balancing": set(), "d_model": set(), "n_heads": set()}
    for i in range(n):
        trial = study.ask()
        cfg = suggest(trial, params.tune, params.train)
        _check(cfg, params, trial.params)
        for key in seen:
            seen[key].add(getattr(cfg, key))
        study.tell(trial, float(i % 7))
    assert seen["balancing"] == {"none", "relobralo"}
    assert len(seen["d_model"]) > 1 and len(seen["n_heads"]) > 1


def test_log_uniform_is_log_scaled():
    params = ROOT_PARAMS
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=1))
    lrs = [suggest(study.ask(), params.tune, params.train).lr for _ in range(400)]
    low, high = params.tune.log_uniform.lr
    geometric_mid = math.sqrt(low * high)
    below = sum(lr < geometric_mid for lr in lrs) / len(lrs)
    assert 0.4 < below < 0.6  # uniform in log: half below the geometric midpoint


def test_fixed_trial_gives_exactly_its_point():
    params = ROOT_PARAMS
    point = {
        "balancing": "none",
        "lr": 2e-4,
        "lr_state": 8e-3,
        "w_l2": 1.5,
        "w_data": 0.5,
        "w_pde": 0.05,
        "w_bc": 0.2,
        "n_layers": 3,
        "d_model": 128,
        "n_heads": 4,
        "patch_len": 40,
        "n_basis": 24,
        "knots_per_patch": 2,
        "n_collocation": 256,
    }
    cfg = suggest(FixedTrial(point), params.tune, params.train)
    assert {k: getattr(cfg, k) for k in point} == point
    # with adaptive balancing the loss weights are not drawn: they keep params.yaml's values
    adaptive = {k: v for k, v in point.items() if k not in WEIGHTS} | {"balancing": "relobralo"}
    cfg = suggest(FixedTrial(adaptive), params.tune, params.train)
    assert cfg.balancing == "relobralo"
    assert [getattr(cfg, w) for w in WEIGHTS] == [getattr(params.train, w) for w in WEIGHTS]


def test_sampler_is_seeded_per_trial_number():
    """Same seed and trial number → same point; workers sharing a study get distinct points."""

    def first_points(seed, n):
        study = optuna.create_study(sampler=TrialSeededTPESampler(seed))
        trials = [study.ask() for _ in range(n)]  # like n workers each holding a running trial
        return [suggest(t, ROOT_PARAMS.tune, ROOT_PARAMS.train).model_dump() for t in trials]

    a, b = first_points(3, 3), first_points(3, 3)
    assert a == b
    assert len({json.dumps(p, sort_keys=True) for p in a}) == 3
    assert first_points(4, 1) != a[:1]


def test_objective_is_the_validation_score():
    metrics = {
        "val/mu_k_rel_err": 0.1,
        "val/mu_s_rel_err": 0.3,
        "val/omega_rel_l2": 0.2,
        "val/tau_rel_l2": 0.4,
    }
    assert objective(metrics) == score(metrics, "val") == pytest.approx(0.2 + 0.5 * 0.3)
