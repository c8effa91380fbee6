"""The validate stage: the whole params.yaml checked first, a constant stamp when valid."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest
import yaml

from drillpinn.pipeline.validate import STAMP, STAMP_TEXT, main


@pytest.fixture(autouse=True)
def _store_in_tmp(tmp_path, monkeypatch):
    """The stage checks the MLflow store it would use: one in tmp_path, whatever the shell's."""
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")


def _refused(tmp_path, mapping, capsys) -> str:
    """Write `mapping` as params.yaml in tmp_path (the cwd), run the stage, expect the refusal:
    exit 2, one stderr line, no stamp. Returns that line."""
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(mapping))
    assert main([]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert not (tmp_path / STAMP).exists()
    return err.rstrip("\n")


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


# values that pass the typed params but that a simulate stage would refuse only after DVC had
# removed data/sim (and data/test, data/suites): the survey is read here first (#19)


def test_length_beyond_the_survey_is_refused(tmp_path, monkeypatch, shrunk_mapping, capsys):
    monkeypatch.chdir(tmp_path)
    shrunk_mapping["simulate"]["survey"]["mode"] = "well"  # drawn surveys reach every L
    shrunk_mapping["simulate"]["length_max"] = 4500.0  # wellB covers 0–4000 m
    assert _refused(tmp_path, shrunk_mapping, capsys) == (
        "validate: error: simulate.length_max = 4500 is beyond the survey 'wellB', which covers "
        "0–4000 m; allowed: up to 4000 m"
    )


def test_missing_survey_is_refused(tmp_path, monkeypatch, shrunk_mapping, capsys):
    monkeypatch.chdir(tmp_path)
    shrunk_mapping["simulate"]["well"] = "surveys/J1.csv"
    line = _refused(tmp_path, shrunk_mapping, capsys)
    assert line == (
        f"validate: error: simulate.well = 'surveys/J1.csv': survey file "
        f"'{tmp_path / 'surveys' / 'J1.csv'}' does not exist"
    )


def test_a_survey_csv_is_read_in_the_project_and_bounds_the_length(
    tmp_path, monkeypatch, shrunk_mapping, capsys
):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "short.csv").write_text("md_m,inc_deg\n0,0\n1000,30\n3000,30\n")
    shrunk_mapping["simulate"]["well"] = "short.csv"
    shrunk_mapping["simulate"]["survey"]["mode"] = "well"
    line = _refused(tmp_path, shrunk_mapping, capsys)
    assert line.startswith("validate: error: simulate.length_max = 6000 is beyond the survey")
    assert line.endswith("'short', which covers 0–3000 m; allowed: up to 3000 m")
    shrunk_mapping["simulate"]["length_max"] = 3000.0
    line = _refused(tmp_path, shrunk_mapping, capsys)  # the paper scenario and suites too
    assert line.startswith(
        "validate: error: simulate.paper_length (its high) = 4000 is beyond the survey"
    )
    shrunk_mapping["simulate"]["paper_length"] = [2500.0, 3000.0]
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(shrunk_mapping))
    assert main([]) == 0 and (tmp_path / STAMP).read_text() == STAMP_TEXT


def test_too_few_cells_for_the_length_range_is_refused(
    tmp_path, monkeypatch, shrunk_mapping, capsys
):
    """20 cells on 6000 m leave the 230-m BHA one cell (on 1500 m, three); the grid needs two
    per section, and the simulate stage would refuse every drawn L above about 3070 m."""
    monkeypatch.chdir(tmp_path)
    shrunk_mapping["simulate"]["n_cells"] = 20
    line = _refused(tmp_path, shrunk_mapping, capsys)
    assert line.startswith("validate: error: simulate.n_cells = 20 with simulate.length_max = 6000")
    assert "leaves 19 pipe and 1 collar cells" in line and "each section needs at least 2" in line


# the MLflow store every stage writes to: checked here, so that `dvc repro` stops before DVC
# removes any output (the stage is always_changed in dvc.yaml: it runs on every repro)


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # nothing listens on it once closed


def test_a_dead_tracking_server_is_refused_in_one_line(
    tmp_path, monkeypatch, shrunk_mapping, capsys
):
    from drillpinn import tracking_check

    monkeypatch.chdir(tmp_path)
    uri = f"http://127.0.0.1:{_closed_port()}"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    monkeypatch.setattr(tracking_check, "BUDGET_S", 1.5)
    line = _refused(tmp_path, shrunk_mapping, capsys)
    assert line.startswith(f"validate: error: tracking server {uri} does not answer")


def test_the_project_store_is_checked_read_only_without_root(
    tmp_path, monkeypatch, shrunk_mapping, capsys
):
    """No MLFLOW_TRACKING_URI: the project's mlflow.db, resolved as the stages resolve it. Its
    being read-only is simulated through the os.access that tracking_check asks, so the test
    holds as root too."""
    from drillpinn import tracking_check

    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MLFLOW_TRACKING_URI")
    (tmp_path / "dvc.yaml").write_text("stages: {}\n")  # the project root
    db = tmp_path / "mlflow.db"
    db.write_bytes(b"")
    real_access = tracking_check.os.access
    monkeypatch.setattr(
        tracking_check.os, "access", lambda p, mode: Path(p) != db and real_access(p, mode)
    )
    assert _refused(tmp_path, shrunk_mapping, capsys) == (
        f"validate: error: tracking store sqlite:///{db} is read-only; make it writable or "
        "point MLFLOW_TRACKING_URI at another store"
    )


def test_drawn_surveys_allow_lengths_beyond_the_well(tmp_path, monkeypatch, shrunk_mapping, capsys):
    monkeypatch.chdir(tmp_path)
    shrunk_mapping["simulate"]["survey"]["mode"] = "drawn"
    shrunk_mapping["simulate"]["length_max"] = 6000.0  # drawn surveys reach every L
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(shrunk_mapping))
    assert main([]) == 0 and (tmp_path / STAMP).read_text() == STAMP_TEXT
    (tmp_path / STAMP).unlink()
    shrunk_mapping["simulate"]["length_min"] = 4500.0  # training may draw beyond wellB ...
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(shrunk_mapping))
    assert main([]) == 0
    (tmp_path / STAMP).unlink()
    shrunk_mapping["simulate"]["paper_length"] = [2500.0, 4500.0]  # ... the suites may not
    line = _refused(tmp_path, shrunk_mapping, capsys)
    assert line.startswith(
        "validate: error: simulate.paper_length (its high) = 4500 is beyond the survey"
    )
    assert line.endswith("(the paper scenario and the suites but unseen_shapes lie on it)")


def test_too_few_cells_for_the_unseen_shapes_lengths_is_refused(
    tmp_path, monkeypatch, shrunk_mapping, capsys
):
    monkeypatch.chdir(tmp_path)
    shrunk_mapping["simulate"]["n_cells"] = 40  # enough for 2500-4000 m, not for 9000 m
    shrunk_mapping["suites"]["unseen_shapes"]["length"] = [1500.0, 9000.0]
    line = _refused(tmp_path, shrunk_mapping, capsys)
    assert line.startswith(
        "validate: error: simulate.n_cells = 40 with suites.unseen_shapes.length[1] = 9000"
    )
