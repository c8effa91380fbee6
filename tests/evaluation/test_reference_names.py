"""The frozen references are named in four places that must agree (config, evaluate, report)."""

from __future__ import annotations

import typing

from drillpinn.config import EvaluateConfig
from drillpinn.evaluation import report
from drillpinn.evaluation.evaluate import OWN_MU, REFERENCES, UNMAPPED


def test_every_reference_is_allowed_scored_and_reported():
    (item,) = typing.get_args(EvaluateConfig.model_fields["references"].annotation)
    allowed = set(typing.get_args(item))  # list[Literal[...]] -> the Literal's names
    assert allowed == set(REFERENCES)
    assert UNMAPPED <= set(REFERENCES)
    assert set(REFERENCES) <= set(OWN_MU)
    assert set(REFERENCES) <= set(report.ESTIMATORS)
    # the report's order: the default first, then the references, then the baselines
    order = [e for e in report.ESTIMATORS if e in REFERENCES]
    assert report.ESTIMATORS.index("dual_pinn") < report.ESTIMATORS.index(order[0])
    assert max(report.ESTIMATORS.index(r) for r in order) < report.ESTIMATORS.index("cnn")
