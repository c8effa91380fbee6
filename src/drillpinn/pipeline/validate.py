"""Stage `validate`: the whole params.yaml is checked before any other stage runs.

DVC removes a stage's outputs before it runs the stage's command, so a value the stage itself
would refuse has already cost its previous outputs. Every stage of dvc.yaml depends on this
stage's stamp, and this stage depends on every params section: a refused value stops
`dvc repro` / `dvc exp run` here, before any output is touched. The stamp's content is
constant, so a valid change reruns only the stages that declare the changed key. A `simulate`
value outside the plausible range of a real well (drillpinn.sim_plausibility) is a warning,
not a refusal.

Besides the typed params (drillpinn.config), two things a later stage would refuse only after
DVC removed its outputs are checked here: the survey `simulate.well` (it must be readable, and
reach `simulate.length_max` when every well lies on it), the length ranges on a grid of
`simulate.n_cells` cells, and the MLflow tracking
store every stage writes to (drillpinn.tracking_check: a dead server or a read-only or locked
store). The store can die while params.yaml stays the same, so dvc.yaml marks this stage
`always_changed`: it runs on every `dvc repro`, and its constant stamp keeps the stages below
it up to date.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from drillpinn import tracking
from drillpinn.argtypes import exit_status
from drillpinn.config import ConfigError, SimulateConfig, load_params
from drillpinn.errors import InputError
from drillpinn.files import write_text
from drillpinn.paths import PARAMS_FILE
from drillpinn.sim.grid import build_grid
from drillpinn.sim.well import WellProfile, resolve_well
from drillpinn.sim_plausibility import check_section
from drillpinn.tracking_check import check_tracking_uri

STAMP = Path("data/params_ok.json")
STAMP_TEXT = '{"params.yaml": "valid"}\n'


def check_survey(cfg: SimulateConfig, work: Path) -> None:
    """Refuse a `simulate.well` that cannot be read (a survey CSV is relative to `work`), a
    `simulate.length_max` beyond its last station (`survey.mode: well`; drawn surveys reach
    every L), a `simulate.paper_length` beyond it (the paper scenario and every suite but
    unseen_shapes lie on it), and a length range whose ends leave a section fewer than two of
    `simulate.n_cells` cells: the simulate stages refuse each of them only after DVC removed
    their outputs.

    Raises:
        ConfigError: one line naming the key, its value and what is allowed.
    """
    where = str(work / cfg.well) if cfg.well.lower().endswith(".csv") else cfg.well
    try:
        well = resolve_well(where)
    except InputError as err:
        raise ConfigError(f"simulate.well = {cfg.well!r}: {err}") from None
    reaches = [("simulate.length_max", cfg.length_max)] if cfg.survey.mode == "well" else []
    reaches.append(("simulate.paper_length (its high)", cfg.paper_length[1]))
    for key, length in reaches:
        if length > well.max_depth:
            raise ConfigError(
                f"{key} = {length:g} is beyond the survey {well.name!r}, which covers "
                f"0–{well.max_depth:g} m; allowed: up to {well.max_depth:g} m"
                + (
                    " (the paper scenario and the suites but unseen_shapes lie on it)"
                    if "paper_length" in key
                    else ""
                )
            )
    for key in ("length_min", "length_max"):
        check_cells(cfg, f"simulate.{key}", getattr(cfg, key))
    for i, length in enumerate(cfg.paper_length):
        check_cells(cfg, f"simulate.paper_length[{i}]", length)


def check_cells(cfg: SimulateConfig, key: str, length: float) -> None:
    """Refuse a length whose grid of `simulate.n_cells` leaves a section fewer than two
    cells (the cell split depends on L only, so a vertical survey reaching L stands in for
    any; the pipe's share grows with L, the BHA's shrinks: the two ends bound both)."""
    reach = WellProfile("vertical", (0.0, max(float(length), 1.0)), (0.0, 0.0))
    try:
        build_grid(cfg.string_params(), float(length), reach)
    except InputError as err:
        raise ConfigError(
            f"simulate.n_cells = {cfg.n_cells} with {key} = {length:g}: {err}"
        ) from None


def check_store(work: Path, override: str | None) -> None:
    """Refuse the MLflow store the stages would write to (`override`, the stages'
    MLFLOW_TRACKING_URI, or the project's mlflow.db) when it does not answer or cannot be
    written, resolved as drillpinn.pipeline.stage resolves it.

    Raises:
        InputError: one line naming the URI.
    """
    check_tracking_uri(tracking.tracking_uri(tracking.project_root(work), override))


def validate(work: Path, tracking_override: str | None) -> int:
    """Check params.yaml at `work`, its survey and the tracking store; warn about implausible
    `simulate` values; write the stamp. Raises InputError (ConfigError included) on refusal."""
    params = load_params(work / PARAMS_FILE)
    check_survey(params.simulate, work)
    for i, length in enumerate(params.suites.unseen_shapes.length):
        check_cells(params.simulate, f"suites.unseen_shapes.length[{i}]", length)
    check_store(work, tracking_override)
    for message in check_section(params.simulate.model_dump()):
        print(f"validate: warning: {message}", file=sys.stderr)
    (work / STAMP).parent.mkdir(parents=True, exist_ok=True)
    write_text(work / STAMP, STAMP_TEXT)
    return 0


def main(argv: list[str] | None = None) -> int:
    if argv:
        print(f"stages/validate.py: error: takes no arguments, got {argv}", file=sys.stderr)
        return 2
    work = Path.cwd()
    override = os.environ.get("MLFLOW_TRACKING_URI")
    return exit_status("validate", lambda: validate(work, override))
