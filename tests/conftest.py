"""Test configuration shared by every test package: numpy errors raise, the reference fixture,
a shrunk copy of the real params.yaml (with its dataset built once per session), a tiny Optuna
search space on it (trials of about a second) and a fresh MLflow store per test."""

from __future__ import annotations

import copy
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import yaml

from drillpinn.config import Params, parse_params

ROOT = Path(__file__).resolve().parents[1]
REFERENCE_DIR = ROOT.parent / "shared" / "reference"
REFERENCE_NPZ = "wellB_L3000_mus0.50_muk0.30_60rpm_100s.npz"

# Few wells, few seconds, a coarse grid, a tiny model: every stage in about a second.
SHRINK = {
    "simulate": {
        "n_wells": 8,
        "duration": 4.0,
        "n_cells": 100,
        "label_dt": 0.2,
        "label_depths": 8,
        # the field scenario on a seconds scale: windows start up to 4 s into records whose
        # set point changes every 1-3 s
        "field": {
            "rpm": [30.0, 150.0],
            "hold_s": [1.0, 3.0],
            "step_fraction": 0.5,
            "ramp_s": [0.5, 1.0],
            "window_start_s": [1.0, 4.0],
            "from_rest": 0.25,
            "omega_c": [1.0, 2.0],
            "gain_factor": [0.5, 2.0],
        },
    },
    "test": {"n_wells": 4},
    "calibration": {"n_wells": 4},
    "suites": {"n_wells": 2, "mid_operation_s": 8.0},
    # the frozen references read 100-s windows; the shrunk pipeline's are 4 s
    # and the filters run on 2 test wells with 4 members
    "evaluate": {
        "references": [],
        "assimilation": {
            "n_wells": 2,
            "n_members": 4,
            "update_s": 0.5,
            "torque_obs_std": 3000.0,
            "inflation": 1.02,
            "param_jitter": 0.01,
            "prior_rel_std": [0.03, 0.11],
            "seed": 0,
        },
    },
    "split": {"val_fraction": 0.25},
    "train": {
        "epochs": 1,
        "batch_size": 3,
        "patch_len": 8,
        "d_model": 16,
        "n_heads": 2,
        "n_layers": 1,
        "dim_ff": 32,
        "n_modes": 4,
        "n_data_points": 64,
        "n_collocation": 64,
        "cnn_channels": [8, 8],
    },
}


@pytest.fixture(autouse=True)
def _raise_on_floating_point_errors():
    """Turn overflow, invalid operations and division by zero into errors (py-pde's conftest).

    Underflow stays silent: the upwind scheme smears every wave front over the cells ahead of
    it, and the far tail of that smear decays through the subnormal range to zero. That is
    expected arithmetic (the reference Matlab does the same), not a bug.
    """
    old = np.seterr(all="raise", under="ignore")
    yield
    np.seterr(**old)


@pytest.fixture(scope="session")
def reference_dir() -> Path:
    """`shared/reference/`, the repository's sibling folder (CI has it; nothing is skipped)."""
    return REFERENCE_DIR


@pytest.fixture(scope="session")
def reference_npz_path(reference_dir: Path) -> Path:
    """The Octave run of the original Matlab model used as a regression fixture."""
    return reference_dir / REFERENCE_NPZ


def shrunk_raw() -> dict:
    """The real params.yaml with the SHRINK overrides (every other value kept)."""
    raw = copy.deepcopy(yaml.safe_load((ROOT / "params.yaml").read_text()))
    for section, values in SHRINK.items():
        raw[section].update(copy.deepcopy(values))
    return raw


@pytest.fixture
def shrunk_mapping() -> dict:
    """A fresh copy of the shrunk params as a plain mapping (to edit or write as YAML)."""
    return shrunk_raw()


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def shrunk_params() -> Params:
    return parse_params(shrunk_raw())


@pytest.fixture(scope="session")
def paper_sim():
    """The shrunk `simulate` as `scenario: paper` in params.yaml gives it (config's preset):
    wellB, L ~ U[paper_length]."""
    raw = shrunk_raw()
    raw["simulate"]["scenario"] = "paper"
    return parse_params(raw).simulate


@pytest.fixture(scope="session")
def wellb_sim(paper_sim):
    """The shrunk field scenario on the paper preset's wells: every well on `simulate.well`
    (wellB), L ~ U[paper_length] (the defaults draw surveys and 1500-6000 m since issue 15)."""
    return paper_sim.model_copy(update={"scenario": "field"})


GIT = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false"]


def copy_project(root: Path, dest: Path) -> None:
    """A git repository at `dest` holding this project's tracked and untracked (not ignored)
    files, committed."""
    files = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=root,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    for rel in files:
        src = root / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    subprocess.run(["git", "init", "-q"], cwd=dest, check=True)
    subprocess.run([*GIT, "add", "-A"], cwd=dest, check=True)
    subprocess.run([*GIT, "commit", "-qm", "copy"], cwd=dest, check=True)


def run_dvc(cwd: Path, env: dict, *args: str, refused: bool = False) -> str:
    """This environment's `dvc` with `args` in `cwd`; its output. The test fails if it fails,
    or with `refused`, unless it fails without a traceback."""
    out = subprocess.run(
        [str(Path(sys.executable).parent / "dvc"), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
    )
    both = out.stdout + out.stderr
    if refused:
        assert out.returncode != 0 and "Traceback" not in both, both
    else:
        assert out.returncode == 0, both
    return both


@pytest.fixture
def dvc() -> Callable[..., str]:
    """`dvc(cwd, env, *args, refused=False)`: `run_dvc`."""
    return run_dvc


@pytest.fixture
def shrunk_project(tmp_path, repo_root, shrunk_mapping) -> tuple[Path, dict[str, str]]:
    """A committed git copy of this project in tmp_path/proj with the shrunk params.yaml
    written over (not committed), and the environment to run `dvc` in it: this venv's
    executables first on PATH, MLflow in tmp_path."""
    proj = tmp_path / "proj"
    proj.mkdir()
    copy_project(repo_root, proj)
    (proj / "params.yaml").write_text(yaml.safe_dump(shrunk_mapping, sort_keys=False))
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env['PATH']}"
    env["MLFLOW_TRACKING_URI"] = f"sqlite:///{tmp_path / 'mlflow.db'}"
    return proj, env


@pytest.fixture(scope="session")
def shrunk_data(shrunk_params, tmp_path_factory) -> tuple[Path, Path]:
    """The shrunk dataset and split, built once: (data_dir, split_dir)."""
    from drillpinn.pipeline.simulate import run_simulate
    from drillpinn.pipeline.split import run_split

    base = tmp_path_factory.mktemp("pipeline")
    data, split = base / "data" / "sim", base / "data" / "split"
    run_simulate(shrunk_params.simulate, data, progress=False)
    run_split(shrunk_params.split, data, split)
    return data, split


@pytest.fixture(scope="session")
def shrunk_test_set(shrunk_params, tmp_path_factory) -> Path:
    """The shrunk held-out test wells (the `simulate_test` stage's output), built once."""
    from drillpinn.pipeline.simulate import held_out_scenario, run_simulate

    out = tmp_path_factory.mktemp("test_set") / "data" / "test"
    run_simulate(held_out_scenario(shrunk_params), out, progress=False)
    return out


@pytest.fixture(scope="session")
def shrunk_calibration_set(shrunk_params, tmp_path_factory) -> Path:
    """The shrunk calibration wells (the `simulate_calibration` stage's output), built once."""
    from drillpinn.pipeline.simulate import held_out_scenario, run_simulate

    out = tmp_path_factory.mktemp("calibration_set") / "data" / "calibration"
    run_simulate(held_out_scenario(shrunk_params, "calibration"), out, progress=False)
    return out


@pytest.fixture(scope="session")
def shrunk_suites(shrunk_params, shrunk_data, tmp_path_factory) -> Path:
    """The shrunk out-of-distribution suites (the `simulate_suites` stage's output), built once."""
    from drillpinn.pipeline.suites import run_suites

    out = tmp_path_factory.mktemp("suites") / "data" / "suites"
    run_suites(shrunk_params, shrunk_data[1], out)
    return out


@pytest.fixture(scope="session")
def shrunk_models(
    shrunk_params, shrunk_data, shrunk_calibration_set, tmp_path_factory
) -> tuple[Path, str]:
    """Both estimators trained 1 epoch on the shrunk data and exported as the train stage does
    (models/<name>.ckpt and models/<name>.estimator, with the training windows' input
    statistics and the dual PINN's state blend fitted on the validation wells), the dual PINN
    registered in MLflow and its μ intervals (its own and the pair's
    with the CNN) calibrated as the calibrate stage does (on the 4 calibration wells:
    unbounded at the reported level): (models_dir, tracking_uri)."""
    from drillpinn import tracking
    from drillpinn.pipeline.calibrate import run_calibrate
    from drillpinn.pipeline.train import blend_wells, dataset_input_stats, export_trained
    from drillpinn.training.fit import FitBudget, fit

    data, split = shrunk_data
    base = tmp_path_factory.mktemp("trained")
    uri = f"sqlite:///{base / 'mlflow.db'}"
    tracking.configure(uri, base)
    with tracking.tracked_run("train"):
        trained = fit(
            shrunk_params.train,
            shrunk_params.simulate,
            data,
            split,
            base / "models",
            uri,
            progress=False,
            budget=FitBudget(max_epochs=1),
        )
        export_trained(
            base / "models",
            trained,
            stats=dataset_input_stats(data, split, shrunk_params.train.augment.noise_max),
            blend=blend_wells(shrunk_params, data, split),  # as the train stage exports
        )
    models = base / "models"
    run_calibrate(shrunk_calibration_set, models / "dual_pinn.estimator", models / "cnn.estimator")
    return base / "models", uri


# ---------------------------------------------------------------------------------------------
# a tiny search space on the shrunk config: trials of about a second

TINY_TUNE = {
    "study_name": "drillpinn",  # the tests load the study by this name, whatever params.yaml's is
    "n_trials": 3,
    "max_epochs": 2,
    "max_wells": None,
    "pruner_startup_trials": 10,  # the median pruner never prunes here; tests force it
    "pruner_warmup_epochs": 0,
    "log_uniform": {"lr": [1.0e-3, 1.0e-2], "w_pde": [0.01, 1.0]},
    "int_range": {"n_layers": [1, 2]},
    "choices": {
        "balancing": ["none", "relobralo"],
        "d_model": [8, 16],
        "n_heads": [2],
        "patch_len": [8, 16],
        "n_modes": [2, 4],
        "n_collocation": [32, 64],
    },
}


@pytest.fixture(scope="session")
def tiny_raw(shrunk_params) -> dict:
    """The shrunk params.yaml (as a mapping) with the tiny search space."""
    raw = shrunk_params.model_dump()
    raw["tune"].update(TINY_TUNE)
    return raw


@pytest.fixture(scope="session")
def tiny_params(tiny_raw) -> Params:
    return parse_params(tiny_raw)


@pytest.fixture(scope="session")
def _mlflow_template(tmp_path_factory) -> Path:
    """An initialised, empty MLflow database (creating one costs seconds of migrations)."""
    import mlflow

    path = tmp_path_factory.mktemp("mlflow") / "mlflow.db"
    mlflow.MlflowClient(f"sqlite:///{path}").search_experiments()
    return path


@pytest.fixture
def mlflow_uri(_mlflow_template, tmp_path) -> str:
    """A fresh MLflow store in `tmp_path` (a copy of the template)."""
    shutil.copy(_mlflow_template, tmp_path / "mlflow.db")
    return f"sqlite:///{tmp_path / 'mlflow.db'}"
