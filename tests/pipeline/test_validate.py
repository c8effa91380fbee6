"""The validate stage: the whole params.yaml checked first, a constant stamp when valid."""

from __future__ import annotations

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
