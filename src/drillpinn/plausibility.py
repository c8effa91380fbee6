"""Is a surface window like the ones the estimator was trained on? Checked before any network runs.

A network returns a confident μ for any input, so `drillpinn estimate` first compares the
window (the record's samples inside it, in SI units) with two expectations:

- **physics**, for every estimator file: a string turning as a whole carries at the surface
  τ = μ·T₁(L), T₁ = Σ fs_unit·Δx/κ the friction torque per unit μ (`evaluation.torque_drag`),
  so for this L the torque lies between steady rotation at the lowest trained μk and break-away
  at the highest trained μs (the μ range from the normaliser: mean ± √3·std, as for L). T₁ is
  taken for the default string (the reference variant); the corrected variant differs by a
  few per cent in the collar, far below the factors checked here. The speed is the training
  set point: the stats' window scale, or for files without stats 60 rpm, the simulate default.
- **the training windows' statistics** (`Envelope.input_stats`, stored by the train stage since
  they were added; `pipeline.train.dataset_input_stats`): scale range, largest torque, noise
  level.

Refusals (`InputError`, exit 2, one line naming the column and the likely mistake) for what
cannot be a drilling record in the stated unit; warnings for what is possible but outside the
training envelope. The thresholds and their reasons are in docs/estimate.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from drillpinn.errors import InputError
from drillpinn.estimate import COLUMNS, RPM_TO_RAD_S, SurfaceRecord, Window
from drillpinn.estimator import Envelope, Estimator
from drillpinn.input_stats import SCALE_LEVEL, InputStats, diff_rms, lag1_autocorrelation
from drillpinn.sim.well import WellProfile

DEFAULT_SET_POINT = 60.0 * RPM_TO_RAD_S  # the simulate default [rad/s]
UNITS = {"omega_td_rad_per_s": "rad/s", "rpm": "rpm", "tau_m_nm": "N·m", "tau_m_knm": "kN·m"}
FLAT_REL = 1e-6  # a channel whose range is below this × its expected scale is a flatline
# Scale: refused beyond this factor outside the expected range. A unit slip is a factor 9.55
# (rpm/rad/s) or 1000 (N·m/kN·m): speed is refused at the geometric middle, √9.55 ≈ 3; the
# torque range spans ~13 (μk_min … μs_max), which leaves 1000/13 ≈ 75 = 10 × 7.5 for a margin.
SPEED_REFUSE = 3.0
# With the training windows' statistics the speed is refused beyond their set-point range by
# this factor instead: a field-scenario model trained at 30–150 rpm refuses below 15 and above
# 300 rpm (beyond any top drive), which catches an rpm column labelled rad/s from 31.4 rpm up.
STATS_SPEED_REFUSE = 2.0
TORQUE_REFUSE = 10.0
SPEED_WARN = 1.25  # set point beyond the trained one by this factor (no stats) …
STATS_SPEED_WARN = 1.1  # … or beyond the training windows' range by this one (stats)
TORQUE_WARN = 2.0  # 90th percentile outside the physics range by this factor
STATS_TORQUE_WARN = 1.25  # largest torque beyond the training windows' largest
NOISE_REFUSE = 0.25  # lag-1 autocorrelation: white noise ≈ 0, training windows ≥ 0.79
NOISE_WARN = 0.6
NOISE_LEVEL_WARN = 3.0  # RMS first difference above the training windows' largest
MIN_SAMPLES = 10  # fewer samples in the window tell nothing about noise
RATE_TOL = 0.01
REST_FRACTION = 0.1  # ω at the window's start above this × set point: not from rest


@dataclass(frozen=True)
class Expectation:
    """What the estimator expects of a window for one L.

    Attributes:
        length: L [m]. torque_range: (steady rotation at μk_min, break-away at μs_max) [N m].
        mu_range: (μk_min, μs_max). speed: the training set point [rad/s]; speed_source: how
            it was found. speed_range: the training windows' range of speed scales [rad/s]
            (None without statistics: one set point).
    """

    length: float
    torque_range: tuple[float, float]
    mu_range: tuple[float, float]
    speed: float
    speed_source: str
    speed_range: tuple[float, float] | None = None


def unit_torque(length: float, envelope: Envelope, well: WellProfile | None = None) -> float:
    """T₁: the surface torque per unit μ of the default string sliding as a whole [N m], in
    `well` (default: the estimator's survey)."""
    from drillpinn.evaluation.torque_drag import unit_friction_torque
    from drillpinn.physics.profile import StringProfile
    from drillpinn.sim.params import StringParams

    survey = envelope.well if well is None else well
    profile = StringProfile.from_params(StringParams(), [float(length)], survey)
    return float(unit_friction_torque(profile)[0])


SURVEY_TORQUE_WARN = 0.05  # a survey whose T₁ differs from the trained survey's by this fraction
SURVEY_INC_WARN_DEG = 5.0  # … or whose inclination exceeds the trained survey's by this much


# A survey's shape (survey_shape) this far outside a training range is warned on; closer than
# that is rounding (a survey file's stations, the drawn ranges' floats).
SHAPE_TOLERANCE = {"max_inclination_deg": 1.0, "kickoff_m": 25.0, "max_build_deg_per_30m": 0.1}
_SHAPE_WORDS = {  # feature: (label, unit, format)
    "max_inclination_deg": ("largest inclination", "°", "{:.0f}"),
    "kickoff_m": ("kick-off depth", " m", "{:.0f}"),
    "max_build_deg_per_30m": ("sharpest build or drop", "°/30 m", "{:.2g}"),
}


def shape_outside(shape: dict[str, float], ranges) -> list[str]:
    """One phrase per shape feature beyond its training range by more than SHAPE_TOLERANCE
    ('kick-off depth 60 m, against 200–1200 m in the training wells'); [] without ranges."""
    phrases = []
    for name, (label, unit, fmt) in _SHAPE_WORDS.items():
        if not ranges or name not in ranges:
            continue
        low, high = (float(v) for v in ranges[name])
        value = float(shape[name])
        if low - SHAPE_TOLERANCE[name] <= value <= high + SHAPE_TOLERANCE[name]:
            continue
        phrases.append(
            f"{label} {fmt.format(value)}{unit}, against {fmt.format(low)}–{fmt.format(high)}"
            f"{unit} in the training wells"
        )
    return phrases


def survey_check(
    well: WellProfile, envelope: Envelope, length: float, physics=None
) -> tuple[dict, list[str]]:
    """How the user's survey differs from the one the networks were trained on, at L.

    With `physics` (the estimator's `models.inputs.PhysicsInputs`) the networks take the
    geometry as log T₁: the survey is compared with the training wells' range of T₁ instead,
    and the JSON says the survey was given to the networks (`physics_survey_check`).

    The networks take no geometry (issue 15): they assume the trained survey. What μ
    multiplies is the friction-limit profile along the string, whose integral is T₁ (the
    steady-rotation torque per unit μ); a survey with another T₁ at this L makes the torque the
    networks read mean another μ, roughly μ_true ≈ μ̂ · T₁(trained) / T₁(yours) in the
    soft-string picture (not validated: a warning, not a correction).

    Returns:
        ({name, stations, max_inclination_deg, unit_torque_Nm, trained_survey,
        trained_unit_torque_Nm, unit_torque_ratio}, warnings).
    """
    if physics is not None:
        shapes = None if envelope is None else envelope.shape_ranges
        return physics_survey_check(well, length, physics, shapes)
    trained = envelope.well
    t1, t1_trained = unit_torque(length, envelope, well), unit_torque(length, envelope)
    ratio = t1 / t1_trained
    inc, inc_trained = max(well.inclination_deg), max(trained.inclination_deg)
    info = {
        "name": well.name,
        "stations": len(well.md),
        "max_inclination_deg": float(inc),
        "unit_torque_Nm": t1,
        "trained_survey": trained.name,
        "trained_unit_torque_Nm": t1_trained,
        "unit_torque_ratio": ratio,
    }
    warnings = []
    if abs(ratio - 1) > SURVEY_TORQUE_WARN:
        warnings.append(
            f"survey {well.name!r}: its friction torque per unit μ at L = {length:g} m is "
            f"{ratio:.2f}× that of {trained.name!r}, the only survey the model was trained on; "
            "the networks do not take the geometry, so expect μ errors of the order of "
            f"{100 * abs(1 - 1 / ratio):.0f} % (soft string: μ ≈ μ̂ / {ratio:.2f})"
        )
    if inc > inc_trained + SURVEY_INC_WARN_DEG:
        warnings.append(
            f"survey {well.name!r}: inclination up to {inc:.0f}° against {inc_trained:.0f}° in "
            f"{trained.name!r}, the trained survey; the estimate is an extrapolation"
        )
    return info, warnings


def missing_survey_check(envelope: Envelope, physics=None) -> list[str]:
    """The warning for an estimate run without the user's survey (`--well`), when the answer
    depends on it: the networks take the geometry (`physics`), or were trained on drawn
    surveys, so the default survey the estimate assumed is one of many shapes, not the model's
    only one. A model trained on one survey and blind to the geometry assumes that survey,
    which the JSON names (`model.well`): no warning."""
    drawn = envelope.surveys == "drawn"
    if physics is None and not drawn:
        return []
    why = [
        reason
        for reason, applies in (
            ("takes the well's geometry as input", physics is not None),
            ("was trained on drawn surveys of many shapes", drawn),
        )
        if applies
    ]
    return [
        f"no survey given: the estimate assumed {envelope.well.name!r} as the well's survey, "
        f"but the model {' and '.join(why)}; μ is only right for a well of that shape: pass "
        "--well survey.csv (columns md_m, inc_deg)"
    ]


def physics_survey_check(
    well: WellProfile, length: float, physics, shape_ranges=None
) -> tuple[dict, list[str]]:
    """`survey_check` for networks that take the geometry (`train.physics_inputs`): T₁ of this
    survey at L against the training wells' range, and its shape down to L (largest
    inclination, kick-off depth, sharpest build; `survey_shape`) against the training wells'
    `shape_ranges` (the envelope's; None in estimators written before they were stored); a
    warning for each outside."""
    from drillpinn.survey_shape import shape_features

    t1 = float(physics.t1([float(length)], [well])[0])
    low, high = (math.exp(v) for v in physics.log_t1_range)
    shape = shape_features(well, length)
    info = {
        "name": well.name,
        "stations": len(well.md),
        "max_inclination_deg": float(max(well.inclination_deg)),
        "unit_torque_Nm": t1,
        "given_to_networks": True,
        "trained_unit_torque_range_Nm": [low, high],
        "shape": shape,
    }
    if shape_ranges is not None:
        info["trained_shape_ranges"] = {k: list(v) for k, v in shape_ranges.items()}
    warnings = []
    if not low <= t1 <= high:
        warnings.append(
            f"survey {well.name!r}: its friction torque per unit μ at L = {length:g} m, "
            f"{t1:.4g} N m, is outside the training wells' {low:.4g}–{high:.4g} N m; the "
            "estimate is an extrapolation"
            + (" (a near-vertical string shows little friction to read μ from)" if t1 < low else "")
        )
    beyond = shape_outside(shape, shape_ranges)
    if beyond:
        warnings.append(
            f"survey {well.name!r} down to L = {length:g} m has a shape unlike the training "
            f"wells': {'; '.join(beyond)}; the estimate is an extrapolation"
        )
    return info, warnings


def expectation(
    estimator: Estimator, length: float, well: WellProfile | None = None
) -> Expectation:
    """The torque range for L (in `well`, default the estimator's survey) and the set point of
    the training runs."""
    norm = estimator.norm
    half = math.sqrt(3)  # μ uniform on [a, b]: mean ± √3·std
    mu_k_min = max(norm.mu_mean[0] - half * norm.mu_std[0], 0.01)
    mu_s_max = norm.mu_mean[1] + half * norm.mu_std[1]
    t1 = unit_torque(length, estimator.envelope, well)
    stats = estimator.envelope.input_stats
    if stats is None:
        speed, source, speed_range = DEFAULT_SET_POINT, "the simulate default", None
    else:
        speed, source = float(np.mean(stats.speed.p90_range)), "the training windows"
        speed_range = stats.speed.p90_range
    return Expectation(
        float(length),
        (mu_k_min * t1, mu_s_max * t1),
        (mu_k_min, mu_s_max),
        speed,
        source,
        speed_range,
    )


@dataclass(frozen=True)
class _Channel:
    """One channel of the window: its raw samples [SI] and the column it came from."""

    role: str
    column: str
    values: np.ndarray

    @cached_property
    def scale(self) -> float:
        """The channel's scale: its `SCALE_LEVEL` quantile [SI] (read by several checks)."""
        return float(np.quantile(self.values, SCALE_LEVEL))

    @property
    def factor(self) -> float:
        """SI per column unit."""
        return COLUMNS[self.role].get(self.column.lower(), 1.0)

    @property
    def unit(self) -> str:
        return UNITS.get(self.column.lower(), "rad/s" if self.role == "speed" else "N·m")

    def shown(self, si: float) -> str:
        """An SI value in the column's own unit."""
        return f"{si / self.factor:.3g} {self.unit}"


def check_window(
    record: SurfaceRecord,
    window: Window,
    estimator: Estimator,
    length: float,
    well: WellProfile | None = None,
) -> list[str]:
    """Refuse a window that cannot be a record in its stated units; warn where it leaves the
    training envelope. `well`: the user's survey for the expected torque (default: the
    estimator's).

    Raises:
        InputError: flatline, noise only, reversed sign, speed or torque scale off by a unit
            factor (the message names the column and the likely fix).
    """
    exp = expectation(estimator, length, well)
    stats = estimator.envelope.input_stats
    inside = (record.t >= window.t_start - 1e-9) & (record.t <= window.t_end + 1e-9)
    speed = _Channel("speed", record.columns.get("speed", "speed"), record.omega_td[inside])
    torque = _Channel("torque", record.columns.get("torque", "torque"), record.tau_m[inside])
    _check_flat(speed, exp.speed)
    _check_flat(torque, exp.torque_range[0])
    at_model_rate = window.input_rate_hz >= window.rate_hz * (1 - RATE_TOL)
    warnings = _check_noise(window, speed, torque, at_model_rate, stats)
    for channel in (speed, torque):
        median = float(np.median(channel.values))
        if median < 0:
            raise InputError(
                f"column {channel.column}: median {channel.shown(median)} is negative: reversed "
                f"sign (the model was trained on positive speed and torque); negate the column"
            )
    _check_speed_scale(speed, exp)
    _check_torque_scale(torque, exp)
    warnings += _speed_warnings(speed, exp, stats)
    warnings += _torque_warnings(torque, exp, stats)
    warnings += _rate_warnings(window)
    return warnings


def _check_flat(channel: _Channel, scale: float) -> None:
    spread = float(np.ptp(channel.values))
    if spread <= FLAT_REL * scale:
        raise InputError(
            f"column {channel.column}: constant at {channel.shown(float(channel.values[0]))} "
            "over the whole window (a flatline: a dead sensor or a stopped logger); the model "
            "needs the record of a start-up"
        )


def _check_noise(
    window: Window,
    speed: _Channel,
    torque: _Channel,
    at_model_rate: bool,
    stats: InputStats | None,
) -> list[str]:
    """Noise only is refused, noisier than training warned. Below the model's rate only the
    torque is judged: the PI-held speed's fast ripple decorrelates at 1–2 Hz."""
    warnings = []
    for c, channel in enumerate((speed, torque)):
        if not at_model_rate and channel.role == "speed":
            continue
        # at or above the model's rate the window is point-sampled, so its noise is the record's
        values = window.surface[:, c] if at_model_rate else channel.values
        if values.size < MIN_SAMPLES:
            continue
        rho = float(lag1_autocorrelation(values))
        if rho < NOISE_REFUSE:
            raise InputError(
                f"column {channel.column}: no structure (lag-1 autocorrelation {rho:.2f}; a "
                f"clean record's is above {NOISE_WARN:g}): it looks like noise only, not a "
                "drilling record"
            )
        if rho < NOISE_WARN:
            warnings.append(
                f"column {channel.column} is noisy (lag-1 autocorrelation {rho:.2f}, below "
                f"{NOISE_WARN:g}); the model was trained on clean simulated signals"
            )
        elif stats is not None and at_model_rate:
            level = float(diff_rms(values))
            trained = (stats.speed, stats.torque)[c].diff_rms_max
            if level > NOISE_LEVEL_WARN * trained:
                warnings.append(
                    f"column {channel.column} is noisier than any training window (RMS step "
                    f"{channel.shown(level)}, training at most {channel.shown(trained)}); the "
                    "model was trained on clean simulated signals"
                )
    return warnings


def _check_speed_scale(speed: _Channel, exp: Expectation) -> None:
    scale = speed.scale
    if exp.speed_range is None:
        lo, hi, factor = exp.speed, exp.speed, SPEED_REFUSE
        expected = f"≈ {exp.speed:.3g} rad/s = {exp.speed / RPM_TO_RAD_S:.3g} rpm"
    else:
        (lo, hi), factor = exp.speed_range, STATS_SPEED_REFUSE
        expected = f"{lo:.3g}–{hi:.3g} rad/s = {lo / RPM_TO_RAD_S:.3g}–{hi / RPM_TO_RAD_S:.3g} rpm"
    if lo / factor <= scale <= hi * factor:
        return
    to_rpm = 1 / RPM_TO_RAD_S

    def inside(value: float) -> bool:
        return lo / factor <= value <= hi * factor

    if speed.column.lower() == "omega_td_rad_per_s" and inside(scale / to_rpm):
        what, fix = "looks like rpm", "rename it rpm"
    elif speed.column.lower() == "rpm" and inside(scale * to_rpm):
        what, fix = "looks like rad/s", "rename it omega_td_rad_per_s"
    else:
        ratio = scale / (lo if scale < lo else hi)
        what = f"is {ratio:.3g} × the {'lowest' if scale < lo else 'highest'} expected speed"
        fix = "check the column's unit"
    raise InputError(
        f"column {speed.column}: 90th percentile {speed.shown(scale)} {what} (expected "
        f"{expected}, {exp.speed_source}); {fix}"
    )


def _check_torque_scale(torque: _Channel, exp: Expectation) -> None:
    scale = torque.scale
    lo, hi = exp.torque_range
    if lo / TORQUE_REFUSE <= scale <= hi * TORQUE_REFUSE:
        return
    name = torque.column.lower()
    if name == "tau_m_nm" and lo / TORQUE_REFUSE <= scale * 1e3 <= hi * TORQUE_REFUSE:
        what, fix = "looks like kN·m", "rename it tau_m_kNm"
    elif name == "tau_m_knm" and lo / TORQUE_REFUSE <= scale / 1e3 <= hi * TORQUE_REFUSE:
        what, fix = "looks like N·m", "rename it tau_m_Nm"
    else:
        what = f"is far {'below' if scale < lo else 'above'} the expected range"
        fix = "check the column's unit and --length"
    raise InputError(
        f"column {torque.column}: 90th percentile {torque.shown(scale)} {what} (expected "
        f"{_range(exp)} for L = {exp.length:g} m); {fix}"
    )


def _speed_warnings(speed: _Channel, exp: Expectation, stats: InputStats | None) -> list[str]:
    scale = speed.scale
    if stats is None:
        lo, hi = exp.speed / SPEED_WARN, exp.speed * SPEED_WARN
    else:
        lo, hi = stats.speed.p90_range
        lo, hi = lo / STATS_SPEED_WARN, hi * STATS_SPEED_WARN
    warnings = []
    if not lo <= scale <= hi:
        warnings.append(
            f"the speed set point ≈ {scale / RPM_TO_RAD_S:.3g} rpm (90th percentile of "
            f"{speed.column}) is outside the trained {lo / RPM_TO_RAD_S:.3g}–"
            f"{hi / RPM_TO_RAD_S:.3g} rpm; the estimate is an extrapolation"
        )
    start = float(speed.values[0])
    trained_start = None if stats is None else stats.start_speed_max
    if trained_start is None or trained_start <= REST_FRACTION * exp.speed:
        # trained on windows from rest (or not recorded): a turning start is outside
        if start > REST_FRACTION * exp.speed:
            warnings.append(
                f"the window starts turning at {speed.shown(start)}, not from rest; the model "
                "was trained on windows that start from rest"
            )
    elif abs(start) > STATS_SPEED_WARN * trained_start:
        warnings.append(
            f"the window starts turning at {speed.shown(start)}, faster than any training "
            f"window started ({speed.shown(trained_start)}); the estimate is an extrapolation"
        )
    return warnings


def _torque_warnings(torque: _Channel, exp: Expectation, stats: InputStats | None) -> list[str]:
    scale = torque.scale
    lo, hi = exp.torque_range
    if not lo / TORQUE_WARN <= scale <= hi * TORQUE_WARN:
        return [
            f"the torque's 90th percentile {torque.shown(scale)} is outside {_range(exp)} "
            f"expected for L = {exp.length:g} m over the trained friction "
            f"(μk ≥ {exp.mu_range[0]:.2g}, μs ≤ {exp.mu_range[1]:.2g}); the estimate is an "
            "extrapolation"
        ]
    if stats is not None:
        peak, trained = float(torque.values.max()), stats.torque.quantile(1.0)
        if peak > STATS_TORQUE_WARN * trained:
            return [
                f"the torque reaches {torque.shown(peak)}, beyond the largest of the training "
                f"windows ({torque.shown(trained)}); the estimate is an extrapolation"
            ]
    return []


def _rate_warnings(window: Window) -> list[str]:
    rate, model = window.input_rate_hz, window.rate_hz
    if rate < model * (1 - RATE_TOL):
        return [
            f"the record's {rate:.4g} Hz is below the {model:.4g} Hz the model was trained on: "
            f"the window was interpolated, and what happens faster than {rate / 2:.3g} Hz "
            "(stick-slip transitions, wave reflections) is missing"
        ]
    if rate > model * (1 + RATE_TOL):
        return [
            f"the record's {rate:.4g} Hz was sampled down to the model's {model:.4g} Hz without "
            f"a low-pass filter (as the clean training data were); noise above "
            f"{model / 2:.3g} Hz aliases into the window"
        ]
    return []


def _range(exp: Expectation) -> str:
    lo, hi = (f"{v:.2g}".replace("e+0", "e").replace("e+", "e") for v in exp.torque_range)
    return f"{lo}–{hi} N·m"
