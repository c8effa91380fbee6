"""Shared fixtures: the simulator's parameter objects and their torch profiles."""

from __future__ import annotations

import dataclasses

import pytest

from drillpinn.physics import StringProfile
from drillpinn.sim.params import StringParams
from drillpinn.sim.well import wellB


@pytest.fixture(scope="session")
def params() -> StringParams:
    return StringParams()


@pytest.fixture(scope="session")
def profile(params: StringParams) -> StringProfile:
    """Two reference wells of different depth, float64."""
    return StringProfile.from_params(params, [3000.0, 2500.0], wellB())


@pytest.fixture(scope="session")
def free_profile(params: StringParams) -> StringProfile:
    """Reference string without damping (friction is switched off through μ = 0)."""
    opts = dataclasses.replace(params.options, damping="rate", damping_rate=0.0)
    return StringProfile.from_params(dataclasses.replace(params, options=opts), [3000.0], wellB())
