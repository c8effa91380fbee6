"""The trained estimator: its networks, normaliser, label grid and training envelope as one object.

Inference (`drillpinn estimate`, the MLflow model, the evaluate stage, the benchmarks) goes
through `Estimator` only, so "normalise → network → denormalise" is written once, here, and
imports neither Lightning nor the training code (design.md decision 12).

File format (`.estimator`, format version 1), written by `save` and read by `load` (its framing
and header are read by `drillpinn.estimator_file`, which needs no torch). It holds data only;
nothing in it is ever unpickled or executed:

    MAGIC                       b"DRILLPINN-ESTIMATOR\\n"
    header length               8 bytes, unsigned little-endian
    header                      UTF-8 JSON: {"format", "format_version", "metadata",
                                "tensors": {name: {"dtype", "shape", "offset", "nbytes"}}}
    tensor data                 the raw little-endian bytes of every tensor, in name order

`metadata` holds the kind ("dual_pinn" or "cnn"), the network config, the normaliser, seq_len,
duration, the label times, the envelope and, for a blended field, the blend's weights. The same
estimator always gives the same bytes.
A file that is anything else (a pickle, a PyTorch or Lightning checkpoint, another format
version, a truncated file) is refused with an `InputError` naming the file and why.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np
import torch
from torch import nn

from drillpinn.errors import InputError
from drillpinn.estimator_file import FORMAT, FORMAT_VERSION, MAGIC, parse_header
from drillpinn.input_stats import InputStats
from drillpinn.models.cnn import CNNBaseline
from drillpinn.models.configs import cnn_config_from_dict, dual_config_from_dict
from drillpinn.models.dual import DualPINN
from drillpinn.normaliser import Normaliser
from drillpinn.sim.params import BHAParams
from drillpinn.sim.well import WellProfile, wellB
from drillpinn.state_blend import StateBlend

MLFLOW_ARTIFACT = "estimator"  # the artifact key of the file in the logged MLflow model
_DTYPES = ("<f4", "<f8", "<i8")  # what the networks hold (BatchNorm counts batches in int64)
Kind = Literal["dual_pinn", "cnn"]
SURVEYS = ("one", "drawn")  # Envelope.surveys: how the training wells' surveys were chosen


@dataclass(frozen=True)
class Envelope:
    """Where the estimator was trained, i.e. where its output is an interpolation.

    Attributes:
        length_range: (min, max) trained L [m]; length_source says how it was found.
        well: the inclination profile of the training wells; well_source likewise.
        bha_length: [m]; a string must be longer.
        input_stats: speed and torque statistics of the training windows (None in files
            written before they were stored; `drillpinn.plausibility` then checks physics only).
        surveys: "one" (every training well on `well`) or "drawn" (one drawn survey per
            training well: `well` is only the default survey an estimate without one assumes).
        shape_ranges: {feature: (min, max)} of the training wells' survey shapes
            (`drillpinn.survey_shape`); None in files written before they were stored.
    """

    length_range: tuple[float, float]
    well: WellProfile
    length_source: str = "checkpoint"
    well_source: str = "checkpoint"
    bha_length: float = BHAParams().length
    input_stats: InputStats | None = None
    surveys: str = "one"
    shape_ranges: dict[str, tuple[float, float]] | None = None

    def __post_init__(self) -> None:
        if self.surveys not in SURVEYS:
            raise ValueError(f"Envelope.surveys must be one of {SURVEYS}, got {self.surveys!r}")


class FieldEstimate(NamedTuple):
    """mu: (well, 2) (μk, μs); omega, tau: (well, time, depth) [rad/s], [N m] (float64)."""

    mu: np.ndarray
    omega: np.ndarray
    tau: np.ndarray


@dataclass(frozen=True, eq=False)
class Estimator:
    """A trained dual PINN (μ and the state field) or CNN baseline (μ only), in eval mode.

    Attributes:
        kind: "dual_pinn" or "cnn".
        network: `DualPINN` or `CNNBaseline` (its `config` is the architecture).
        norm: the training wells' statistics; every input and output passes through it.
        seq_len: surface samples per window; duration: the window [s] (None: not recorded,
            older CNN checkpoints); t_label: (label_time,) the training label times [s].
        envelope: trained length range and survey.
        blend: the depth weights of the sideways march in the field (`drillpinn.state_blend`,
            fitted on the validation wells at export), or None: the state network's field.
    """

    kind: Kind
    network: nn.Module
    norm: Normaliser
    seq_len: int
    duration: float | None
    t_label: tuple[float, ...]
    envelope: Envelope
    blend: StateBlend | None = None

    def __post_init__(self) -> None:
        self.network.eval()

    @property
    def rate_hz(self) -> float | None:
        """The sampling rate of the window the networks read."""
        return None if self.duration is None else (self.seq_len - 1) / self.duration

    @property
    def has_field(self) -> bool:
        return self.kind == "dual_pinn"

    def label_times(self) -> torch.Tensor:
        """(label_time,) float32 normalised t/T of the training labels (as training has it)."""
        if self.duration is None:
            raise ValueError("this estimator does not record its window duration")
        return torch.tensor(self.t_label, dtype=torch.float32) / self.duration

    # -----------------------------------------------------------------------------------------
    # inference

    @property
    def physics_inputs(self):
        """The networks' physics-normalised inputs (`models.inputs.PhysicsInputs`), or None."""
        config = self.network.config
        return config.parameter.inputs if self.kind == "dual_pinn" else config.inputs

    def inputs(
        self, surface: np.ndarray, length: np.ndarray, wells: Sequence[WellProfile] | None = None
    ) -> tuple[torch.Tensor, ...]:
        """Normalised network inputs (float32) from physical ones.

        Args:
            surface: (well, seq_len, 2) ω_TD [rad/s], τ_m [N m]; length: (well,) L [m].
            wells: each well's survey, for an estimator with physics inputs (default: the
                envelope's, the survey it was trained on); unused otherwise.

        Returns:
            surface (well, seq_len, 2) and scalars (well, 1), or (well, 2) with L̂, log T₁.
        """
        surface = np.asarray(surface, dtype=np.float64)
        length = np.asarray(length, dtype=np.float64)
        if surface.ndim != 3 or surface.shape[1:] != (self.seq_len, 2):
            raise ValueError(
                f"surface must have shape (wells, {self.seq_len}, 2), got {surface.shape}"
            )
        if length.shape != surface.shape[:1]:
            raise ValueError(f"length must have shape ({surface.shape[0]},), got {length.shape}")
        s = torch.as_tensor(self.norm.surface(surface), dtype=torch.float32)
        scalars = self.norm.length(length)[:, None]
        physics = self.physics_inputs
        if physics is not None:
            wells = [self.envelope.well] * len(length) if wells is None else list(wells)
            if len(wells) != len(length):
                raise ValueError(f"wells must hold {len(length)} surveys, got {len(wells)}")
            scalars = np.concatenate([scalars, physics.geometry_scalars(length, wells)], axis=1)
        return s, torch.as_tensor(scalars, dtype=torch.float32)

    @torch.inference_mode()
    def mu(
        self, surface: np.ndarray, length: np.ndarray, wells: Sequence[WellProfile] | None = None
    ) -> np.ndarray:
        """(μk, μs) (well, 2) float64 from surface (well, seq_len, 2), L (well,) [m] and, for
        physics inputs, each well's survey (default the trained one)."""
        s, scalars = self.inputs(surface, length, wells)
        net = self.network.parameter if self.kind == "dual_pinn" else self.network
        return self.norm.mu_inverse(net(s, scalars).double()).numpy()

    @torch.inference_mode()
    def field(
        self,
        surface: np.ndarray,
        length: np.ndarray,
        t_hat: np.ndarray | torch.Tensor | None = None,
        x_hat: int | np.ndarray | torch.Tensor = 100,
        wells: Sequence[WellProfile] | None = None,
    ) -> FieldEstimate:
        """μ and the state field on the grid t_hat × x_hat (dual PINN only).

        Args:
            surface: (well, seq_len, 2) physical; length: (well,) L [m].
            t_hat: (time,) normalised t/T in [0, 1] (None: the training label times).
            x_hat: (depth,) normalised x/L in [0, 1], or a count of even depths from 0 to 1.
            wells: each well's survey (physics inputs; default the trained one).
        """
        if not self.has_field:
            raise ValueError("the CNN baseline estimates μ only; it has no state field")
        s, scalars = self.inputs(surface, length, wells)
        t = self.label_times() if t_hat is None else torch.as_tensor(t_hat, dtype=torch.float32)
        if isinstance(x_hat, int):
            x = torch.linspace(0.0, 1.0, x_hat)
        else:
            x = torch.as_tensor(x_hat, dtype=torch.float32)
        out = self.network(s, scalars)
        mu = self.norm.mu_inverse(out.mu_hat.double()).numpy()
        state = self.norm.state_inverse(out.state.on_grid(t, x).double()).numpy()
        omega, tau = state[..., 0], state[..., 1]  # state: (well, t, x, 2)
        if self.blend is not None:
            from drillpinn.state_blend import estimator_march

            wells = [self.envelope.well] * len(length) if wells is None else list(wells)
            march = estimator_march(
                self, self.blend, surface, length, wells, mu[:, 0], t.numpy(), x.numpy()
            )
            omega, tau = self.blend.apply((omega, tau), march, x.numpy())
        return FieldEstimate(mu, omega, tau)

    # -----------------------------------------------------------------------------------------
    # files

    def metadata(self) -> dict[str, Any]:
        """Everything but the weights, as JSON-ready data."""
        env = self.envelope
        envelope: dict[str, Any] = {
            "length_range": list(env.length_range),
            "length_source": env.length_source,
            "well": asdict(env.well),
            "well_source": env.well_source,
            "bha_length": env.bha_length,
        }
        if env.input_stats is not None:  # absent, not null: older estimators keep their bytes
            envelope["input_stats"] = env.input_stats.to_dict()
        if env.surveys != "one":  # likewise
            envelope["surveys"] = env.surveys
        if env.shape_ranges is not None:
            envelope["shape_ranges"] = {k: list(v) for k, v in env.shape_ranges.items()}
        meta = {
            "kind": self.kind,
            "config": asdict(self.network.config),
            "norm": asdict(self.norm),
            "seq_len": self.seq_len,
            "duration": self.duration,
            "t_label": list(self.t_label),
            "envelope": envelope,
        }
        if self.blend is not None:  # absent, not null: older estimators keep their bytes
            meta["blend"] = self.blend.to_dict()
        return meta

    def to_bytes(self) -> bytes:
        """The file's content (see the module docstring); the same estimator, the same bytes."""
        table, blobs, offset = {}, [], 0
        state = self.network.state_dict()
        for name in sorted(state):
            array = state[name].detach().cpu().contiguous().numpy()
            array = array.astype(array.dtype.newbyteorder("<"), copy=False)
            if array.dtype.str not in _DTYPES:
                raise TypeError(f"tensor {name} has dtype {array.dtype}, not one of {_DTYPES}")
            blob = array.tobytes()
            table[name] = {
                "dtype": array.dtype.str,
                "shape": list(array.shape),
                "offset": offset,
                "nbytes": len(blob),
            }
            blobs.append(blob)
            offset += len(blob)
        header = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "metadata": self.metadata(),
            "tensors": table,
        }
        text = json.dumps(header, sort_keys=True, separators=(",", ":")).encode()
        return b"".join([MAGIC, len(text).to_bytes(8, "little"), text, *blobs])

    def save(self, path: str | Path) -> None:
        """Write the estimator to `path` (atomically)."""
        from drillpinn.files import write_bytes

        write_bytes(path, self.to_bytes())

    @classmethod
    def load(cls, path: str | Path) -> Estimator:
        """An estimator from a file written by `save`.

        Raises:
            InputError: naming the file, if it is missing or is not an estimator file of this
                format version. Nothing in the file is executed: it is read as JSON and raw
                numbers only.
        """
        path = Path(path)
        shown = f"model file {str(path)!r}"
        if not path.is_file():
            raise InputError(f"{shown} does not exist")
        try:
            data = path.read_bytes()
        except OSError as err:
            raise InputError(f"{shown} cannot be read: {err.strerror or err}") from err
        return cls.from_bytes(data, shown)

    @classmethod
    def from_bytes(cls, data: bytes, shown: str = "model") -> Estimator:
        """`load` on the content of a file; `shown` names it in messages."""
        header, start = parse_header(data, shown)
        try:
            estimator = cls.from_metadata(header["metadata"])
            state = _read_tensors(header["tensors"], data[start:])
            estimator.network.load_state_dict(state, strict=True)
        except (KeyError, TypeError, ValueError, RuntimeError) as err:
            detail = " ".join(str(err).split())  # load_state_dict's message spans lines
            raise InputError(f"{shown} is a damaged drillpinn estimator: {detail}") from err
        return estimator

    @classmethod
    def from_metadata(cls, meta: dict[str, Any]) -> Estimator:
        """An estimator with freshly initialised weights from `metadata()`'s content."""
        kind = meta["kind"]
        network = _network(kind, meta["config"])
        env = meta["envelope"]
        well = env["well"]
        stats = env.get("input_stats")  # absent in files written before it was stored
        envelope = Envelope(
            length_range=_pair(env["length_range"]),
            well=WellProfile(well["name"], tuple(well["md"]), tuple(well["inclination_deg"])),
            length_source=str(env["length_source"]),
            well_source=str(env["well_source"]),
            bha_length=float(env["bha_length"]),
            input_stats=None if stats is None else InputStats.from_dict(stats),
            surveys=_surveys(env.get("surveys"), env["well_source"]),
            shape_ranges=_shape_ranges(env.get("shape_ranges")),
        )
        norm = Normaliser.from_dict(meta["norm"])
        duration = None if meta["duration"] is None else float(meta["duration"])
        t_label = tuple(float(t) for t in meta["t_label"])
        blend = None if meta.get("blend") is None else StateBlend.from_dict(meta["blend"])
        return cls(kind, network, norm, int(meta["seq_len"]), duration, t_label, envelope, blend)

    @classmethod
    def from_lightning_checkpoint(
        cls, path: str | Path, boundary_smoothing: str | None = None
    ) -> Estimator:
        """Convert a checkpoint that the train stage exported (`models/<estimator>.ckpt`).

        The local state head reads the measured boundary at inference as `boundary_smoothing`
        says ("central" | "adaptive"; default: the checkpoint's `train.inference_smoothing`,
        else what it was trained with): a network trained on the raw boundary is read through
        the adaptive filter by default (docs/state_head.md).

        Read with `torch.load(weights_only=True)`: the exported checkpoint holds tensors and
        plain values only, so even this pipeline-internal file runs no code when read.
        """
        path = Path(path)
        shown = f"checkpoint {str(path)!r}"
        try:
            ckpt = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as err:  # torch raises several unpickling error types
            detail = " ".join(str(err).split())[:300]
            raise InputError(f"{shown} is not a weights-only checkpoint: {detail}") from err
        hp = ckpt.get("hyper_parameters") if isinstance(ckpt, dict) else None
        if not isinstance(hp, dict) or "train" not in hp or "norm" not in hp:
            raise InputError(f"{shown} is not a drillpinn Lightning checkpoint")
        if "network_config" not in hp:
            raise InputError(
                f"{shown} was written by an older drillpinn (no network config recorded); "
                "retrain it (dvc repro train)"
            )
        norm = Normaliser.from_dict(hp["norm"])
        seq_len = int(hp["seq_len"])
        kind: Kind = hp["kind"]
        config = hp["network_config"]
        smoothing = boundary_smoothing or hp["train"].get("inference_smoothing")
        lift = config.get("state", {}).get("lift") if kind == "dual_pinn" else None
        if smoothing and isinstance(lift, dict):
            state_cfg = {**config["state"], "lift": {**lift, "smoothing": smoothing}}
            config = {**config, "state": state_cfg}
        if smoothing:  # the physics inputs read dω_TD/dt as the lift does
            config = _with_input_smoothing(kind, config, smoothing)
        network = _network(kind, config)
        prefix = "model."
        state = {k[len(prefix) :]: v for k, v in ckpt["state_dict"].items() if k.startswith(prefix)}
        network.load_state_dict(state, strict=True)
        duration = float(hp["duration"]) if "duration" in hp else None
        t_label = tuple(float(t) for t in hp.get("t_label", ()))
        return cls(kind, network, norm, seq_len, duration, t_label, _envelope(hp, norm))


def _with_input_smoothing(kind: str, config: dict[str, Any], smoothing: str) -> dict[str, Any]:
    """`config` (as a dict) with its physics inputs, if any, reading dω_TD/dt as `smoothing`."""

    def set_in(section: dict[str, Any]) -> dict[str, Any]:
        inputs = section.get("inputs")
        return section if not inputs else {**section, "inputs": {**inputs, "smoothing": smoothing}}

    if kind == "dual_pinn":
        return {
            **config,
            "parameter": set_in(config["parameter"]),
            "state": set_in(config["state"]),
        }
    return set_in(config)


def _network(kind: str, config: dict[str, Any]) -> nn.Module:
    """A freshly initialised network of `kind` from its config as a dict."""
    if kind == "dual_pinn":
        return DualPINN(dual_config_from_dict(config))
    if kind == "cnn":
        return CNNBaseline(cnn_config_from_dict(config))
    raise ValueError(f"unknown estimator kind {kind!r}")


def _envelope(hp: dict[str, Any], norm: Normaliser) -> Envelope:
    """The trained length range and survey from a checkpoint's hyper-parameters.

    Checkpoints written before these were stored (and the CNN's) fall back on the normaliser
    (L uniform on [a, b] has mean (a + b)/2 and std (b − a)/√12) and on the default `wellB`.
    """
    if hp.get("length_range"):
        length_range, length_source = _pair(hp["length_range"]), "checkpoint"
    else:
        half = math.sqrt(3) * norm.length_std
        length_range = (norm.length_mean - half, norm.length_mean + half)
        length_source = "normaliser (mean ± √3·std of the training lengths)"
    survey = hp.get("well")
    surveys = "drawn" if hp.get("surveys") == "drawn" else "one"
    if survey:
        well = WellProfile(survey["name"], tuple(survey["md"]), tuple(survey["inclination_deg"]))
        well_source = "checkpoint"
        if surveys == "drawn":
            well_source = (
                "checkpoint: trained on drawn surveys, this is only the default survey; pass "
                "the well's own (--well)"
            )
    else:
        well, well_source = wellB(), "default (wellB; not stored in the checkpoint)"
    return Envelope(
        length_range,
        well,
        length_source,
        well_source,
        surveys=surveys,
        shape_ranges=_shape_ranges(hp.get("shape_ranges")),
    )


def _surveys(stored: Any, well_source: str) -> str:
    """The envelope's `surveys` from a file: stored since the field exists; before that, the
    drawn-survey note `_envelope` wrote into `well_source` (the shipped estimator of 2026-12-18)."""
    if stored is not None:
        return str(stored)
    return "drawn" if "trained on drawn surveys" in well_source else "one"


def _shape_ranges(stored: Any) -> dict[str, tuple[float, float]] | None:
    return None if not stored else {str(k): _pair(v) for k, v in stored.items()}


def _pair(values: Any) -> tuple[float, float]:
    lo, hi = (float(v) for v in values)
    return lo, hi


def _read_tensors(table: dict[str, Any], data: bytes) -> dict[str, torch.Tensor]:
    """The tensors of a header's table from the bytes after the header."""
    state = {}
    for name, entry in table.items():
        dtype, shape = entry["dtype"], tuple(int(n) for n in entry["shape"])
        offset, nbytes = int(entry["offset"]), int(entry["nbytes"])
        if dtype not in _DTYPES:
            raise ValueError(f"tensor {name} has dtype {dtype!r}, not one of {_DTYPES}")
        if offset < 0 or offset + nbytes > len(data):
            raise ValueError(f"tensor {name} lies beyond the end of the file")
        count = math.prod(shape)
        if count * np.dtype(dtype).itemsize != nbytes:
            raise ValueError(f"tensor {name}: shape {list(shape)} does not fit {nbytes} bytes")
        array = np.frombuffer(data, dtype=dtype, count=count, offset=offset).reshape(shape)
        state[name] = torch.from_numpy(array.astype(array.dtype.newbyteorder("="), copy=True))
    return state
