"""`stage_main`, the `main()` of every stage script: the user's problems are one line and an
exit status, anything else is a bug and raises."""

from __future__ import annotations

import pytest


def test_stage_main_reports_input_errors_and_raises_bugs(tmp_path, monkeypatch, capsys):
    from drillpinn.errors import InputError
    from drillpinn.pipeline.stage import stage_main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "params.yaml").write_text("simulate: {}\n")  # invalid: a ConfigError
    assert stage_main("split", lambda *a: {}, []) == 2  # it lists every bad key, a line each
    assert capsys.readouterr().err.startswith("split: error: ")

    def run_raising(exc):
        from drillpinn.pipeline import stage

        monkeypatch.setattr(stage, "run_tracked", lambda *a, **k: (_ for _ in ()).throw(exc))
        return stage_main("split", lambda *a: {}, [])

    assert run_raising(InputError("dataset data/sim is incomplete")) == 2
    assert capsys.readouterr().err == "split: error: dataset data/sim is incomplete\n"
    with pytest.raises(ValueError, match="bug"):
        run_raising(ValueError("bug"))
