"""Well inclination profiles: the reference `wellB` and user surveys.

Only inclination enters the model (normal force per metre = ρ g A sin θ); azimuth and dog-leg are
ignored, as in the reference code. θ(MD) is interpolated linearly between survey stations, like
Matlab's `interp1`; a depth beyond the survey is an error rather than the reference's NaN.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drillpinn.errors import InputError

NAMED_WELLS = ("wellB",)


@dataclass(frozen=True)
class WellProfile:
    """Piece-wise linear inclination profile.

    Attributes:
        name: label used in outputs.
        md: measured depth of the stations [m], strictly increasing, starting at 0.
        inclination_deg: inclination at each station [deg], in [0, 180].
    """

    name: str
    md: tuple[float, ...]
    inclination_deg: tuple[float, ...]

    def __post_init__(self) -> None:
        md = np.asarray(self.md, dtype=float)
        inc = np.asarray(self.inclination_deg, dtype=float)
        if md.ndim != 1 or md.size < 2 or md.shape != inc.shape:
            raise InputError(
                f"survey {self.name!r}: needs at least 2 stations with one inclination each, "
                f"got {md.size} depths and {inc.size} inclinations"
            )
        if not (np.all(np.isfinite(md)) and np.all(np.isfinite(inc))):
            raise InputError(f"survey {self.name!r}: depths and inclinations must be finite")
        if md[0] != 0.0:
            raise InputError(f"survey {self.name!r}: first station must be at MD 0 m, got {md[0]}")
        steps = np.diff(md)
        if np.any(steps <= 0):
            bad = int(np.argmax(steps <= 0)) + 1
            raise InputError(
                f"survey {self.name!r}: measured depth must strictly increase; station {bad} "
                f"({md[bad]} m) follows {md[bad - 1]} m"
            )
        if np.any((inc < 0) | (inc > 180)):
            bad = int(np.argmax((inc < 0) | (inc > 180)))
            raise InputError(
                f"survey {self.name!r}: inclination {inc[bad]} deg at station {bad} is outside "
                "[0, 180] deg"
            )

    @property
    def max_depth(self) -> float:
        return float(self.md[-1])

    def inclination(self, depth: np.ndarray) -> np.ndarray:
        """θ(depth) [rad] by linear interpolation; raises for depths outside [0, max_depth]."""
        depth = np.asarray(depth, dtype=float)
        if depth.size and (depth.min() < 0 or depth.max() > self.max_depth):
            raise InputError(
                f"depth {float(depth.max()):.6g} m is beyond the survey {self.name!r}, which "
                f"covers 0–{self.max_depth:g} m"
            )
        return np.interp(depth, self.md, self.inclination_deg) * (math.pi / 180)


def wellB() -> WellProfile:
    """The reference code's well B: vertical to 500 m, build to 60° at 1600 m, tangent to 4000 m."""
    return WellProfile("wellB", (0.0, 500.0, 1600.0, 4000.0), (0.0, 0.0, 60.0, 60.0))


def read_survey(path: str | Path) -> WellProfile:
    """Read a survey CSV with columns measured depth [m] and inclination [deg].

    Accepted headers: `md_m`/`md`/`measured_depth_m` and `inc_deg`/`inclination_deg`/`inc`.
    """
    import pandas as pd  # only needed for user surveys

    path = Path(path)
    if not path.is_file():
        raise InputError(f"survey file {str(path)!r} does not exist")
    try:
        table = pd.read_csv(path)
    except Exception as err:  # pandas raises several parser error types
        raise InputError(f"survey file {str(path)!r} is not a readable CSV: {err}") from err
    cols = {c.strip().lower(): c for c in table.columns}
    md_col = next((cols[c] for c in ("md_m", "md", "measured_depth_m") if c in cols), None)
    inc_col = next((cols[c] for c in ("inc_deg", "inclination_deg", "inc") if c in cols), None)
    if md_col is None or inc_col is None:
        raise InputError(
            f"survey file {str(path)!r} has columns {list(table.columns)}; expected a depth column "
            "(md_m, md, measured_depth_m) and an inclination column (inc_deg, inclination_deg, inc)"
        )
    try:
        md = pd.to_numeric(table[md_col], errors="raise").to_numpy(float)
        inc = pd.to_numeric(table[inc_col], errors="raise").to_numpy(float)
    except (ValueError, TypeError) as err:
        raise InputError(f"survey file {str(path)!r} has a non-numeric value: {err}") from err
    return WellProfile(path.stem, tuple(md.tolist()), tuple(inc.tolist()))


def resolve_well(well: str | WellProfile) -> WellProfile:
    """A named well (`wellB`), a path to a survey CSV, or a profile passed through."""
    if isinstance(well, WellProfile):
        return well
    if well == "wellB":
        return wellB()
    if str(well).lower().endswith(".csv"):
        return read_survey(well)
    raise InputError(
        f"unknown well {well!r}; allowed: {', '.join(NAMED_WELLS)} or a path to a survey .csv"
    )


def per_well_profiles(well: WellProfile | Sequence[WellProfile], n: int) -> list[WellProfile]:
    """One profile per well: `well` repeated, or the sequence checked to hold `n` profiles."""
    if isinstance(well, WellProfile):
        return [well] * n
    wells = list(well)
    if len(wells) != n or not all(isinstance(w, WellProfile) for w in wells):
        raise InputError(f"need one WellProfile or {n} of them (one per well), got {len(wells)}")
    return wells
