"""The project's paths, relative to the work directory (the one that holds params.yaml).

Every stage, command and test resolves them against the directory it works in (`work / X`),
never against the process's current directory at import time.
"""

from __future__ import annotations

from pathlib import Path

PARAMS_FILE = Path("params.yaml")
DATA_DIR = Path("data/sim")  # train + validation wells (simulate)
TEST_DIR = Path("data/test")  # held-out test wells (simulate_test): read by evaluate only
CALIBRATION_DIR = Path("data/calibration")  # μ-interval calibration wells: calibrate only
SUITES_DIR = Path("data/suites")  # out-of-distribution suites (simulate_suites): evaluate only
SPLIT_DIR = Path("data/split")
MODELS_DIR = Path("models")
REPORTS_DIR = Path("reports")
TUNING_DIR = REPORTS_DIR / "tuning"
TUNED_FILE = TUNING_DIR / "best_params.yaml"
ABLATION_DIR = REPORTS_DIR / "ablation"
SEEDS_DIR = REPORTS_DIR / "seeds"
# frozen estimators the evaluate stage compares the default against (each `<name>.estimator`
# is evaluated as estimator `<name>`): the paper's Fourier head, trained by an earlier pipeline
REFERENCE_DIR = REPORTS_DIR / "reference"
