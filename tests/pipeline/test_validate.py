"""The validate stage: the whole params.yaml checked first, a constant stamp when valid."""

from __future__ import annotations

from pathlib import Path

import yaml

from drillpinn.pipeline.validate import STAMP, STAMP_TEXT, main


def test_valid_params_write_the_same_stamp(tmp_path, monkeypatch, shrunk_mapping):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(shrunk_mapping))
    assert main([]) == 0
    assert (tmp_path / STAMP).read_text() == STAMP_TEXT
    shrunk_mapping["evaluate"]["n_example_wells"] = 2  # another valid value ...
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(shrunk_mapping))
    assert main([]) == 0
    assert (tmp_path / STAMP).read_text() == STAMP_TEXT  # ... reruns nothing downstream


def test_refused_value_exits_2_and_keeps_the_old_stamp(
    tmp_path, monkeypatch, shrunk_mapping, capsys
):
    monkeypatch.chdir(tmp_path)
    shrunk_mapping["evaluate"]["latency_repeats"] = 0
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(shrunk_mapping))
    assert main([]) == 2
    err = capsys.readouterr().err
    assert "evaluate.latency_repeats = 0" in err and "Traceback" not in err
    assert not (tmp_path / STAMP).exists()


def test_shipped_params_raise_no_plausibility_warning():
    from drillpinn.paths import PARAMS_FILE
    from drillpinn.sim_plausibility import check_section

    params = yaml.safe_load((Path(__file__).parents[2] / PARAMS_FILE).read_text())
    assert check_section(params["simulate"]) == []


def test_absurd_simulate_values_are_warned_and_still_valid(
    tmp_path, monkeypatch, shrunk_mapping, capsys
):
    monkeypatch.chdir(tmp_path)
    shrunk_mapping["simulate"]["mu_s_max"] = 1e6
    shrunk_mapping["simulate"]["rpm"] = 1e6
    shrunk_mapping["simulate"]["field"]["rpm"] = [30.0, 6e4]
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(shrunk_mapping))
    assert main([]) == 0
    assert (tmp_path / STAMP).read_text() == STAMP_TEXT
    lines = capsys.readouterr().err.splitlines()
    # mu_s_max, the largest mu_k it gives, rpm and the field scenario's top set point, each
    # with the torque scale it gives
    assert len(lines) == 4, lines
    assert all(line.startswith("validate: warning: ") for line in lines)
    assert "simulate.mu_s_max 1e+06 is outside the plausible range 0.05 … 1" in lines[0]
    assert "; break-away torques of the drawn wells: " in lines[0]
    assert "; steady rotation torques of the drawn wells: " in lines[1]
    assert "simulate.rpm 1e+06 is outside the plausible range 5 … 300" in lines[2]
    assert "simulate.field.rpm[1] 60000 is outside the plausible range 5 … 300" in lines[3]
    assert all("the speed sets no friction torque" in line for line in lines[2:])
