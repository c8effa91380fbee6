"""Calibrated intervals for the estimated friction: split conformal, one calibration per group.

The network gives a point estimate μ̂; how far to trust it depends on the window. The largest
effect the project has measured is whether the bit sticks: on windows where it never sticks,
μs only shows through the start of a slip that never comes, and its error is three times that
of a sticking window (reports/regimes.md). So the calibration splits windows into two regimes
by what the estimator itself says, the stuck fraction of its own bit speed (`sticks`: at least
`STUCK_THRESHOLD` of the times after start-up with |ω̂_bit| < `OMEGA_C`), and, with the
calibrate stage's rule (`RULE`, "regime/start"), each regime by whether the window starts from
rest (`start_of`: a start-up's errors differ from a running string's; docs/intervals.md). In
each group it holds the empirical quantiles of the log ratio r = log(μ / μ̂) over the
calibration wells (their true μ is known). The interval at level 1 − α is

    [μ̂ · exp(r_(k_lo)), μ̂ · exp(r_(k_hi))],   k_lo = ⌊(n + 1) α/2⌋,  k_hi = ⌈(n + 1)(1 − α/2)⌉

(r_(k) the k-th smallest of the group's n residuals): equal-tailed split conformal prediction
(Vovk, Gammerman & Shafer 2005; Lei et al. 2018, "Distribution-free predictive inference for
regression"), which covers a new window of the same distribution with probability ≥ 1 − α per
group ("Mondrian" conformal), whatever the network, and is not guaranteed on windows unlike
the calibration ones — the evaluate stage measures coverage on the test wells and on every
out-of-distribution suite. A log ratio because the errors are relative (μ spans 0.1–0.8) and
the interval stays positive. A group with fewer than `MIN_WELLS` calibration wells (too few
for the 95 % level's tails) uses the pooled residuals of all groups (`drillpinn estimate`
says so); with fewer than that in all, a level whose tail rank does not exist is unbounded on
that side (null in the file; e.g. the shrunk test pipeline's four calibration wells):
conformal prediction claims nothing it cannot.

The calibration is a small JSON file next to the estimator (`<name>.intervals.json`, written by
the `calibrate` stage), which records the estimator's SHA-256: a calibration is refused for any
other estimator.

**The pair.** The μ that `drillpinn estimate` returns by default is the geometric mean of the
dual PINN's and the CNN's (`combine`; docs/ensemble.md, chosen on validation wells). Its
residuals differ from the dual PINN's alone, so the file holds a second calibration, `pair`, of
the combined μ on the same wells and groups, with the companion's file name (beside the
estimator) and its SHA-256: the pair's interval is given only with those exact bytes.

numpy only, pure functions and a JSON reader; no torch.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from drillpinn.errors import InputError

FORMAT = "drillpinn-intervals"
VERSION = 2  # 2: the group rule (`rule`, `groups`); 1 (regimes only) is still read
READS = (1, 2)
SUFFIX = ".intervals.json"  # models/dual_pinn.estimator -> models/dual_pinn.intervals.json
LEVEL = 0.9  # the level `drillpinn estimate` reports
LEVELS = (0.5, 0.8, 0.9, 0.95)  # the levels calibrated (the calibration plot's points)
OMEGA_C = 1.5  # [rad/s] the reference string's stick threshold, applied to the estimated bit
STUCK_THRESHOLD = 0.02  # estimated stuck fraction from which a window counts as sticking
REGIMES = ("sticks", "turns")
STARTS = ("from_rest", "mid_operation")
# a window starts from rest when |ω_TD| at its first sample is below this fraction of its
# median |ω_TD|: relative, so that sensor noise (up to 0.1 of ω_TD's std in the noise suites
# and the augmentation) does not hide a start-up (docs/intervals.md, "Windows from rest")
REST_FRACTION = 0.1
# how a window's calibration group is named: by its regime alone, or by its regime and start
GROUP_RULES = {
    "regime": REGIMES,
    "regime/start": tuple(f"{r}/{s}" for r in REGIMES for s in STARTS),
}
RULE = "regime/start"  # the calibrate stage's (docs/intervals.md, "Windows from rest")
COEFFICIENTS = ("mu_k", "mu_s")
# the smallest μ taken as a friction coefficient: a point estimate below it is floored before
# the log ratio, and evaluation floors what it hands the simulator (and the filter) here too
MU_FLOOR = 1e-3
PAIR = "pinn_cnn"  # the combined μ's name (the evaluate row, `drillpinn estimate`'s mu_source)
COMPANION = "cnn.estimator"  # the pair's second member, beside the dual PINN's file
# the registered pair's (`serving_pair`) artifact: a folder holding the dual PINN as DUAL_FILE,
# its calibration and COMPANION, which `drillpinn estimate --model models:/…` reads as files
PAIR_ARTIFACT = "pair"
DUAL_FILE = "dual_pinn.estimator"
# the fewest residuals whose equal-tailed quantiles exist at every level: k_lo ≥ 1 at α = 0.05
MIN_WELLS = math.ceil(2 / (1 - max(LEVELS))) - 1


def regime(stuck_fraction: np.ndarray) -> np.ndarray:
    """(well,) regime names from the estimated stuck fraction (well,) in [0, 1]."""
    sticks = np.asarray(stuck_fraction, dtype=float) >= STUCK_THRESHOLD
    return np.where(sticks, REGIMES[0], REGIMES[1])


def regimes_of(omega: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((well,) regime names, (well,) stuck fractions) of estimated fields ω (well, time, depth
    or at least the bit last) on the times t [s from the window start]: the one rule that the
    calibrate stage, `drillpinn estimate` and the evaluation's coverage all apply (the bit is
    stuck below `OMEGA_C`, a window sticks from `STUCK_THRESHOLD`)."""
    from drillpinn import driller

    stuck = np.asarray(driller.stuck_fraction(omega, t, OMEGA_C), dtype=float)
    return regime(stuck), stuck


def combine(members: list[np.ndarray]) -> np.ndarray:
    """The pair's μ: the geometric mean of the members' μ (each (well, 2)), that is the mean of
    log μ̂, each floored at MU_FLOOR (the errors are relative, and the score is a log ratio)."""
    if not members:
        raise ValueError("combine needs at least one member's μ")
    logs = [np.log(np.maximum(np.asarray(m, dtype=float), MU_FLOOR)) for m in members]
    return np.exp(np.mean(logs, axis=0))


def start_of(speed: np.ndarray) -> np.ndarray:
    """(well,) "from_rest" or "mid_operation" of windows' top-drive speeds ω_TD (well, time)
    [rad/s]: a window whose first sample is below `REST_FRACTION` of its median |ω_TD| starts
    with the top drive at rest, a start-up."""
    speed = np.abs(np.asarray(speed, dtype=float))
    if speed.ndim != 2 or speed.shape[1] < 2:
        raise ValueError(f"need (well, time) top-drive speeds, got shape {speed.shape}")
    rest = speed[:, 0] < REST_FRACTION * np.median(speed, axis=1)
    return np.where(rest, STARTS[0], STARTS[1])


@dataclass(frozen=True)
class Groups:
    """The calibration groups of windows (`groups_of`), each (well,)."""

    names: np.ndarray  # the groups of the rule
    regimes: np.ndarray
    starts: np.ndarray
    stuck: np.ndarray  # estimated stuck fractions


def groups_of(omega: np.ndarray, t: np.ndarray, speed: np.ndarray, rule: str = RULE) -> Groups:
    """The calibration groups of windows named by `rule`: the regime of the estimated fields ω
    (as `regimes_of`) and the start of the windows' top-drive speeds (well, time) (`start_of`).
    The one rule the calibrate stage, `drillpinn estimate` and the evaluation all apply."""
    if rule not in GROUP_RULES:
        raise ValueError(f"unknown group rule {rule!r}; allowed: {', '.join(GROUP_RULES)}")
    regimes, stuck = regimes_of(omega, t)
    starts = start_of(speed)
    if starts.shape != regimes.shape:
        raise ValueError(
            f"{starts.shape[0]} windows' speeds for {regimes.shape[0]} estimated fields"
        )
    if rule == "regime":
        names = regimes
    else:
        names = np.array([f"{r}/{s}" for r, s in zip(regimes, starts, strict=True)])
    return Groups(names, regimes, starts, stuck)


def _ranks(n: int, level: float) -> tuple[int, int]:
    """1-based ranks (k_lo, k_hi) of the equal-tailed conformal interval of n residuals; a rank
    outside 1 … n means that bound is unbounded (too few residuals for the level)."""
    alpha = 1.0 - level
    k_lo = math.floor((n + 1) * alpha / 2 + 1e-9)
    k_hi = math.ceil((n + 1) * (1 - alpha / 2) - 1e-9)
    return k_lo, k_hi


def log_ratio(mu_hat: np.ndarray, mu_true: np.ndarray) -> np.ndarray:
    """r = log(μ / μ̂), (well, 2); μ̂ floored at MU_FLOOR."""
    return np.log(np.asarray(mu_true, float) / np.maximum(np.asarray(mu_hat, float), MU_FLOOR))


@dataclass(frozen=True)
class Calibration:
    """Per group and level, the (low, high) log ratios of (μk, μs); see the module docstring.

    Attributes:
        bounds: {group: {level as str: [[lo_k, hi_k], [lo_s, hi_s]]}}, the groups those of
            `rule` (`GROUP_RULES`: the regimes, or regime/start).
        n_wells: {group: calibration wells in it}; pooled: groups that use the pooled bounds.
        estimator_sha256: the estimator file calibrated; source: where the residuals came from.
        pair: the combined μ's calibration (`Pair`), or None (a file written before the pair,
            or a calibration of the dual PINN alone).
    """

    bounds: dict[str, dict[str, list[list[float]]]]
    n_wells: dict[str, int]
    pooled: tuple[str, ...]
    estimator_sha256: str
    source: str
    pair: Pair | None = None
    rule: str = "regime"

    # -----------------------------------------------------------------------------------------
    # fit and apply

    @classmethod
    def fit(
        cls,
        mu_hat: np.ndarray,
        mu_true: np.ndarray,
        groups: np.ndarray,
        estimator_sha256: str,
        source: str,
        rule: str = "regime",
    ) -> Calibration:
        """Calibrate on wells with known μ: mu_hat, mu_true (well, 2), groups (well,) the names
        of `rule`'s groups (`groups_of(...).names`; for the rule "regime", the regimes)."""
        r = log_ratio(mu_hat, mu_true)
        groups = np.asarray(groups)
        if r.ndim != 2 or r.shape[1] != 2 or groups.shape != r.shape[:1]:
            raise ValueError(f"need (well, 2) μ and (well,) groups, got {r.shape}, {groups.shape}")
        if rule not in GROUP_RULES:
            raise ValueError(f"unknown group rule {rule!r}; allowed: {', '.join(GROUP_RULES)}")
        unknown = sorted(set(groups.tolist()) - set(GROUP_RULES[rule]))
        if unknown:
            raise ValueError(
                f"groups {unknown} are not those of rule {rule!r}: {', '.join(GROUP_RULES[rule])}"
            )
        if not np.isfinite(r).all():
            raise ValueError("the calibration wells hold a non-finite μ")
        if len(r) == 0:
            raise ValueError("calibration needs wells with known μ, got none")
        pooled_bounds = _bounds(r)
        bounds, n_wells, pooled = {}, {}, []
        for name in GROUP_RULES[rule]:
            mine = r[groups == name]
            n_wells[name] = len(mine)
            if len(mine) >= MIN_WELLS:
                bounds[name] = _bounds(mine)
            else:
                bounds[name] = pooled_bounds
                pooled.append(name)
        return cls(bounds, n_wells, tuple(pooled), estimator_sha256, source, rule=rule)

    @property
    def groups(self) -> tuple[str, ...]:
        return GROUP_RULES[self.rule]

    def with_pair(
        self,
        mu_pair: np.ndarray,
        mu_true: np.ndarray,
        groups: np.ndarray,
        companion: str,
        companion_sha256: str,
    ) -> Calibration:
        """This calibration with the pair's: the combined μ (well, 2) on the same wells and
        groups, and the companion file's name (beside the estimator) and SHA-256."""
        if not companion or Path(companion).name != companion:
            raise ValueError(f"the companion {companion!r} must be a file name, not a path")
        own = Calibration.fit(
            mu_pair, mu_true, groups, self.estimator_sha256, self.source, self.rule
        )
        return replace(self, pair=Pair(companion, companion_sha256, own))

    def for_mu(self, source: str) -> Calibration:
        """The calibration of the μ named `source`: "dual_pinn" (its own) or `PAIR`.

        Raises:
            ValueError: an unknown `source`, or the pair when this file holds none."""
        if source == PAIR:
            if self.pair is None:
                raise ValueError("this calibration holds no pair")
            return self.pair.calibration
        if source != "dual_pinn":
            raise ValueError(f"unknown μ source {source!r}; allowed: dual_pinn, {PAIR}")
        return self

    def interval(self, mu_hat: np.ndarray, groups: np.ndarray, level: float = LEVEL) -> np.ndarray:
        """(well, 2, 2) [[μk_lo, μk_hi], [μs_lo, μs_hi]] of the point estimates mu_hat (well, 2)
        in the `groups` (well,) of this calibration's rule."""
        key = _level_key(level)
        mu_hat = np.maximum(np.asarray(mu_hat, dtype=float), MU_FLOOR)
        out = np.empty((*mu_hat.shape, 2))
        for i, name in enumerate(np.asarray(groups)):
            if name not in self.bounds:
                raise ValueError(f"unknown group {str(name)!r}; allowed: {', '.join(self.groups)}")
            b = np.asarray(self.bounds[name][key])  # (2 coefficients, 2 bounds)
            out[i] = mu_hat[i][:, None] * np.exp(b)
        return out

    # -----------------------------------------------------------------------------------------
    # files

    def to_json(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": VERSION,
            "method": f"split conformal, equal-tailed, per group ({self.rule}), on "
            "log(mu / mu_hat)",
            "levels": list(LEVELS),
            "rule": self.rule,
            "groups": list(self.groups),
            "regime_rule": {
                "omega_c_rad_per_s": OMEGA_C,
                "stuck_threshold": STUCK_THRESHOLD,
                "sticks": f"estimated stuck fraction >= {STUCK_THRESHOLD:g}",
            },
            **(
                {
                    "start_rule": {
                        "rest_fraction": REST_FRACTION,
                        "from_rest": f"|omega_td| at the window's first sample < {REST_FRACTION:g}"
                        " x its median |omega_td|",
                    }
                }
                if self.rule == "regime/start"
                else {}
            ),
            "bounds": _jsonable(self.bounds),
            "n_wells": self.n_wells,
            "pooled": list(self.pooled),
            "estimator_sha256": self.estimator_sha256,
            "source": self.source,
            **({} if self.pair is None else {"pair": self.pair.to_json()}),
        }

    @classmethod
    def load(cls, path: str | Path, estimator_sha256: str | None = None) -> Calibration:
        """Read a calibration file; with `estimator_sha256`, refuse one made for another model.

        Raises:
            InputError: unreadable, not a calibration of this format version, or another
                estimator's (one line naming the file).
        """
        path = Path(path)
        try:
            doc = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
            raise InputError(f"cannot read the interval calibration {path}: {err}") from err
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            raise InputError(f"{path} is not a drillpinn interval calibration")
        if doc.get("version") not in READS:
            raise InputError(
                f"{path} is an interval calibration of version {doc.get('version')!r}; this "
                f"drillpinn reads versions {', '.join(map(str, READS))}"
            )
        try:
            sha, source = str(doc["estimator_sha256"]), str(doc.get("source", ""))
            rule = str(doc["rule"]) if doc["version"] >= 2 else "regime"
            if rule not in GROUP_RULES:
                raise ValueError(f"unknown group rule {rule!r}")
            _check_thresholds(doc, rule)
            groups = GROUP_RULES[rule]
            pair = None
            if doc.get("pair") is not None:
                p = doc["pair"]
                companion = str(p["companion"])
                if not companion or Path(companion).name != companion:
                    raise ValueError(f"the companion {companion!r} is not a file name")
                own = cls(*_parsed(p, groups), sha, source, rule=rule)
                pair = Pair(companion, str(p["companion_sha256"]), own)
            cal = cls(*_parsed(doc, groups), sha, source, pair, rule)
        except (KeyError, TypeError, ValueError, OverflowError) as err:
            raise InputError(f"{path} is a malformed interval calibration ({err!r})") from err
        if estimator_sha256 is not None and cal.estimator_sha256 != estimator_sha256:
            raise InputError(
                f"{path} calibrates another estimator (sha256 {cal.estimator_sha256[:12]}…, "
                f"this one is {estimator_sha256[:12]}…); rerun `dvc repro calibrate`"
            )
        return cal


@dataclass(frozen=True)
class Pair:
    """The combined μ's calibration (module docstring, "The pair").

    Attributes:
        companion: the second member's file name, in the estimator's folder.
        companion_sha256: its bytes' SHA-256 when calibrated.
        calibration: the combined μ's bounds (the same wells and regimes).
    """

    companion: str
    companion_sha256: str
    calibration: Calibration

    def to_json(self) -> dict[str, Any]:
        own = self.calibration
        return {
            "mu": "geometric mean of the estimator's and the companion's mu (each floored at "
            f"{MU_FLOOR:g})",
            "companion": self.companion,
            "companion_sha256": self.companion_sha256,
            "bounds": _jsonable(own.bounds),
            "n_wells": own.n_wells,
            "pooled": list(own.pooled),
        }


def _parsed(
    doc: dict[str, Any], groups: tuple[str, ...]
) -> tuple[dict, dict[str, int], tuple[str, ...]]:
    """(bounds, n_wells, pooled) of a calibration's JSON (the file's or its pair's)."""
    bounds = {
        name: {_level_key(lv): _checked(doc["bounds"][name][_level_key(lv)]) for lv in LEVELS}
        for name in groups
    }
    n_wells = {name: int(doc["n_wells"][name]) for name in groups}
    if any(n < 0 for n in n_wells.values()):
        raise ValueError(f"negative well counts {n_wells}")
    return bounds, n_wells, tuple(str(p) for p in doc.get("pooled", []))


def _check_thresholds(doc: dict[str, Any], rule: str) -> None:
    """Refuse a file whose groups were drawn with other thresholds than this drillpinn's."""
    regime = doc.get("regime_rule") or {}
    start = doc.get("start_rule") or {}
    recorded = {
        "omega_c_rad_per_s": (regime.get("omega_c_rad_per_s"), OMEGA_C),
        "stuck_threshold": (regime.get("stuck_threshold"), STUCK_THRESHOLD),
    }
    if rule == "regime/start":
        recorded["rest_fraction"] = (start.get("rest_fraction"), REST_FRACTION)
    for name, (value, ours) in recorded.items():
        if value is not None and float(value) != ours:
            raise ValueError(f"its {name} is {value}, this drillpinn's {ours}")


def _level_key(level: float) -> str:
    key = f"{float(level):g}"
    if key not in {f"{lv:g}" for lv in LEVELS}:
        raise ValueError(
            f"level {level:g} is not calibrated; allowed: {', '.join(map(str, LEVELS))}"
        )
    return key


def _bounds(r: np.ndarray) -> dict[str, list[list[float]]]:
    """{level: [[lo, hi] per coefficient]} of the residuals r (n, 2); ∓inf where n is too small
    for that level's tail."""
    srt = np.sort(r, axis=0)
    n = len(r)
    out = {}
    for level in LEVELS:
        k_lo, k_hi = _ranks(n, level)
        out[_level_key(level)] = [
            [
                float(srt[k_lo - 1, c]) if k_lo >= 1 else -math.inf,
                float(srt[k_hi - 1, c]) if k_hi <= n else math.inf,
            ]
            for c in range(2)
        ]
    return out


def _checked(value: Any) -> list[list[float]]:
    """Bounds as read from JSON (null: unbounded) -> two ordered pairs of floats."""
    try:
        b = np.array(
            [
                [-math.inf if v[0] is None else v[0], math.inf if v[1] is None else v[1]]
                for v in value
            ],
            dtype=float,
        )
    except (TypeError, IndexError) as err:
        raise ValueError(f"bounds {value!r} are not two pairs") from err
    if b.shape != (2, 2) or np.isnan(b).any() or (b[:, 0] > b[:, 1]).any():
        raise ValueError(f"bounds {value!r} are not two ordered pairs")
    return b.tolist()


def _jsonable(bounds: dict[str, dict[str, list[list[float]]]]) -> dict[str, Any]:
    """Infinite bounds as null (JSON has no infinity)."""
    return {
        name: {
            k: [[v if math.isfinite(v) else None for v in pair] for pair in b]
            for k, b in lv.items()
        }
        for name, lv in bounds.items()
    }


def sidecar(estimator_path: str | Path) -> Path:
    """The calibration file that belongs to an estimator file (same folder, same stem)."""
    p = Path(estimator_path)
    return (
        p.with_name(p.stem + SUFFIX) if p.suffix == ".estimator" else p.with_name(p.name + SUFFIX)
    )


def sha256_of(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# ---------------------------------------------------------------------------------------------
# coverage


@dataclass(frozen=True)
class Coverage:
    """Fraction of wells whose true value lies in its interval, with its Wilson score interval."""

    level: float
    covered: float
    low: float
    high: float
    n: int
    mean_width_rel: float  # mean (hi − lo) / μ_true

    def as_dict(self) -> dict[str, float]:
        """Plain numbers for JSON; an unbounded interval's width is None."""
        width = self.mean_width_rel if math.isfinite(self.mean_width_rel) else None
        return {
            "level": self.level,
            "covered": self.covered,
            "low": self.low,
            "high": self.high,
            "n": self.n,
            "mean_width_rel": width,
        }

    @property
    def consistent(self) -> bool:
        """Whether the binomial 95 % interval of the coverage contains the nominal level."""
        return self.low <= self.level <= self.high


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval (95 % by default) of a binomial proportion k/n (Wilson 1927)."""
    if n <= 0:
        return float("nan"), float("nan")
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def coverage(intervals: np.ndarray, mu_true: np.ndarray, level: float) -> dict[str, Coverage]:
    """{coefficient: Coverage} of intervals (well, 2, 2) against mu_true (well, 2)."""
    mu_true = np.asarray(mu_true, dtype=float)
    inside = (intervals[..., 0] <= mu_true) & (mu_true <= intervals[..., 1])  # (well, 2)
    width = (intervals[..., 1] - intervals[..., 0]) / mu_true
    out = {}
    n = len(mu_true)
    for c, name in enumerate(COEFFICIENTS):
        k = int(inside[:, c].sum())
        lo, hi = wilson(k, n)
        out[name] = Coverage(
            level, k / n if n else float("nan"), lo, hi, n, float(width[:, c].mean())
        )
    return out
