"""The logged pair model's code (models-from-code): the wrapper from the installed package."""

import mlflow.models

from drillpinn.served import PairModel

mlflow.models.set_model(PairModel())
