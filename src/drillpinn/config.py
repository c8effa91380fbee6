"""Typed, validated configuration: one model per `params.yaml` section.

pydantic (already installed as an MLflow dependency) gives strict typing, range checks and error
messages that name the key, the value and what is allowed; `load_params` turns them into one
`ConfigError` listing every problem before any stage does work. `params.yaml` is read only here
and by the stage scripts, never by library code.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)

from drillpinn.errors import InputError
from drillpinn.sim.params import NumericsParams, StringParams
from drillpinn.sim.well import NAMED_WELLS

PositiveFloat = Annotated[float, Field(gt=0)]
Fraction = Annotated[float, Field(gt=0, lt=1)]


class ConfigError(InputError):
    """Invalid parameters; the message names each bad key, its value and what is allowed."""


class Section(BaseModel):
    """Base of every section: unknown keys, wrong types and NaN/inf are errors."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


def _ordered(bounds: list) -> list:
    if bounds[0] > bounds[1]:
        raise ValueError(f"low = {bounds[0]} exceeds high = {bounds[1]}; need [low, high]")
    return bounds


def _range(low: float, high: float | None = None):
    """A [low, high] pair, low <= high, each at least `low` (and at most `high`)."""
    item = (
        Annotated[float, Field(ge=low)]
        if high is None
        else Annotated[float, Field(ge=low, le=high)]
    )
    return Annotated[list[item], Field(min_length=2, max_length=2), AfterValidator(_ordered)]


# the longest record before a field window [s]: a well's cost grows with its record
# (300 s by default, docs/scenarios.md); an hour is far beyond any stated use
MAX_WINDOW_START_S = 3600.0


class FieldScenario(Section):
    """The field-ready scenario (issue 14, docs/scenarios.md): each well is a record of
    `window_start_s + simulate.duration` seconds under a set-point schedule, of which the last
    `simulate.duration` seconds are the training window. Every value is drawn per well, seeded."""

    rpm: _range(1.0) = Field(description="set points ~ U[low, high] [rpm]")
    hold_s: _range(1.0) = Field(description="time between set-point changes ~ U [s]")
    step_fraction: float = Field(ge=0, le=1, description="changes that are steps; others ramps")
    ramp_s: _range(0.01) = Field(description="ramp duration ~ U [s]")
    window_start_s: _range(0.0, MAX_WINDOW_START_S) = Field(
        description="window start ~ U, whole seconds [s]"
    )
    from_rest: float = Field(ge=0, le=1, description="windows that start at 0 s, from rest")
    omega_c: _range(0.01) = Field(description="stick/slip threshold ~ U [rad/s]")
    gain_factor: _range(0.01) = Field(
        description="kp, ki = reference gains × f, f ~ log-U, each drawn on its own"
    )

    @model_validator(mode="after")
    def _whole_second(self) -> FieldScenario:
        low, high = self.window_start_s
        if math.ceil(low) > math.floor(high):
            raise ValueError(
                f"window_start_s = [{low:g}, {high:g}] holds no whole second (window starts "
                "are drawn on whole seconds); widen it to include one, e.g. "
                f"[{math.floor(low):g}, {math.ceil(high):g}]"
            )
        return self


class SurveyRanges(Section):
    """Ranges a drawn survey is sampled from (docs/surveys.md, `sim.surveys.draw_surveys`):
    vertical to the kick-off, a build at a drawn rate to a drawn inclination, a tangent; with
    probability `second_p` a second segment after a drawn tangent length that drops (S-shape,
    probability `drop_p` among second segments) or builds further by a drawn change."""

    kickoff_m: _range(0.0) = Field(description="kick-off depth ~ U [m]")
    build_deg_per_30m: _range(0.01, 30.0) = Field(description="build/drop rate ~ U [deg/30 m]")
    final_inc_deg: _range(0.0, 90.0) = Field(description="inclination after the build ~ U [deg]")
    second_p: float = Field(ge=0, le=1, description="wells with a second segment")
    drop_p: float = Field(ge=0, le=1, description="second segments that drop (the rest build)")
    tangent_m: _range(0.0) = Field(description="tangent before the second segment ~ U [m]")
    second_change_deg: _range(0.0, 90.0) = Field(
        description="inclination change of the second segment ~ U [deg], within 0-90 deg"
    )


class SurveyConfig(Section):
    """Which survey each well is simulated on: `well` (the one `simulate.well` for every well)
    or `drawn` (one survey per well from `drawn`'s ranges, stored in the dataset)."""

    mode: Literal["well", "drawn"]
    drawn: SurveyRanges


class SimulateConfig(Section):
    """Dataset generation: the field-ready scenario by default, the paper's dataset
    (design.md decision 4) with `scenario: paper`."""

    seed: int = Field(ge=0)
    scenario: Literal["field", "paper"] = Field(
        description="field: schedules, mid-operation windows, per-well ω_c and PI gains; "
        "paper: from rest at `rpm`, one `omega_c`, the reference gains"
    )
    field: FieldScenario
    n_wells: int = Field(ge=1)
    length_min: float = Field(
        gt=230.0, description="field scenario: L ~ U[length_min, length_max] [m]"
    )
    length_max: float = Field(gt=230.0)
    paper_length: _range(230.01) = Field(
        description="the paper scenario's L ~ U[low, high] [m] on `well`, also that of every "
        "suite but unseen_shapes (the suites keep their wells whatever training draws)"
    )
    mu_s_min: PositiveFloat
    mu_s_max: PositiveFloat
    ratio_min: float = Field(gt=0, le=1, description="mu_k = r·mu_s, r ~ U[ratio_min, ratio_max]")
    ratio_max: float = Field(gt=0, le=1)
    omega_c: PositiveFloat
    rpm: PositiveFloat
    duration: PositiveFloat
    surface_rate_hz: int = Field(ge=1, le=100)
    well: str = Field(min_length=1, description="wellB or a survey CSV path")
    survey: SurveyConfig
    variant: Literal["reference", "corrected"]
    n_cells: int = Field(ge=10)
    label_dt: PositiveFloat
    label_depths: int = Field(ge=2)

    @model_validator(mode="before")
    @classmethod
    def _paper_preset(cls, data):
        """`scenario: paper` is one switch (issue 14 item 3, issue 15 item 1): the paper's
        wells are all on `well` (wellB by default) with L ~ U[paper_length], whatever
        `survey.mode` and `length_min/max` (the field scenario's) say."""
        if isinstance(data, dict) and data.get("scenario") == "paper":
            data = dict(data)
            survey = data.get("survey")
            if isinstance(survey, dict) and survey.get("mode") == "drawn":
                data["survey"] = {**survey, "mode": "well"}
            low_high = data.get("paper_length")
            if isinstance(low_high, (list, tuple)) and len(low_high) == 2:
                data["length_min"], data["length_max"] = low_high
        return data

    @model_validator(mode="after")
    def _ranges(self) -> SimulateConfig:
        if self.well not in NAMED_WELLS and not self.well.lower().endswith(".csv"):
            raise ValueError(
                f"well = {self.well!r} is unknown; allowed: {', '.join(NAMED_WELLS)} or a "
                "survey .csv path"
            )
        for low, high in (
            ("length_min", "length_max"),
            ("mu_s_min", "mu_s_max"),
            ("ratio_min", "ratio_max"),
        ):
            if getattr(self, low) > getattr(self, high):
                raise ValueError(
                    f"{low} = {getattr(self, low)} exceeds {high} = {getattr(self, high)}; "
                    f"need {low} <= {high}"
                )
        kickoff = self.survey.drawn.kickoff_m[1]
        if self.survey.mode == "drawn" and kickoff >= self.length_min:
            raise ValueError(
                f"survey.drawn.kickoff_m reaches {kickoff:g} m, not above length_min = "
                f"{self.length_min:g} m: a string ending above its kick-off is vertical, with no "
                "friction to learn μ from; need kickoff_m's high < length_min"
            )
        if 100 % self.surface_rate_hz:
            raise ValueError(
                f"surface_rate_hz = {self.surface_rate_hz} must divide the simulator's 100 Hz "
                "(allowed: 1, 2, 4, 5, 10, 20, 25, 50, 100)"
            )
        for name in ("duration", "label_dt"):
            steps = getattr(self, name) / 0.01
            if abs(steps - round(steps)) > 1e-6:
                raise ValueError(f"{name} = {getattr(self, name)} must be a multiple of 0.01 s")
        ratio = self.duration / self.label_dt
        if abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(f"label_dt = {self.label_dt} must divide duration = {self.duration}")
        per_second = 1.0 / self.label_dt
        if self.scenario == "field" and abs(per_second - round(per_second)) > 1e-6:
            raise ValueError(
                f"label_dt = {self.label_dt} must divide 1 s (the field scenario's windows "
                "start on whole seconds)"
            )
        return self

    def string_params(self) -> StringParams:
        """The simulator's parameter object for this dataset."""
        return StringParams.for_variant(
            self.variant,
            omega_c=self.omega_c,
            numerics=NumericsParams(n_cells=self.n_cells),
        )


class SplitConfig(Section):
    """Seeded well-level train/validation split."""

    seed: int = Field(ge=0)
    val_fraction: Fraction


class CalibrationConfig(Section):
    """The calibration wells of the μ intervals: the `simulate` scenario with their own seed and
    count, simulated into data/calibration/ by the `simulate_calibration` stage. Only the
    calibrate stage reads them: no training, early stopping, tuning or promotion has seen
    them, so a model chosen for its validation score (Optuna, the promotion rule) does not make
    its intervals optimistic, as a calibration on the validation wells did (README, 2026-12-22:
    μs test coverage 83 % at 90 %)."""

    seed: int = Field(ge=0)
    n_wells: int = Field(ge=1)


class TestConfig(Section):
    """The held-out test wells (design.md decision 13): the `simulate` scenario with their own
    seed and count, simulated into data/test/ by the `simulate_test` stage. Nothing but the
    evaluate stage reads them: training, early stopping, model selection, tuning and every
    development experiment see the train/validation wells of `simulate` only."""

    seed: int = Field(ge=0)
    n_wells: int = Field(ge=1)


class UnseenShapes(Section):
    """The unseen_shapes suite: drawn surveys and lengths, ranges partly outside training's."""

    length: _range(230.01) = Field(description="L ~ U[low, high] [m]")
    survey: SurveyRanges

    @model_validator(mode="after")
    def _inclined(self) -> UnseenShapes:
        if self.survey.kickoff_m[1] >= self.length[0]:
            raise ValueError(
                f"survey.kickoff_m reaches {self.survey.kickoff_m[1]:g} m, not above the "
                f"shortest L = {self.length[0]:g} m: a vertical string has no friction to "
                "estimate μ from; need kickoff_m's high < length's low"
            )
        return self


class SuitesConfig(Section):
    """Out-of-distribution test suites (issue 14): each its own seeded set of wells, the
    paper protocol (`simulate` with `scenario: paper`) with one condition changed, simulated
    into data/suites/<suite>/ and read by the evaluate stage only. Suites: paper (the paper
    protocol itself), mid_operation (the last `simulate.duration` s of a `mid_operation_s`
    record), rpm_<v> per set point, noise_<level> per level, logger (the record sampled at
    `logger_hz` and resampled as `estimate` does), omega_c (a stick/slip threshold outside
    the training range)."""

    seed: int = Field(ge=0)
    n_wells: int = Field(ge=1)
    mid_operation_s: PositiveFloat = Field(description="record length of the mid-operation suite")
    rpm: list[PositiveFloat] = Field(min_length=1, description="set points [rpm], one suite each")
    noise: list[PositiveFloat] = Field(
        min_length=1,
        description="white-noise std as a fraction of each surface channel's training std",
    )
    logger_hz: PositiveFloat
    omega_c: PositiveFloat = Field(description="stick/slip threshold [rad/s] of the omega_c suite")
    unseen_shapes: UnseenShapes


class AugmentConfig(Section):
    """Measurement effects on the input surface signals of training batches
    (`drillpinn.data.augment`); labels, μ and the boundary residual's τ_m stay clean, and
    validation batches are never augmented. The rates must divide simulate.surface_rate_hz."""

    enabled: bool
    p: float = Field(ge=0, le=1, description="probability that a well of a batch is augmented")
    noise_max: float = Field(ge=0, description="largest noise std, fraction of channel std")
    gain_max: float = Field(ge=0, lt=1, description="largest relative gain error (±)")
    offset_max: float = Field(ge=0, description="largest offset, fraction of channel std (±)")
    quant_omega: float = Field(ge=0, description="largest quantisation step of ω_TD [rad/s]")
    quant_tau: float = Field(ge=0, description="largest quantisation step of τ_m [N m]")
    rates_hz: list[PositiveFloat] = Field(min_length=1, description="logger rates [Hz]")


# Train params that say how training is scheduled, not what it produces: they stay out of the
# training fingerprint and the checkpoints' hyper-parameters, so the same weights give the same
# files whichever way they were trained.
RUN_ONLY = frozenset({"parallel_estimators"})


class TrainConfig(Section):
    """Training of the dual PINN and the CNN baseline (paper §3.2 defaults)."""

    seed: int = Field(ge=0)
    # torch's intra-op threads in train and evaluate: floating-point reductions are summed in a
    # thread-count-dependent order, so bit-exact reruns need the same count (README)
    num_threads: int = Field(ge=1, le=256)
    epochs: int = Field(ge=1)
    batch_size: int = Field(ge=1)
    lr: PositiveFloat
    lr_state: PositiveFloat = Field(description="learning rate of the state network (network 2)")
    weight_decay: float = Field(ge=0)
    optimizer: Literal["adamw", "adam"]
    lr_schedule: Literal["constant", "cosine"]
    grad_clip: float = Field(ge=0, description="0 disables clipping")
    # loss weights L = w_l2·L_L2 + w_data·L_D + w_pde·L_PDE + w_bc·L_BC
    w_l2: float = Field(ge=0)
    w_data: float = Field(ge=0)
    w_pde: float = Field(ge=0)
    w_bc: float = Field(ge=0)
    balancing: Literal["none", "relobralo"]
    physics_to_param_net: bool
    n_data_points: int = Field(ge=1, description="label points per well per step")
    label_depth_weight: float = Field(
        default=0.0,
        ge=0,
        description="label points drawn with depth density ∝ 1 + a·x/L (0: uniform)",
    )
    n_collocation: int = Field(ge=1, description="interior residual points per well per step")
    # architecture (both transformers share the encoder sizes)
    patch_len: int = Field(ge=1)
    d_model: int = Field(ge=1)
    n_heads: int = Field(ge=1)
    n_layers: int = Field(ge=1)
    dim_ff: int = Field(ge=1)
    state_head: Literal["local", "fourier"] = Field(
        description="state network head: local (time-local decoder, exact BCs) | fourier (paper)"
    )
    state_lift: Literal["surface", "sideways", "sideways_omega"] = Field(
        default="surface",
        description="local head: the field the network corrects: the measured surface carried "
        "down as a rigid body (surface), marched down the string along the wave equation's "
        "characteristics (sideways; physics/sideways.py), or ω marched and τ rigid "
        "(sideways_omega)",
    )
    n_modes: int = Field(ge=1, description="Fourier head: modes")
    n_basis: int = Field(ge=1, description="local head: depth basis functions per channel")
    knots_per_patch: int = Field(ge=1, description="local head: time controls per token")
    boundary_smoothing: Literal["central", "adaptive"] = Field(
        description="local head, in training: the measured boundary from the raw samples "
        "(central) or a Savitzky-Golay filter picked per well by its measured noise (adaptive)"
    )
    inference_smoothing: Literal["central", "adaptive"] = Field(
        description="local head, in the exported estimator: how it reads the measured boundary "
        "(not part of the training fingerprint: changing it only re-exports)"
    )
    state_blend: Literal["none", "sideways"] = Field(
        default="none",
        description="dual PINN, in the exported estimator: the field as the state network gives "
        "it (none) or blended with the sideways march by depth weights fitted on the validation "
        "wells at export (sideways; state_blend.py; not part of the training fingerprint)",
    )
    physics_inputs: bool = Field(
        description="both estimators also get τ_m/T₁, (τ_m − J_TD·dω_TD/dt)/T₁ and log T₁ "
        "(T₁: friction torque per unit μ of this L and survey; models/inputs.py)"
    )
    trunk_geometry: bool = Field(
        default=False,
        description="local head: the depth trunk is conditioned on the geometry scalars too "
        "(log T₁ and the profile), not only L̂ and μ̂",
    )
    geometry_profile: int = Field(
        default=0,
        ge=0,
        le=64,
        description="physics inputs: the inclination profile 2·sin θ − 1 at this many even "
        "depths along the string, after log T₁ among the scalars (0: none)",
    )
    cnn_channels: list[Annotated[int, Field(ge=1)]] = Field(min_length=1)
    cnn_kernel: int = Field(ge=1)
    cnn_lr: PositiveFloat = Field(
        default=1e-3,
        description="learning rate of the CNN baseline: its own key, so that tuning the dual "
        "PINN's lr leaves the baseline's protocol (paper §3.2: 1e-3) where it was",
    )
    # hardware / scale-out (design.md decision 11)
    accelerator: Literal["cpu", "gpu", "auto"]
    devices: int = Field(ge=1)
    num_nodes: int = Field(ge=1)
    strategy: str = Field(min_length=1)
    num_workers: int = Field(ge=0)
    parallel_estimators: bool = Field(
        default=False,
        description="train the CNN in a second process beside the dual PINN (one device, "
        "CPU, no DDP): the same weights as one after the other, in the time of the longer "
        "(how training is scheduled, not what it produces: outside the fingerprint and the "
        "checkpoints' hyper-parameters, RUN_ONLY)",
    )
    log_every_n_steps: int = Field(ge=1)
    use_tuned: bool
    augment: AugmentConfig

    @model_validator(mode="after")
    def _architecture(self) -> TrainConfig:
        if self.d_model % self.n_heads:
            raise ValueError(f"n_heads = {self.n_heads} must divide d_model = {self.d_model}")
        if self.cnn_kernel % 2 == 0:
            raise ValueError(f"cnn_kernel = {self.cnn_kernel} must be odd (symmetric padding)")
        return self


PositiveInt = Annotated[int, Field(ge=1)]
FloatRange = Annotated[
    list[PositiveFloat], Field(min_length=2, max_length=2), AfterValidator(_ordered)
]
IntRange = Annotated[list[PositiveInt], Field(min_length=2, max_length=2), AfterValidator(_ordered)]
IntChoices = Annotated[list[PositiveInt], Field(min_length=1)]


class _Space(Section):
    """A group of the search space: every key is an optional `train` key that can be tuned."""

    @model_validator(mode="before")
    @classmethod
    def _known_names(cls, raw: Any) -> Any:
        if isinstance(raw, dict):
            unknown = sorted(set(raw) - set(cls.model_fields))
            if unknown:
                raise ValueError(
                    f"unknown parameter {', '.join(map(repr, unknown))}; "
                    f"allowed: {', '.join(cls.model_fields)}"
                )
        return raw

    def given(self) -> dict[str, Any]:
        """{name: range or choices} of the parameters this group tunes."""
        return {k: v for k, v in self.model_dump().items() if v is not None}


class LogUniformSpace(_Space):
    """Floats sampled log-uniformly on [low, high] (scale parameters: rates and weights)."""

    lr: FloatRange | None = None
    lr_state: FloatRange | None = None
    w_l2: FloatRange | None = None
    w_data: FloatRange | None = None
    w_pde: FloatRange | None = None
    w_bc: FloatRange | None = None


class IntRangeSpace(_Space):
    """Integers sampled uniformly on [low, high]."""

    n_layers: IntRange | None = None
    n_modes: IntRange | None = None
    n_basis: IntRange | None = None
    patch_len: IntRange | None = None
    n_collocation: IntRange | None = None


class ChoiceSpace(_Space):
    """Categorical parameters; `n_heads` × `d_model` must be valid for every combination."""

    balancing: Annotated[list[Literal["none", "relobralo"]], Field(min_length=1)] | None = None
    d_model: IntChoices | None = None
    n_heads: IntChoices | None = None
    n_layers: IntChoices | None = None
    n_modes: IntChoices | None = None
    n_basis: IntChoices | None = None
    knots_per_patch: IntChoices | None = None
    state_head: Annotated[list[Literal["local", "fourier"]], Field(min_length=1)] | None = None
    patch_len: IntChoices | None = None
    n_collocation: IntChoices | None = None


class TuneConfig(Section):
    """Optuna sweep over `train` keys (design.md decision 10); a key left out keeps its value."""

    seed: int = Field(ge=0)
    study_name: str = Field(min_length=1)
    n_trials: int = Field(ge=1, description="trials each worker runs")
    max_epochs: int = Field(ge=1, description="per-trial budget (train.epochs is the full run)")
    max_wells: PositiveInt | None = Field(description="train wells per trial (null = all)")
    pruner_startup_trials: int = Field(ge=0)
    pruner_warmup_epochs: int = Field(ge=0)
    log_uniform: LogUniformSpace
    int_range: IntRangeSpace
    choices: ChoiceSpace

    @model_validator(mode="after")
    def _space(self) -> TuneConfig:
        both = sorted(set(self.int_range.given()) & set(self.choices.given()))
        if both:
            raise ValueError(f"{', '.join(both)} given under both int_range and choices; keep one")
        if not self.space():
            raise ValueError(
                "the search space is empty; name at least one parameter under log_uniform, "
                "int_range or choices"
            )
        return self

    def space(self) -> dict[str, Any]:
        """Every tuned parameter: {name: ("log_uniform" | "int_range" | "choices", values)}."""
        out: dict[str, Any] = {}
        for group in ("log_uniform", "int_range", "choices"):
            out.update({k: (group, v) for k, v in getattr(self, group).given().items()})
        return out


class AssimilationConfig(Section):
    """The model-based estimators of the evaluate stage (`drillpinn.assimilation`, issue 17):
    the ensemble Kalman filter from its own prior (`model_based`) and from the dual PINN's μ
    (`hybrid`), on the first `n_wells` test wells. The filter's settings are those chosen on
    validation wells (docs/assimilation.md); the names are `EnKFSettings`' fields."""

    n_wells: int = Field(ge=1, description="test wells the filters run on (the first n)")
    n_members: int = Field(ge=2, description="ensemble members per well")
    update_s: PositiveFloat = Field(description="time between analyses [s]")
    torque_obs_std: PositiveFloat = Field(description="observation error of τ_m [N m]")
    inflation: float = Field(ge=1.0, description="multiplicative anomaly inflation")
    param_jitter: float = Field(ge=0.0, description="random walk of the transformed μ per update")
    prior_rel_std: _range(0.001, 1.0) = Field(
        description="hybrid prior: std of (μk, μs) as a fraction of the network's estimate"
    )
    seed: int = Field(ge=0)


class EvaluateConfig(Section):
    """The comparison on the validation wells."""

    n_example_wells: int = Field(ge=1, description="wells drawn as space-time maps")
    latency_repeats: int = Field(ge=1, description="timed repeats per latency (median)")
    bootstrap_resamples: int = Field(ge=100, description="resamples of the wells per interval")
    bootstrap_seed: int = Field(ge=0)
    references: list[Literal["fourier_head", "paper_scenario", "untuned", "surface_lift"]] = Field(
        description="frozen estimators of reports/reference/ evaluated beside the default"
    )
    assimilation: AssimilationConfig


class Params(BaseModel):
    """The whole `params.yaml`."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    simulate: SimulateConfig
    test: TestConfig
    calibration: CalibrationConfig
    suites: SuitesConfig
    split: SplitConfig
    train: TrainConfig
    evaluate: EvaluateConfig
    tune: TuneConfig

    @model_validator(mode="after")
    def _cross_sections(self) -> Params:
        seq_len = round(self.simulate.duration * self.simulate.surface_rate_hz) + 1
        if self.train.patch_len > seq_len:
            raise ValueError(
                f"train.patch_len = {self.train.patch_len} is longer than the surface sequence "
                f"({seq_len} samples = simulate.duration × surface_rate_hz + 1)"
            )
        rate = self.simulate.surface_rate_hz
        for r in self.train.augment.rates_hz:
            stride = rate / r
            if abs(stride - round(stride)) > 1e-9 or round(stride) < 1:
                raise ValueError(
                    f"train.augment.rates_hz contains {r:g}, which does not divide "
                    f"simulate.surface_rate_hz = {rate}; allowed: the divisors of {rate} Hz"
                )
        # every pair of well sets has its own seed, or one set would repeat the other's draws
        seeds = (
            ("simulate.seed", self.simulate.seed, "the training and validation wells"),
            ("test.seed", self.test.seed, "the test wells"),
            ("suites.seed", self.suites.seed, "the suites' wells"),
            ("calibration.seed", self.calibration.seed, "the calibration wells"),
        )
        for i, (name, seed, _) in enumerate(seeds):
            for other, other_seed, what in seeds[:i]:
                if seed == other_seed:
                    raise ValueError(
                        f"{name} = {seed} equals {other}: those wells would repeat {what}; "
                        "choose another seed"
                    )
        if self.suites.mid_operation_s <= self.simulate.duration:
            raise ValueError(
                f"suites.mid_operation_s = {self.suites.mid_operation_s} must exceed "
                f"simulate.duration = {self.simulate.duration} (the window is its last part)"
            )
        n_val = round(self.split.val_fraction * self.simulate.n_wells)
        if not 1 <= n_val < self.simulate.n_wells:
            raise ValueError(
                f"split.val_fraction = {self.split.val_fraction} of simulate.n_wells = "
                f"{self.simulate.n_wells} gives {n_val} validation wells; need at least one "
                "training and one validation well"
            )
        a = self.evaluate.assimilation
        if a.n_wells > self.test.n_wells:
            raise ValueError(
                f"evaluate.assimilation.n_wells = {a.n_wells} exceeds test.n_wells = "
                f"{self.test.n_wells}; allowed: 1 to {self.test.n_wells}"
            )
        per_update = a.update_s * rate
        if abs(per_update - round(per_update)) > 1e-9:
            raise ValueError(
                f"evaluate.assimilation.update_s = {a.update_s:g} is not a multiple of the "
                f"surface interval 1/{rate} s; allowed: k/{rate} s, k = 1, 2, …"
            )
        self._tune_against_train(seq_len)
        return self

    def _tune_against_train(self, seq_len: int) -> None:
        """Values the sweep can sample stay valid with the `train` keys it leaves alone."""
        space = self.tune.space()
        patch = space.get("patch_len")
        if patch and max(patch[1]) > seq_len:
            raise ValueError(
                f"tune.{patch[0]}.patch_len = {patch[1]} reaches beyond the surface sequence "
                f"({seq_len} samples)"
            )
        choices = self.tune.choices
        h_key, heads = (
            ("tune.choices.n_heads", choices.n_heads)
            if choices.n_heads
            else ("train.n_heads", [self.train.n_heads])
        )
        d_key, widths = (
            ("tune.choices.d_model", choices.d_model)
            if choices.d_model
            else ("train.d_model", [self.train.d_model])
        )
        for d in widths:
            for h in heads:
                if d % h:
                    raise ValueError(
                        f"{h_key} = {h} does not divide {d_key} = {d}; every head count the "
                        "sweep can sample must divide every d_model it can sample"
                    )

    @property
    def seq_len(self) -> int:
        return round(self.simulate.duration * self.simulate.surface_rate_hz) + 1


def _describe(err: ValidationError) -> str:
    lines = []
    for e in err.errors():
        key = ".".join(str(p) for p in e["loc"]) or "(top level)"
        if e["type"] == "missing":
            lines.append(f"{key}: missing key")
        elif e["type"] == "extra_forbidden":
            lines.append(f"{key}: unknown key (value {e['input']!r})")
        elif e["type"] == "value_error":
            lines.append(f"{key}: {e['msg'].removeprefix('Value error, ')}")
        else:
            lines.append(f"{key} = {e['input']!r}: {e['msg']}")
    return "\n  ".join(lines)


def parse_params(raw: dict[str, Any], source: str = "params.yaml") -> Params:
    """Validate a parsed mapping; raise ConfigError naming every bad key."""
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: expected a mapping of sections, got {type(raw).__name__}")
    try:
        return Params.model_validate(raw)
    except ValidationError as err:
        raise ConfigError(f"{source}: invalid parameters:\n  {_describe(err)}") from None


def load_params(path: str | Path = "params.yaml") -> Params:
    """Read and validate `params.yaml`."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: parameters file not found")
    with path.open() as fh:
        try:
            raw = yaml.load(fh, Loader=_UniqueKeyLoader)  # a SafeLoader subclass
        except yaml.YAMLError as err:
            mark = getattr(err, "problem_mark", None)
            where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
            problem = getattr(err, "problem", None) or str(err).splitlines()[0]
            raise ConfigError(f"{path}: not valid YAML{where}: {problem}") from None
    return parse_params(raw, str(path))


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping (PyYAML keeps the last)."""

    def construct_mapping(self, node, deep=False):
        seen: set = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep)


def apply_tuned(cfg: TrainConfig, path: str | Path) -> TrainConfig:
    """`cfg` with the values of a tuning result file (reports/tuning/best_params.yaml)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(
            f"train.use_tuned is true but {path} does not exist; run `dvc repro tune` first"
        )
    tuned = yaml.safe_load(path.read_text()) or {}
    tuned = tuned.get("train", tuned)
    try:
        return TrainConfig.model_validate({**cfg.model_dump(), **tuned})
    except ValidationError as err:
        raise ConfigError(f"{path}: invalid tuned parameters:\n  {_describe(err)}") from None
