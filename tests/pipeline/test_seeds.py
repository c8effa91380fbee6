"""`drillpinn evaluate --seeds N`: the aggregate by hand, and two seeds on the shrunk pipeline."""

from __future__ import annotations

import json

import pytest

from drillpinn import tracking


def test_seed_aggregate_by_hand():
    from drillpinn.pipeline.seeds import aggregate

    runs = [
        {"dual_pinn": {"mu_k_rel_err": 0.02}, "cnn": {"mu_k_rel_err": 0.05}},
        {"dual_pinn": {"mu_k_rel_err": 0.04}, "cnn": {"mu_k_rel_err": 0.07}},
    ]
    out = aggregate(runs)
    assert out["dual_pinn"]["mu_k_rel_err"] == pytest.approx({"mean": 0.03, "std": 0.01, "n": 2})
    assert "mu_s_rel_err" not in out["dual_pinn"] and out["replay"] == {}


def test_summary_holds_the_suites_every_seed_has():
    from drillpinn.pipeline.seeds import summarise, summary_markdown

    def metrics(mu_k):
        return {"dual_pinn": {"mu_k_rel_err": mu_k, "tau_rel_l2_surface": 0.01}}

    runs = [metrics(0.05), metrics(0.07)]
    suite_runs = [
        {"paper": metrics(0.02), "rpm_40": metrics(0.03)},
        {"paper": metrics(0.04)},  # the second seed never saw rpm_40: not averaged
    ]
    summary = summarise([42, 43], runs, suite_runs)
    assert list(summary["suites"]) == ["paper"]
    paper = summary["suites"]["paper"]
    assert paper["metrics"]["dual_pinn"]["mu_k_rel_err"] == pytest.approx(
        {"mean": 0.03, "std": 0.01, "n": 2}
    )
    assert [r["dual_pinn"]["mu_k_rel_err"] for r in paper["per_seed"]] == [0.02, 0.04]
    assert summary["metrics"]["dual_pinn"]["mu_k_rel_err"]["mean"] == pytest.approx(0.06)
    table = summary_markdown(summary)
    head, suite = table.split("## Suite `paper`")
    assert "| 6.00 % ± 1.00 % | 5.00 % | 7.00 % |" in head
    assert "| 3.00 % ± 1.00 % | 2.00 % | 4.00 % |" in suite
    assert "τ relative L2, surface" in suite
    assert "unseen_shapes" not in table and "rpm_40" not in table
    assert "suites" not in summarise([42], runs[:1], [])


@pytest.mark.slow
def test_evaluate_two_seeds_on_shrunk_pipeline(
    shrunk_params,
    shrunk_data,
    shrunk_test_set,
    shrunk_calibration_set,
    shrunk_suites,
    tmp_path,
    monkeypatch,
):
    from drillpinn.pipeline import stage
    from drillpinn.pipeline.seeds import evaluate_seeds, format_summary

    threads = []
    pin = stage.set_threads
    monkeypatch.setattr(stage, "set_threads", lambda n: threads.append(n) or pin(n))
    data, split = shrunk_data
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    tracking.configure(uri, tmp_path)

    def two_seeds():
        return evaluate_seeds(
            shrunk_params,
            2,
            data,
            shrunk_test_set,
            split,
            tmp_path / "seeds",
            uri,
            progress=False,
            calibration_dir=shrunk_calibration_set,
            suites_dir=shrunk_suites,
        )

    with tracking.tracked_run("seeds"):
        summary = two_seeds()
    assert summary["seeds"] == [shrunk_params.train.seed, shrunk_params.train.seed + 1]
    assert threads == [shrunk_params.train.num_threads]  # the stages' count, before any work
    stat = summary["metrics"]["dual_pinn"]["mu_k_rel_err"]
    assert stat["n"] == 2 and stat["std"] > 0  # two seeds, two different models
    assert json.loads((tmp_path / "seeds" / "seeds.json").read_text()) == summary
    assert "dual_pinn" in format_summary(summary)
    paper = summary["suites"]["paper"]["metrics"]
    assert (
        paper["dual_pinn"]["mu_k_rel_err"]["n"] == 2 and paper["pinn_cnn"]["mu_s_rel_err"]["n"] == 2
    )
    assert paper["dual_pinn"]["mu_k_rel_err"] != stat  # the suite's wells, not the test wells'
    per_seed = [r["dual_pinn"]["mu_k_rel_err"] for r in summary["per_seed"]]
    assert stat["mean"] == pytest.approx(sum(per_seed) / 2)
    table = (tmp_path / "seeds" / "seeds.md").read_text()
    row = next(
        line for line in table.splitlines() if "| dual_pinn | μk mean relative error" in line
    )
    assert f"{100 * per_seed[0]:.2f} %" in row and f"{100 * per_seed[1]:.2f} %" in row
    assert row.rstrip().endswith("| 2.30 % |")  # the paper's value
    assert (tmp_path / "seeds" / "seeds.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    # A repeated (or interrupted and restarted) run re-evaluates the finished seeds without
    # training them again, and a changed training config is not mistaken for a finished one.
    from drillpinn.training import fit as fit_module

    def no_training(*args, **kwargs):
        raise AssertionError("a finished seed was trained again")

    monkeypatch.setattr(fit_module, "fit", no_training)
    with tracking.tracked_run("seeds again"):
        again = two_seeds()
    assert again == summary
    seed_dir = tmp_path / "seeds" / f"seed_{shrunk_params.train.seed}" / "models"
    changed = shrunk_params.train.model_copy(update={"lr": shrunk_params.train.lr / 2})
    assert fit_module.is_trained(shrunk_params.train, data, split, seed_dir)
    assert not fit_module.is_trained(changed, data, split, seed_dir)


def test_missing_suites_are_refused_before_any_training(shrunk_params, tmp_path, monkeypatch):
    from drillpinn.errors import InputError
    from drillpinn.pipeline.evaluate import suite_dirs
    from drillpinn.pipeline.seeds import evaluate_seeds
    from drillpinn.suites import suite_names
    from drillpinn.training import fit as fit_module

    assert suite_dirs(shrunk_params, None) is None
    names = suite_names(shrunk_params)
    (tmp_path / "suites" / names[0]).mkdir(parents=True)
    (tmp_path / "suites" / names[0] / "manifest.parquet").write_bytes(b"")
    with pytest.raises(InputError, match=f"the suites {', '.join(names[1:])} are missing"):
        suite_dirs(shrunk_params, tmp_path / "suites")

    def no_training(*args, **kwargs):
        raise AssertionError("trained before the suites were checked")

    monkeypatch.setattr(fit_module, "fit", no_training)
    with pytest.raises(InputError, match="are missing from"):
        evaluate_seeds(
            shrunk_params,
            2,
            tmp_path / "sim",
            tmp_path / "test",
            tmp_path / "split",
            tmp_path / "seeds",
            "sqlite:///unused.db",
            calibration_dir=tmp_path / "calibration",
            suites_dir=tmp_path / "suites",
        )
    assert not (tmp_path / "seeds").exists()  # nothing written
