"""Drawn well surveys: one inclination profile per well from stated shape ranges.

A drawn well is vertical to the kick-off depth, builds at a drawn rate to a drawn inclination
(0–90°), then holds it (tangent). With probability `second_p` a second segment follows a drawn
tangent length: it drops (an S-shape, probability `drop_p`) or builds further by a drawn change,
at a rate drawn from the same range, and the inclination stays within 0–90°. Stations sit at
every segment end; the model interpolates inclination linearly between them (`WellProfile`), so
a build is a linear ramp of θ in measured depth. The last station is at least the well's L.

`ranges` is any object with the fields of `config.SurveyRanges` (this module imports no config).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from drillpinn.errors import InputError
from drillpinn.sim.well import WellProfile

DEG_PER_30M = 30.0  # the rate's unit: a build of r deg/30 m changes θ by r/30 deg per metre
MAX_INC_DEG = 90.0  # drawn wells never pass horizontal


class Ranges(Protocol):
    kickoff_m: Sequence[float]
    build_deg_per_30m: Sequence[float]
    final_inc_deg: Sequence[float]
    second_p: float
    drop_p: float
    tangent_m: Sequence[float]
    second_change_deg: Sequence[float]


def check_ranges(ranges: Ranges) -> None:
    """Raise InputError (one line) for a range a survey cannot be drawn from."""
    for name, low, high in (
        ("kickoff_m", 0.0, np.inf),
        ("build_deg_per_30m", 1e-9, np.inf),
        ("final_inc_deg", 0.0, MAX_INC_DEG),
        ("tangent_m", 0.0, np.inf),
        ("second_change_deg", 0.0, MAX_INC_DEG),
    ):
        a, b = (float(v) for v in getattr(ranges, name))
        if not (np.isfinite(a) and np.isfinite(b) and low <= a <= b <= high):
            raise InputError(
                f"survey range {name} = [{a:g}, {b:g}] is not allowed; need low <= high within "
                f"[{low:g}, {high:g}]"
            )
    for name in ("second_p", "drop_p"):
        p = float(getattr(ranges, name))
        if not 0.0 <= p <= 1.0:
            raise InputError(f"survey {name} = {p:g} is not a probability; allowed: 0 to 1")


def draw_survey(rng: np.random.Generator, ranges: Ranges, length: float, name: str) -> WellProfile:
    """One survey covering 0–`length` m; the draws are always the same eight, in one order, so
    a well's shape does not depend on which branches another well took."""
    kickoff = rng.uniform(*ranges.kickoff_m)
    rate = rng.uniform(*ranges.build_deg_per_30m) / DEG_PER_30M  # deg/m
    final = rng.uniform(*ranges.final_inc_deg)
    has_second = rng.random() < ranges.second_p
    drops = rng.random() < ranges.drop_p
    tangent = rng.uniform(*ranges.tangent_m)
    change = rng.uniform(*ranges.second_change_deg)
    rate2 = rng.uniform(*ranges.build_deg_per_30m) / DEG_PER_30M
    md, inc = [0.0], [0.0]

    def segment(run: float, to_deg: float) -> None:
        if run > 0:  # a zero-length segment would repeat a station
            md.append(md[-1] + run)
            inc.append(to_deg)

    segment(kickoff, 0.0)
    segment(final / rate, final)
    if has_second:
        target = max(final - change, 0.0) if drops else min(final + change, MAX_INC_DEG)
        segment(tangent, final)
        segment(abs(target - final) / rate2, target)
    if md[-1] < length:  # the tangent to L itself (md[-1] + (L - md[-1]) may round below L)
        md.append(float(length))
        inc.append(inc[-1])
    return WellProfile(name, tuple(float(v) for v in md), tuple(float(v) for v in inc))


def draw_surveys(
    rng: np.random.Generator, n: int, ranges: Ranges, lengths: np.ndarray, prefix: str = "drawn"
) -> list[WellProfile]:
    """`n` surveys, well i covering 0–lengths[i] m, named `<prefix>_<i>`.

    Args:
        rng: the only source of randomness (same seed → same surveys).
        ranges: shape ranges (fields of `config.SurveyRanges`).
        lengths: (well,) measured depth each survey must reach [m].
    """
    check_ranges(ranges)
    lengths = np.asarray(lengths, dtype=float)
    if lengths.shape != (n,) or not np.all(np.isfinite(lengths) & (lengths > 0)):
        raise InputError(f"draw_surveys needs {n} finite positive lengths, got {lengths.shape}")
    return [draw_survey(rng, ranges, lengths[i], f"{prefix}_{i}") for i in range(n)]


def steepest_survey(ranges: Ranges, length: float) -> WellProfile:
    """The drawn shape with the most friction per unit μ, reaching `length` [m]: kick-off at
    the shallowest depth, the fastest rate, straight to the highest inclination any draw can
    reach (a second build included). Every drawn θ(x) is at most its θ(x), and friction per
    metre grows with sin θ on 0–90°, so its friction torque bounds every drawn well's."""
    check_ranges(ranges)
    top = float(ranges.final_inc_deg[1])
    if ranges.second_p > 0 and ranges.drop_p < 1:
        top = min(top + float(ranges.second_change_deg[1]), MAX_INC_DEG)
    rate = float(ranges.build_deg_per_30m[1]) / DEG_PER_30M
    kickoff = float(ranges.kickoff_m[0])
    md, inc = [0.0], [0.0]
    for run, to in ((kickoff, 0.0), (top / rate, top)):
        if run > 0:
            md.append(md[-1] + run)
            inc.append(to)
    if md[-1] < length:
        md.append(float(length))
        inc.append(inc[-1])
    return WellProfile("steepest drawn", tuple(md), tuple(inc))
