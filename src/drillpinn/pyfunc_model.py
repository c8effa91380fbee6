"""The logged MLflow model's code (models-from-code): the wrapper from the installed package."""

import mlflow.models

from drillpinn.served import EstimatorModel

mlflow.models.set_model(EstimatorModel())
