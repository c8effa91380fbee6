"""The trained estimator as an MLflow pyfunc model, logged from code with no pickled object.

Input (a dict of arrays, the model's tensor signature):
    surface   (well, time, 2) float64: top-drive speed [rad/s] and motor torque [N m] at the
              training sampling rate, `time` = the training sequence length;
    length_m  (well,) float64: measured depth L [m].
Params (optional, MLflow's inference params): the survey of the request's wells,
    survey_md_m, survey_inc_deg: the stations' measured depth [m] and inclination [deg], as the
              columns of `drillpinn estimate --well` (one survey for every well of the request;
              both absent: the model's default survey, as `estimate` without --well).
Output: a DataFrame with columns mu_k, mu_s and warnings (one row per well; warnings is the
    "; "-joined warnings `drillpinn estimate` would print for that L and survey, "" if none).
    A survey or L the estimate refuses is an error, not a row.

The model's one artifact is the weights-only `.estimator` file (`drillpinn.estimator`), and its
code is `pyfunc_model.py`, two lines that take `served.EstimatorModel` from the installed
package (MLflow's models-from-code): nothing is pickled into the model. This module only logs
it (a dependency of the train stage); what answers a request is in `served`, so the warnings a
served model gives can change without retraining. `drillpinn estimate --model
models:/…` does not even run that code; it downloads the artifact and loads the file itself.

`mlflow models serve -m <uri> --env-manager local` answers
`{"inputs": {"surface": [...], "length_m": [...]}, "params": {"survey_md_m": [...],
"survey_inc_deg": [...]}}` with these rows.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mlflow.pyfunc
import numpy as np
import pandas as pd

from drillpinn.estimator import MLFLOW_ARTIFACT as ARTIFACT

# The train stage registers the dual PINN under this name; `models:/<name>@latest` (MLflow's
# reserved alias, always the newest version) is what `drillpinn estimate` and serving load.
REGISTERED_MODEL = "drillpinn-dual-pinn"
CODE = Path(__file__).with_name("pyfunc_model.py")
# explicit requirements: inferring them imports and profiles the model (slow)
PIP_REQUIREMENTS = ["torch==2.13.0", "mlflow", "numpy", "pandas"]


def log_estimator(
    estimator_file: Path, seq_len: int, name: str = "estimator", registered_name: str | None = None
) -> Any:
    """Log the `.estimator` file as a pyfunc model with its input signature in the active run."""
    output = pd.DataFrame({"mu_k": [0.3], "mu_s": [0.5], "warnings": [""]})
    return mlflow.pyfunc.log_model(
        name=name,
        python_model=str(CODE),
        artifacts={ARTIFACT: str(estimator_file)},
        signature=signature(seq_len, output),
        pip_requirements=PIP_REQUIREMENTS,
        registered_model_name=registered_name,
    )


def signature(seq_len: int, output: pd.DataFrame) -> Any:
    """The served models' signature: the tensor input above, `output`'s columns, and the survey
    as optional inference params (the dual PINN's model and the pair's, `serving_pair`)."""
    from mlflow.models import infer_signature
    from mlflow.types.schema import ParamSchema, ParamSpec

    example = {"surface": np.zeros((1, seq_len, 2)), "length_m": np.array([3000.0])}
    found = infer_signature(example, output)
    found.params = ParamSchema(
        [ParamSpec(name, "double", [], (-1,)) for name in ("survey_md_m", "survey_inc_deg")]
    )
    return found
