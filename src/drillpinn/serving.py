"""The trained estimator as an MLflow pyfunc model, logged from code with no pickled object.

Input (a dict of arrays, the model's tensor signature):
    surface   (well, time, 2) float64: top-drive speed [rad/s] and motor torque [N m] at the
              training sampling rate, `time` = the training sequence length;
    length_m  (well,) float64: measured depth L [m].
Output: a DataFrame with columns mu_k, mu_s (one row per well).

The model's one artifact is the weights-only `.estimator` file (`drillpinn.estimator`), and its
code is `pyfunc_model.py`, two lines that take `EstimatorModel` from the installed package
(MLflow's models-from-code): nothing is pickled into the model. `drillpinn estimate --model
models:/…` does not even run that code; it downloads the artifact and loads the file itself.

`mlflow models serve -m <uri> --env-manager local` answers
`{"inputs": {"surface": [...], "length_m": [...]}}` with these rows.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mlflow.pyfunc
import numpy as np
import pandas as pd

from drillpinn.estimator import MLFLOW_ARTIFACT as ARTIFACT
from drillpinn.estimator import Estimator

# The train stage registers the dual PINN under this name; `models:/<name>@latest` (MLflow's
# reserved alias, always the newest version) is what `drillpinn estimate` and serving load.
REGISTERED_MODEL = "drillpinn-dual-pinn"
CODE = Path(__file__).with_name("pyfunc_model.py")


class EstimatorModel(mlflow.pyfunc.PythonModel):
    """pyfunc wrapper of an `Estimator` read from the model's artifact."""

    def load_context(self, context: Any) -> None:
        self.estimator = Estimator.load(context.artifacts[ARTIFACT])

    # no type hints here: MLflow would try to build a schema from them; the signature is logged
    def predict(self, context, model_input, params=None):
        if isinstance(model_input, pd.DataFrame):
            model_input = {c: np.stack(model_input[c].to_numpy()) for c in model_input.columns}
        mu = self.estimator.mu(model_input["surface"], model_input["length_m"])
        return pd.DataFrame({"mu_k": mu[:, 0], "mu_s": mu[:, 1]})


def log_estimator(
    estimator_file: Path, seq_len: int, name: str = "estimator", registered_name: str | None = None
) -> Any:
    """Log the `.estimator` file as a pyfunc model with its input signature in the active run."""
    from mlflow.models import infer_signature

    example = {"surface": np.zeros((1, seq_len, 2)), "length_m": np.array([3000.0])}
    signature = infer_signature(example, pd.DataFrame({"mu_k": [0.3], "mu_s": [0.5]}))
    return mlflow.pyfunc.log_model(
        name=name,
        python_model=str(CODE),
        artifacts={ARTIFACT: str(estimator_file)},
        signature=signature,
        # explicit requirements: inferring them imports and profiles the model (slow)
        pip_requirements=["torch==2.13.0", "mlflow", "numpy", "pandas"],
        registered_model_name=registered_name,
    )
