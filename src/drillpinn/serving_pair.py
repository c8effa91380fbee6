"""The product as an MLflow pyfunc model: the pair's μ with its calibrated interval.

What `drillpinn estimate` returns on the estimator files — the geometric mean of the dual
PINN's and the CNN's μ with the pair's 90 % interval (docs/ensemble.md, docs/intervals.md) — as
one registered model, **`drillpinn-pair`**, which the calibrate stage logs into its own MLflow
run and registers once the calibration is written (the dual PINN alone stays registered by the
train stage as `drillpinn-dual-pinn`, `serving`).

The model's one artifact is a folder holding the three files in the layout `estimate` reads:
`dual_pinn.estimator`, `cnn.estimator` (`intervals.COMPANION`) and `dual_pinn.intervals.json`
(the calibration, which names the CNN by its SHA-256). Its code is `pyfunc_pair_model.py`, two
lines that take `served.PairModel` from the installed package: nothing is pickled, and what
answers a request (`served`) is outside every stage's dependencies.

Input and params are those of the dual PINN's model (`serving`). Output, one row per well:
mu_k, mu_s (the pair's); mu_k_lo, mu_k_hi, mu_s_lo, mu_s_hi (the 90 % interval; NaN where the
calibration gives no bound); group (the calibration group: regime/start); mu_source
(`pinn_cnn`); warnings ("; "-joined, as `drillpinn estimate` would give them for that L, survey
and μ; the window's own plausibility checks are the command's only).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Any

from drillpinn.errors import InputError
from drillpinn.intervals import DUAL_FILE, PAIR_ARTIFACT  # the folder's key, the dual PINN's name

PAIR_MODEL = "drillpinn-pair"  # the registered name; `models:/drillpinn-pair@latest` serves it
CODE = Path(__file__).with_name("pyfunc_pair_model.py")
OUTPUT_COLUMNS = (
    "mu_k",
    "mu_s",
    "mu_k_lo",
    "mu_k_hi",
    "mu_s_lo",
    "mu_s_hi",
    "group",
    "mu_source",
    "warnings",
)


def pair_files(model_file: Path) -> dict[str, Path]:
    """The three files of the pair beside `model_file`, {name in the folder: path}, checked as
    `drillpinn estimate` checks them (`estimate.mu_source`): the calibration is this dual
    PINN's, calibrates a pair, and names the bytes of the CNN beside it, which loads.

    Raises:
        InputError: a file is missing, or the files do not make the pair `estimate` returns.
    """
    from drillpinn import intervals as iv
    from drillpinn.estimate import LoadedModel, mu_source
    from drillpinn.estimator import Estimator

    model_file = Path(model_file)
    calibration = iv.sidecar(model_file)
    for path in (model_file, calibration):
        if not path.is_file():
            raise InputError(
                f"{path} is missing: the pair's model needs {model_file.name} and "
                f"{calibration.name}, with the CNN it names, together"
            )
    source = mu_source(LoadedModel(Estimator.load(model_file), str(model_file), "file"))
    if source.name != iv.PAIR or source.companion_path is None:
        reasons = "; ".join(source.warnings) or str(source.no_interval)
        raise InputError(f"{model_file} and its files make no pair: {reasons}")
    return {
        DUAL_FILE: model_file,
        source.companion_path.name: source.companion_path,
        Path(DUAL_FILE).stem + iv.SUFFIX: calibration,
    }


def log_pair(model_file: Path, seq_len: int, registered_name: str | None = PAIR_MODEL) -> Any:
    """Log the pair beside `model_file` (`pair_files`) as a pyfunc model in the active run,
    registered as `registered_name` (None: not registered)."""
    import mlflow.pyfunc
    import pandas as pd

    from drillpinn.serving import PIP_REQUIREMENTS, signature

    found = pair_files(model_file)
    output = pd.DataFrame(
        {
            **{c: [0.3] for c in OUTPUT_COLUMNS[:6]},
            "group": ["sticks/mid"],
            "mu_source": ["pinn_cnn"],
            "warnings": [""],
        }
    )
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / PAIR_ARTIFACT
        folder.mkdir()
        for name, path in found.items():
            shutil.copyfile(path, folder / name)
        return mlflow.pyfunc.log_model(
            name="pair",
            python_model=str(CODE),
            artifacts={PAIR_ARTIFACT: str(folder)},
            signature=signature(seq_len, output),
            pip_requirements=PIP_REQUIREMENTS,
            registered_model_name=registered_name,
        )
