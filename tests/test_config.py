"""params.yaml is validated before any work: every bad value names its key."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from drillpinn.config import ConfigError, load_params, parse_params

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def raw() -> dict:
    return yaml.safe_load((ROOT / "params.yaml").read_text())


def test_real_params_load():
    params = load_params(ROOT / "params.yaml")
    sim = params.simulate
    assert sim.n_wells == 1000 and sim.rpm == 60.0 and sim.duration == 100.0
    assert (sim.length_min, sim.length_max) == (1500.0, 6000.0) and sim.survey.mode == "drawn"
    assert tuple(sim.paper_length) == (2500.0, 4000.0) and params.train.physics_inputs
    assert (sim.mu_s_min, sim.mu_s_max, sim.ratio_min, sim.ratio_max) == (0.2, 0.8, 0.3, 0.9)
    assert sim.variant == "reference" and sim.well == "wellB" and sim.surface_rate_hz == 20
    assert params.split.val_fraction == 0.2


@pytest.mark.parametrize(
    ("section", "key", "value", "expected"),
    [
        ("simulate", "n_wells", 0, "simulate.n_wells = 0"),
        ("simulate", "n_wells", 2.5, "simulate.n_wells = 2.5"),
        ("simulate", "n_wells", "ten", "simulate.n_wells = 'ten'"),
        ("simulate", "rpm", -60.0, "simulate.rpm = -60.0"),
        ("simulate", "rpm", float("nan"), "simulate.rpm = nan"),
        ("simulate", "duration", float("inf"), "simulate.duration = inf"),
        ("simulate", "variant", "fixed", "simulate.variant = 'fixed'"),
        ("simulate", "length_min", 100.0, "simulate.length_min = 100.0"),
        ("simulate", "ratio_max", 1.5, "simulate.ratio_max = 1.5"),
        ("simulate", "surface_rate_hz", 30, "surface_rate_hz = 30"),
        ("simulate", "mu_s_min", 0.9, "mu_s_min = 0.9 exceeds mu_s_max"),
        ("simulate", "label_dt", 0.3, "label_dt = 0.3 must divide duration"),
        ("simulate", "duration", 10.005, "duration = 10.005 must be a multiple of 0.01"),
        ("simulate", "well", "J1", "well = 'J1' is unknown"),
        ("split", "val_fraction", 1.0, "split.val_fraction = 1.0"),
        ("split", "seed", -1, "split.seed = -1"),
        ("train", "lr", -0.001, "train.lr = -0.001"),
        ("train", "batch_size", 0, "train.batch_size = 0"),
        ("train", "optimizer", "sgd2", "train.optimizer = 'sgd2'"),
        ("train", "patch_len", 5000, "train.patch_len = 5000 is longer than the surface"),
        ("train", "balancing", "gradnorm", "train.balancing = 'gradnorm'"),
        ("train", "cnn_kernel", 4, "cnn_kernel = 4 must be odd"),
        ("train", "epochs", 0, "train.epochs = 0"),
        ("train", "num_threads", 0, "train.num_threads = 0"),
        ("test", "n_wells", 0, "test.n_wells = 0"),
        ("test", "seed", 2024, "test.seed = 2024 equals simulate.seed"),
        ("suites", "seed", 2024, "suites.seed = 2024 equals simulate.seed"),
        ("suites", "seed", 90210, "suites.seed = 90210 equals test.seed"),
        ("calibration", "seed", 2024, "calibration.seed = 2024 equals simulate.seed"),
        ("calibration", "seed", 90210, "calibration.seed = 90210 equals test.seed"),
        ("calibration", "seed", 31415, "calibration.seed = 31415 equals suites.seed"),
        ("suites", "mid_operation_s", 100.0, "suites.mid_operation_s = 100.0 must exceed"),
        ("suites", "rpm", [], "suites.rpm"),
        ("train", "state_head", "wavelet", "train.state_head = 'wavelet'"),
        ("evaluate", "references", ["cnn"], "evaluate.references"),
        ("simulate", "n_wells", 1, "gives 0 validation wells"),  # #19: once refused only by split
        ("simulate", "n_wells", 2, "gives 0 validation wells"),
        ("evaluate", "bootstrap_resamples", 10, "evaluate.bootstrap_resamples = 10"),
    ],
)
def test_bad_values_name_the_key(raw, section, key, value, expected):
    bad = copy.deepcopy(raw)
    bad[section][key] = value
    with pytest.raises(ConfigError) as err:
        parse_params(bad)
    assert expected in str(err.value)


def test_heads_must_divide_the_width(raw):
    bad = copy.deepcopy(raw)
    width = bad["train"]["d_model"]  # whatever width the defaults hold (tuning moves it)
    heads = next(h for h in range(2, width + 2) if width % h)
    bad["train"]["n_heads"] = heads
    with pytest.raises(ConfigError, match=f"n_heads = {heads} must divide d_model = {width}"):
        parse_params(bad)


@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [
        ("p", 1.5, "train.augment.p = 1.5"),
        ("noise_max", -0.1, "train.augment.noise_max = -0.1"),
        ("gain_max", 1.0, "train.augment.gain_max = 1.0"),
        ("quant_tau", -1.0, "train.augment.quant_tau = -1.0"),
        ("enabled", "yes", "train.augment.enabled = 'yes'"),
        ("rates_hz", [], "train.augment.rates_hz"),
        ("rates_hz", [1, 3], "rates_hz contains 3, which does not divide"),
        ("rates_hz", [40], "rates_hz contains 40, which does not divide"),
    ],
)
def test_bad_augment_values_name_the_key(raw, key, value, expected):
    bad = copy.deepcopy(raw)
    bad["train"]["augment"][key] = value
    with pytest.raises(ConfigError) as err:
        parse_params(bad)
    assert expected in str(err.value)


@pytest.mark.parametrize(
    ("section", "key", "value", "expected"),
    [
        ("field", "window_start_s", [1.5, 1.7], "window_start_s = [1.5, 1.7] holds no whole"),
        ("field", "window_start_s", [1.0, 5000.0], "simulate.field.window_start_s"),
        ("assimilation", "n_wells", 201, "n_wells = 201 exceeds test.n_wells = 200"),
        ("assimilation", "update_s", 0.33, "update_s = 0.33 is not a multiple of the surface"),
        ("assimilation", "n_members", 1, "evaluate.assimilation.n_members = 1"),
        ("assimilation", "inflation", 0.9, "evaluate.assimilation.inflation = 0.9"),
        ("assimilation", "prior_rel_std", [0.2, 0.1], "low = 0.2 exceeds high = 0.1"),
    ],
)
def test_bad_nested_values_name_the_key(raw, section, key, value, expected):
    """The field scenario's window starts (a range with no whole second passed validation and
    then crashed the simulate stage after DVC had removed data/sim) and the filter settings."""
    bad = copy.deepcopy(raw)
    parent = bad["simulate"] if section == "field" else bad["evaluate"]
    parent[section][key] = value
    with pytest.raises(ConfigError) as err:
        parse_params(bad)
    assert expected in str(err.value)


def test_augment_keys_are_required(raw):
    bad = copy.deepcopy(raw)
    del bad["train"]["augment"]["p"]
    with pytest.raises(ConfigError, match=r"train\.augment\.p: missing key"):
        parse_params(bad)


def test_unknown_and_missing_keys(raw):
    bad = copy.deepcopy(raw)
    bad["simulate"]["n_well"] = 10
    del bad["simulate"]["seed"]
    bad["extra"] = {}
    with pytest.raises(ConfigError) as err:
        parse_params(bad)
    msg = str(err.value)
    assert "simulate.n_well: unknown key" in msg
    assert "simulate.seed: missing key" in msg
    assert "extra: unknown key" in msg


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_params(tmp_path / "params.yaml")


def test_duplicate_key_is_refused_with_its_line(tmp_path):
    text = (ROOT / "params.yaml").read_text().replace("  seed: 42\n", "  seed: 42\n  seed: 43\n")
    assert text.count("seed: 43") == 1
    path = tmp_path / "params.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_params(path)
    msg = str(err.value)
    assert "duplicate key 'seed'" in msg and "line" in msg and "\n" not in msg


def test_yaml_syntax_error_is_one_line(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("simulate:\n  seed: [1, 2\n")
    with pytest.raises(ConfigError) as err:
        load_params(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}: not valid YAML (line") and "\n" not in msg


@pytest.mark.parametrize(
    ("where", "key", "value", "expected"),
    [
        ("simulate", "final_inc_deg", [0.0, 100.0], "simulate.survey.drawn.final_inc_deg.1"),
        ("simulate", "kickoff_m", [900.0, 100.0], "low = 900.0 exceeds high = 100.0"),
        ("simulate", "second_p", 1.5, "simulate.survey.drawn.second_p = 1.5"),
        ("suites", "build_deg_per_30m", [0.0, 2.0], "suites.unseen_shapes.survey.build_deg"),
    ],
)
def test_bad_survey_ranges_name_the_key(raw, where, key, value, expected):
    bad = copy.deepcopy(raw)
    ranges = (
        bad["simulate"]["survey"]["drawn"]
        if where == "simulate"
        else bad["suites"]["unseen_shapes"]["survey"]
    )
    ranges[key] = value
    with pytest.raises(ConfigError) as err:
        parse_params(bad)
    assert expected in str(err.value)


def test_the_paper_scenario_is_one_switch(raw):
    """`scenario: paper` puts every well on `well` with L ~ U[paper_length], whatever the
    field scenario's survey mode and length range (issues 14 item 3, 15 item 1)."""
    bad = copy.deepcopy(raw)
    field = parse_params(bad).simulate
    assert field.survey.mode == "drawn" and (field.length_min, field.length_max) == (1500, 6000)
    bad["simulate"]["scenario"] = "paper"
    paper = parse_params(bad).simulate
    assert paper.survey.mode == "well" and paper.well == "wellB"
    assert (paper.length_min, paper.length_max) == (2500.0, 4000.0) == tuple(paper.paper_length)
    assert paper.survey.drawn == field.survey.drawn  # only the mode is set
    bad["simulate"]["survey"]["mode"] = "straight"
    with pytest.raises(ConfigError, match=r"simulate\.survey\.mode"):
        parse_params(bad)


def test_drawn_surveys_must_kick_off_above_the_shortest_string(shrunk_mapping):
    """A string ending above its kick-off is vertical: no friction, no μ (issue 15)."""
    import copy

    from drillpinn.config import ConfigError, parse_params

    raw = copy.deepcopy(shrunk_mapping)
    raw["simulate"]["survey"]["mode"] = "drawn"
    raw["simulate"]["survey"]["drawn"]["kickoff_m"] = [200.0, raw["simulate"]["length_min"]]
    with pytest.raises(ConfigError, match=r"kickoff_m reaches .* not above length_min"):
        parse_params(raw)
    raw = copy.deepcopy(shrunk_mapping)
    raw["suites"]["unseen_shapes"]["survey"]["kickoff_m"] = [50.0, 1600.0]
    with pytest.raises(ConfigError, match="not above the shortest L = 1500 m"):
        parse_params(raw)
