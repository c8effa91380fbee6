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
        for low, high in (("length_min", "length_max"), ("mu_s_min", "mu_s_max"),
                          ("ratio_min", "ratio_max")):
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
            raise ValueError(
                f"label_dt = {self.label_dt} must divide duration = {self.duration}"
            )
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


class Params(BaseModel):
    """The whole `params.yaml`."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    simulate: SimulateConfig
    split: SplitConfig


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
