"""A survey's shape down to the bit, as the three numbers a directional driller reads first.

The geometry inputs (`train.physics_inputs`) give the networks one scalar of the survey, log T₁,
the friction torque per unit μ. Two wells with the same T₁ can still differ in shape: a late
kick-off, a sharp build, a near-horizontal section. So that `drillpinn estimate` can say when a
survey lies outside the shapes the model was trained on (issue 15), the train stage stores the
training wells' range of each number below in the estimator's envelope, and
`plausibility.physics_survey_check` warns on a survey outside any of them (its tolerances and
wording live there, so they change without retraining).

- max_inclination_deg: the largest inclination between the surface and L;
- kickoff_m: the measured depth where the inclination first exceeds KICKOFF_DEG (L for a
  string that never leaves the vertical);
- max_build_deg_per_30m: the largest rate of inclination change between stations, in the
  industry's deg / 30 m (builds and drops alike).

A survey is read as `sim.well.WellProfile` reads it: inclination linear in measured depth
between stations.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from drillpinn.sim.well import WellProfile

KICKOFF_DEG = 2.0  # the kick-off is where the inclination first exceeds this: above the
# drift of a real "vertical" hole (a degree or so), reached 15-60 m below a drawn kick-off
FEATURES = ("max_inclination_deg", "kickoff_m", "max_build_deg_per_30m")


def shape_features(well: WellProfile, length: float) -> dict[str, float]:
    """The survey's shape numbers (module docstring) over 0–`length` m (clipped to the
    survey's last station)."""
    md = np.asarray(well.md, dtype=float)
    inc = np.asarray(well.inclination_deg, dtype=float)
    end = min(float(length), float(md[-1]))
    keep = md < end
    md = np.append(md[keep], end)
    inc = np.append(inc[keep], np.interp(end, well.md, well.inclination_deg))
    above = np.flatnonzero(inc > KICKOFF_DEG)
    if above.size == 0:
        kickoff = end
    elif above[0] == 0:
        kickoff = 0.0
    else:  # the crossing between the last station at or below the threshold and the next
        i = int(above[0])
        frac = (KICKOFF_DEG - inc[i - 1]) / (inc[i] - inc[i - 1])
        kickoff = float(md[i - 1] + frac * (md[i] - md[i - 1]))
    rates = np.abs(np.diff(inc)) / np.diff(md) * 30.0 if md.size > 1 else np.zeros(1)
    return {
        "max_inclination_deg": float(inc.max()),
        "kickoff_m": kickoff,
        "max_build_deg_per_30m": float(rates.max()),
    }


def shape_ranges(wells: Iterable[WellProfile], lengths: Iterable[float]) -> dict[str, list[float]]:
    """{feature: [min, max]} over the wells (each down to its own L): the training envelope."""
    rows = [shape_features(w, float(n)) for w, n in zip(wells, lengths, strict=True)]
    if not rows:
        raise ValueError("shape_ranges needs at least one well")
    return {f: [min(r[f] for r in rows), max(r[f] for r in rows)] for f in FEATURES}
