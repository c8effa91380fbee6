"""The physics ablation on the shrunk pipeline: variants, intervals, paired differences, reuse."""

from __future__ import annotations

import json

import numpy as np
import pytest

from drillpinn import tracking
from drillpinn.pipeline.ablation import VARIANTS, summarise, variant_config


def test_variants_change_only_what_they_name(shrunk_params):
    base = shrunk_params.train
    for name, change in VARIANTS.items():
        cfg = variant_config(base, name, seed=7, epochs=3)
        assert cfg.seed == 7 and cfg.epochs == 3
        diff = {k for k, v in cfg.model_dump().items() if v != base.model_dump()[k]}
        assert diff <= {"seed", "epochs", *change}, (name, diff)
    assert variant_config(base, "no_physics", 1, 1).w_pde == 0.0
    assert variant_config(base, "detached", 1, 1).physics_to_param_net is False
    with pytest.raises(ValueError, match="unknown ablation variant 'nope'"):
        variant_config(base, "nope", 1, 1)


def test_summary_pairs_each_variant_with_default():
    rng = np.random.default_rng(0)
    n = 60
    base = rng.uniform(0.01, 0.03, n)

    def run(shift):
        terms = (rng.uniform(1, 2, n), rng.uniform(10, 20, n))
        return {
            "mu_k_rel_err": base + shift,
            "mu_s_rel_err": base,
            "omega_rel_l2": terms,
            "tau_rel_l2": terms,
        }

    out = summarise(
        {"default": [run(0.0), run(0.0)], "no_physics": [run(0.01), run(0.01)]}, n_boot=500
    )
    d = out["no_physics"]["mu_k_rel_err"]["vs_default"]
    assert d["estimate"] == pytest.approx(0.01) and d["is_significant"]
    assert d["verdict"] == "default better"
    same = out["no_physics"]["mu_s_rel_err"]["vs_default"]
    assert same["estimate"] == 0.0 and same["verdict"] == "no significant difference"
    assert "vs_default" not in out["default"]["mu_k_rel_err"]
    assert out["default"]["mu_k_rel_err"]["per_seed"] == pytest.approx([base.mean()] * 2)


@pytest.mark.slow
def test_ablate_writes_tables_and_reuses_runs(shrunk_params, shrunk_data, tmp_path, monkeypatch):
    from drillpinn.pipeline.ablation import ablate
    from drillpinn.training import fit as fit_module

    data, split = shrunk_data
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    tracking.configure(uri, tmp_path)
    out = tmp_path / "ablation"
    asked = ("default", "param_net_only", "coupled", "detached")
    with tracking.tracked_run("ablation"):
        summary = ablate(shrunk_params, data, split, out, uri, 1, 2, asked, progress=False)
    # the variant equal to the default is not trained twice
    same = "detached" if not shrunk_params.train.physics_to_param_net else "coupled"
    assert summary["protocol"]["same_as_default"] == [same]
    variants = tuple(v for v in asked if v != same)
    assert json.loads((out / "ablation.json").read_text()) == summary
    res = summary["results"]
    assert set(res) == set(variants)
    assert summary["protocol"]["n_val"] == 2 and len(summary["protocol"]["seeds"]) == 2
    for key in ("mu_k_rel_err", "mu_s_rel_err", "omega_rel_l2", "tau_rel_l2"):
        s = res["default"][key]
        assert s["low"] <= s["estimate"] <= s["high"] and len(s["per_seed"]) == 2
    assert "omega_rel_l2" not in res["param_net_only"]  # its field is untrained
    assert res["param_net_only"]["mu_k_rel_err"]["vs_default"]["verdict"]
    table = (out / "ablation.md").read_text()
    assert "| **param_net_only** |" in table and "Δ vs default" in table
    assert (out / "ablation.png").read_bytes()[:4] == b"\x89PNG"

    def no_training(*args, **kwargs):
        raise AssertionError("a finished ablation run was trained again")

    monkeypatch.setattr(fit_module, "fit", no_training)
    with tracking.tracked_run("ablation again"):
        again = ablate(shrunk_params, data, split, out, uri, 1, 2, asked, progress=False)
    assert again == summary
