"""Typed, validated configuration: one model per `params.yaml` section.

pydantic (already installed as an MLflow dependency) gives strict typing, range checks and error
messages that name the key, the value and what is allowed; `load_params` turns them into one
`ConfigError` listing every problem before any stage does work. `params.yaml` is read only here
and by the stage scripts, never by library code.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from drillpinn.sim.params import ModelOptions, NumericsParams, StringParams
from drillpinn.sim.well import NAMED_WELLS

PositiveFloat = Annotated[float, Field(gt=0)]
Fraction = Annotated[float, Field(gt=0, lt=1)]


class ConfigError(ValueError):
    """Invalid parameters; the message names each bad key, its value and what is allowed."""


class Section(BaseModel):
    """Base of every section: unknown keys, wrong types and NaN/inf are errors."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class SimulateConfig(Section):
    """Dataset generation (design.md decision 4: the paper's dataset)."""

    seed: int = Field(ge=0)
    n_wells: int = Field(ge=1)
    length_min: float = Field(gt=230.0, description="L ~ U[length_min, length_max] [m]")
    length_max: float = Field(gt=230.0)
    mu_s_min: PositiveFloat
    mu_s_max: PositiveFloat
    ratio_min: float = Field(gt=0, le=1, description="mu_k = r·mu_s, r ~ U[ratio_min, ratio_max]")
    ratio_max: float = Field(gt=0, le=1)
    omega_c: PositiveFloat
    rpm: PositiveFloat
    duration: PositiveFloat
    surface_rate_hz: int = Field(ge=1, le=100)
    well: str = Field(min_length=1, description="wellB or a survey CSV path")
    variant: Literal["reference", "corrected"]
    n_cells: int = Field(ge=10)
    label_dt: PositiveFloat
    label_depths: int = Field(ge=2)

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
        return self

    def string_params(self) -> StringParams:
        """The simulator's parameter object for this dataset."""
        return StringParams.for_variant(
            self.variant,
            omega_c=self.omega_c,
            numerics=NumericsParams(n_cells=self.n_cells),
        )

    @property
    def options(self) -> ModelOptions:
        return self.string_params().options


class SplitConfig(Section):
    """Seeded well-level train/validation split."""

    seed: int = Field(ge=0)
    val_fraction: Fraction


class TrainConfig(Section):
    """Training of the dual PINN and the CNN baseline (paper §3.2 defaults)."""

    seed: int = Field(ge=0)
    epochs: int = Field(ge=1)
    batch_size: int = Field(ge=1)
    lr: PositiveFloat
    weight_decay: float = Field(ge=0)
    optimizer: Literal["adamw", "adam"]
    grad_clip: float = Field(ge=0, description="0 disables clipping")
    # loss weights L = w_l2·L_L2 + w_data·L_D + w_pde·L_PDE + w_bc·L_BC
    w_l2: float = Field(ge=0)
    w_data: float = Field(ge=0)
    w_pde: float = Field(ge=0)
    w_bc: float = Field(ge=0)
    balancing: Literal["none", "relobralo"]
    physics_to_param_net: bool
    n_data_points: int = Field(ge=1, description="label points per well per step")
    n_collocation: int = Field(ge=1, description="interior residual points per well per step")
    # architecture (both transformers share the encoder sizes)
    patch_len: int = Field(ge=1)
    d_model: int = Field(ge=1)
    n_heads: int = Field(ge=1)
    n_layers: int = Field(ge=1)
    dim_ff: int = Field(ge=1)
    n_modes: int = Field(ge=1)
    cnn_channels: list[Annotated[int, Field(ge=1)]] = Field(min_length=1)
    cnn_kernel: int = Field(ge=1)
    # hardware / scale-out (design.md decision 11)
    accelerator: Literal["cpu", "gpu", "auto"]
    devices: int = Field(ge=1)
    num_nodes: int = Field(ge=1)
    strategy: str = Field(min_length=1)
    num_workers: int = Field(ge=0)
    log_every_n_steps: int = Field(ge=1)
    use_tuned: bool

    @model_validator(mode="after")
    def _architecture(self) -> TrainConfig:
        if self.d_model % self.n_heads:
            raise ValueError(f"n_heads = {self.n_heads} must divide d_model = {self.d_model}")
        if self.cnn_kernel % 2 == 0:
            raise ValueError(f"cnn_kernel = {self.cnn_kernel} must be odd (symmetric padding)")
        return self


class Params(BaseModel):
    """The whole `params.yaml`."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    simulate: SimulateConfig
    split: SplitConfig
    train: TrainConfig

    @model_validator(mode="after")
    def _cross_sections(self) -> Params:
        seq_len = round(self.simulate.duration * self.simulate.surface_rate_hz) + 1
        if self.train.patch_len > seq_len:
            raise ValueError(
                f"train.patch_len = {self.train.patch_len} is longer than the surface sequence "
                f"({seq_len} samples = simulate.duration × surface_rate_hz + 1)"
            )
        return self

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
        raw = yaml.safe_load(fh)
    return parse_params(raw, str(path))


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
