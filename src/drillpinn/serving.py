"""The trained estimator as an MLflow pyfunc model.

Input (a dict of arrays, the model's tensor signature):
    surface   (well, time, 2) float64: top-drive speed [rad/s] and motor torque [N m] at the
              training sampling rate, `time` = the training sequence length;
    length_m  (well,) float64: measured depth L [m].
Output: a DataFrame with columns mu_k, mu_s (one row per well).

`mlflow models serve -m <uri> --env-manager local` answers
`{"inputs": {"surface": [...], "length_m": [...]}}` with these rows.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mlflow.pyfunc
import numpy as np
import pandas as pd


def load_estimator(checkpoint: str | Path):
    """A DualPINNModule or CNNModule from its checkpoint, in eval mode (CPU)."""
    import torch

    from drillpinn.training.module import CNNModule, DualPINNModule

    path = Path(checkpoint)
    if not path.is_file():
        raise ValueError(f"model file {str(path)!r} does not exist")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as err:  # torch raises several unpickling error types
        raise ValueError(f"{str(path)!r} is not a drillpinn model checkpoint: {err}") from err
    hp = ckpt.get("hyper_parameters", {}) if isinstance(ckpt, dict) else {}
    cls = DualPINNModule if "duration" in hp else CNNModule
    if "train" not in hp or "norm" not in hp:
        raise ValueError(f"{str(path)!r} is not a drillpinn model checkpoint")
    module = cls.load_from_checkpoint(path, map_location="cpu")
    return module.eval()


def estimate_mu(module, surface: np.ndarray, length_m: np.ndarray) -> np.ndarray:
    """(μk, μs) (well, 2) from physical surface signals (well, time, 2) and L (well,)."""
    import torch

    surface = np.asarray(surface, dtype=np.float64)
    if surface.ndim != 3 or surface.shape[1:] != (module.seq_len, 2):
        raise ValueError(
            f"surface must have shape (wells, {module.seq_len}, 2), got {surface.shape}"
        )
    norm = module.norm
    with torch.no_grad():
        s = torch.as_tensor(norm.surface(surface), dtype=torch.float32)
        lz = torch.as_tensor(norm.length(np.asarray(length_m, float))[:, None], dtype=torch.float32)
        return module.predict_mu(s, lz).double().numpy()


class EstimatorModel(mlflow.pyfunc.PythonModel):
    """pyfunc wrapper: the checkpoint is the model's one artifact."""

    def load_context(self, context: Any) -> None:
        self.module = load_estimator(context.artifacts["checkpoint"])

    # no type hints here: MLflow would try to build a schema from them; the signature is logged
    def predict(self, context, model_input, params=None):
        if isinstance(model_input, pd.DataFrame):
            model_input = {c: np.stack(model_input[c].to_numpy()) for c in model_input.columns}
        mu = estimate_mu(self.module, model_input["surface"], model_input["length_m"])
        return pd.DataFrame({"mu_k": mu[:, 0], "mu_s": mu[:, 1]})


def log_estimator(
    checkpoint: Path, seq_len: int, name: str = "estimator", registered_name: str | None = None
) -> Any:
    """Log the checkpoint as a pyfunc model with its input signature in the active run."""
    from mlflow.models import infer_signature

    example = {"surface": np.zeros((1, seq_len, 2)), "length_m": np.array([3000.0])}
    signature = infer_signature(example, pd.DataFrame({"mu_k": [0.3], "mu_s": [0.5]}))
    return mlflow.pyfunc.log_model(
        name=name,
        python_model=EstimatorModel(),
        artifacts={"checkpoint": str(checkpoint)},
        signature=signature,
        # explicit requirements: inferring them imports and profiles the model (slow)
        pip_requirements=["torch==2.13.0", "lightning", "mlflow", "numpy", "pandas"],
        registered_model_name=registered_name,
    )
