"""A survey's shape numbers (`drillpinn.survey_shape`) on surveys whose answer is known by hand,
and their training ranges over drawn surveys against the ranges they were drawn from."""

from __future__ import annotations

import numpy as np
import pytest

from drillpinn.config import SurveyRanges
from drillpinn.sim.surveys import draw_surveys
from drillpinn.sim.well import WellProfile, wellB
from drillpinn.survey_shape import KICKOFF_DEG, shape_features, shape_ranges


def test_wellb_by_hand():
    """Vertical to 500 m, 0 → 60° over 1100 m: 60°, 60/1100·30 °/30 m, the 2° crossing."""
    got = shape_features(wellB(), 3000.0)
    rate = 60.0 / 1100.0
    assert got["max_inclination_deg"] == pytest.approx(60.0)
    assert got["max_build_deg_per_30m"] == pytest.approx(30 * rate)
    assert got["kickoff_m"] == pytest.approx(500.0 + KICKOFF_DEG / rate)


def test_only_the_survey_above_the_bit_counts():
    """A string 1000 m long in wellB ends in the build: 500/1100 of the way to 60°."""
    assert shape_features(wellB(), 1000.0)["max_inclination_deg"] == pytest.approx(
        60.0 * 500.0 / 1100.0
    )
    # a string that stops before the kick-off never leaves the vertical
    shallow = shape_features(wellB(), 400.0)
    assert shallow == {"max_inclination_deg": 0.0, "kickoff_m": 400.0, "max_build_deg_per_30m": 0.0}


def test_a_drop_counts_as_a_build_and_a_deviated_top_kicks_off_at_zero():
    s_shape = WellProfile("s", (0.0, 300.0, 900.0, 1200.0, 1500.0), (0.0, 0.0, 40.0, 40.0, 10.0))
    got = shape_features(s_shape, 1500.0)
    assert got["max_build_deg_per_30m"] == pytest.approx(30 * 30.0 / 300.0)  # the drop: 3
    slanted = WellProfile("slant", (0.0, 3000.0), (5.0, 5.0))
    assert shape_features(slanted, 2000.0)["kickoff_m"] == 0.0


def test_ranges_of_drawn_surveys_lie_in_what_they_were_drawn_from():
    ranges = SurveyRanges(
        kickoff_m=[200.0, 1200.0],
        build_deg_per_30m=[1.0, 4.0],
        final_inc_deg=[10.0, 75.0],
        second_p=0.3,
        drop_p=0.5,
        tangent_m=[200.0, 1000.0],
        second_change_deg=[10.0, 30.0],
    )
    lengths = np.full(300, 5000.0)
    wells = draw_surveys(np.random.default_rng(0), 300, ranges, lengths)
    got = shape_ranges(wells, lengths)
    lo, hi = got["kickoff_m"]
    rate_lo, rate_hi = ranges.build_deg_per_30m
    # the 2° crossing lies 2 / rate below the drawn kick-off
    assert ranges.kickoff_m[0] <= lo and hi <= ranges.kickoff_m[1] + 30 * KICKOFF_DEG / rate_lo
    assert rate_lo <= got["max_build_deg_per_30m"][0] and got["max_build_deg_per_30m"][1] <= rate_hi
    assert got["max_inclination_deg"][0] >= ranges.final_inc_deg[0] - 1e-9
    assert got["max_inclination_deg"][1] <= 90.0
    with pytest.raises(ValueError, match="at least one well"):
        shape_ranges([], [])
