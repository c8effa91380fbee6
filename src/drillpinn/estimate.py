"""Friction (μk, μs) and the downhole state ω(t, x), τ(t, x) from measured surface signals.

The library side of `drillpinn estimate`: read a CSV of top-drive speed and motor torque, bring
its last window onto the sampling the dual PINN was trained on, run both networks, and describe
the result. Nothing here prints or writes; the command does that.

Input CSV, one row per sample (header names are matched case-insensitively):

    time    t_s or time_s                       [s], strictly increasing
    speed   omega_td_rad_per_s [rad/s] or rpm   top-drive (surface) speed
    torque  tau_m_Nm [N m] or tau_m_kNm [kN m]  motor torque

Any other column is refused (a misspelt unit must not pass silently). Any sampling rate of at
least 1 Hz is accepted (rate = 1 / median time step). The model sees `module.seq_len` samples
over `module.duration` seconds (2001 over 100 s = 20 Hz by default): the last `duration` seconds
of the record are resampled onto that grid by linear interpolation. Faster records are thus
sampled, not low-pass filtered, which is how the training data were decimated from the
simulator's 100 Hz. A record shorter than `duration` is refused.

Whether the window looks like the training input at all (units, sign, flatline, noise, set
point, rate) is `drillpinn.plausibility.check_window`'s question, asked by the command before
any network runs.
"""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from drillpinn.errors import InputError
from drillpinn.window import window_grid

if TYPE_CHECKING:
    from drillpinn.estimator import Envelope, Estimator
    from drillpinn.intervals import Calibration
    from drillpinn.sim.well import WellProfile

MIN_RATE_HZ = 1.0
MAX_DEPTHS = 10_000
GAP_WARN_S = 1.0  # a step longer than this (and than 2 median steps) is a gap worth a warning
RPM_TO_RAD_S = 2 * math.pi / 60

# role -> {accepted column name (lower case): factor to SI}
COLUMNS: dict[str, dict[str, float]] = {
    "time": {"t_s": 1.0, "time_s": 1.0},
    "speed": {"omega_td_rad_per_s": 1.0, "rpm": RPM_TO_RAD_S},
    "torque": {"tau_m_nm": 1.0, "tau_m_knm": 1e3},
}
COLUMN_HELP = (
    "time t_s or time_s [s]; speed omega_td_rad_per_s [rad/s] or rpm; "
    "torque tau_m_Nm [N m] or tau_m_kNm [kN m]"
)
_URI = re.compile(r"^(models|runs|file|s3|gs|wasbs|dbfs|mlflow-artifacts|https?):/", re.I)


# ---------------------------------------------------------------------------------------------
# surface record


@dataclass(frozen=True)
class SurfaceRecord:
    """Measured surface signals in SI units.

    Attributes:
        t: (time,) [s], strictly increasing. omega_td: (time,) [rad/s]. tau_m: (time,) [N m].
        columns: role ("time", "speed", "torque") -> the column name it came from.
    """

    t: np.ndarray
    omega_td: np.ndarray
    tau_m: np.ndarray
    columns: dict[str, str] = field(default_factory=dict)

    @property
    def rate_hz(self) -> float:
        """1 / median time step."""
        return 1.0 / float(np.median(np.diff(self.t)))

    @property
    def span_s(self) -> float:
        return float(self.t[-1] - self.t[0])


def read_surface_csv(path: str | Path) -> SurfaceRecord:
    """Read and validate a surface CSV (columns: see the module docstring).

    Raises:
        InputError: naming the file, column and row for missing, unknown or ambiguous columns,
            non-numeric or missing values, and time that does not strictly increase, or a
            sampling rate below 1 Hz.
    """
    import pandas as pd

    path = Path(path)
    shown = str(path)
    if path.is_dir():
        raise InputError(f"input {shown!r} is a directory; pass the CSV file of surface data")
    if not path.is_file():
        raise InputError(f"input file {shown!r} does not exist")
    try:
        table = pd.read_csv(path, skipinitialspace=True)
    except Exception as err:  # pandas raises several parser error types
        raise InputError(f"input file {shown!r} is not a readable CSV: {err}") from err
    chosen = _match_columns(shown, [str(c) for c in table.columns])
    values = {}
    for role, (column, factor) in chosen.items():
        values[role] = _numeric(shown, column, table[column]) * factor
    return surface_record(
        values["time"],
        values["speed"],
        values["torque"],
        columns={role: column for role, (column, _) in chosen.items()},
        source=f"input file {shown!r}",
    )


def _match_columns(shown: str, names: list[str]) -> dict[str, tuple[str, float]]:
    """role -> (column, factor to SI); every column must be recognised, every role present."""
    chosen: dict[str, list[tuple[str, float]]] = {role: [] for role in COLUMNS}
    unknown = []
    for name in names:
        key = name.strip().lower()
        role = next((r for r, accepted in COLUMNS.items() if key in accepted), None)
        if role is None:
            unknown.append(name)
        else:
            chosen[role].append((name, COLUMNS[role][key]))
    if len(names) == 1 and ";" in names[0]:
        raise InputError(
            f"input file {shown!r} has a single column {names[0]!r}; separate the columns "
            "with commas (and use a decimal point)"
        )
    if unknown:
        raise InputError(
            f"input file {shown!r} has unknown column(s) {unknown}; accepted columns: "
            f"{COLUMN_HELP} (drop or rename the others)"
        )
    for role, found in chosen.items():
        if not found:
            raise InputError(
                f"input file {shown!r} has no {role} column (columns: {names}); "
                f"accepted columns: {COLUMN_HELP}"
            )
        if len(found) > 1:
            raise InputError(
                f"input file {shown!r} has more than one {role} column "
                f"({', '.join(n for n, _ in found)}); keep one"
            )
    return {role: found[0] for role, found in chosen.items()}


def _numeric(shown: str, column: str, series) -> np.ndarray:
    """A column as float64; the first bad row is named by its line in the file."""
    import pandas as pd

    numbers = pd.to_numeric(series, errors="coerce").to_numpy(dtype=float, na_value=np.nan)
    bad = ~np.isfinite(numbers)
    if np.any(bad):
        row = int(np.argmax(bad))
        raw = series.iloc[row]
        what = "is missing" if pd.isna(raw) else f"is {str(raw)!r}, not a finite number"
        raise InputError(
            f"input file {shown!r}, column {column!r}, line {row + 2}: the value {what}"
        )
    return numbers


def surface_record(
    t: np.ndarray,
    omega_td: np.ndarray,
    tau_m: np.ndarray,
    columns: dict[str, str] | None = None,
    source: str = "input",
) -> SurfaceRecord:
    """Validate SI arrays (time,) into a `SurfaceRecord` (same checks as `read_surface_csv`)."""
    t, omega_td, tau_m = (np.asarray(a, dtype=float) for a in (t, omega_td, tau_m))
    if not (t.ndim == omega_td.ndim == tau_m.ndim == 1 and t.size == omega_td.size == tau_m.size):
        raise InputError(f"{source}: time, speed and torque must be 1-D of the same length")
    if t.size < 2:
        raise InputError(f"{source}: needs at least 2 samples, got {t.size}")
    for name, arr in (("time", t), ("speed", omega_td), ("torque", tau_m)):
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{source}: {name} has non-finite values")
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        what = (
            f"repeats t = {t[i]:g} s"
            if steps[i] == 0
            else f"goes back to {t[i + 1]:g} s after {t[i]:g} s"
        )
        raise InputError(
            f"{source}: time must strictly increase, but sample {i + 2} (CSV line {i + 3}) {what}"
        )
    record = SurfaceRecord(t, omega_td, tau_m, dict(columns or {}))
    if record.rate_hz < MIN_RATE_HZ * (1 - 1e-9):
        raise InputError(
            f"{source}: sampling rate {record.rate_hz:.3g} Hz (median step "
            f"{1 / record.rate_hz:.3g} s) is below the {MIN_RATE_HZ:g} Hz minimum"
        )
    return record


# ---------------------------------------------------------------------------------------------
# window


@dataclass(frozen=True)
class Window:
    """The model's input: the record's last window on the training grid.

    Attributes:
        t: (seq_len,) [s] on the record's clock, from t_end − duration to t_end.
        surface: (seq_len, 2) ω_TD [rad/s], τ_m [N m].
        input_rate_hz: the record's rate; rate_hz: the model's; n_input: record samples used.
        warnings: e.g. gaps the interpolation bridged.
    """

    t: np.ndarray
    surface: np.ndarray
    input_rate_hz: float
    rate_hz: float
    n_input: int
    warnings: tuple[str, ...] = ()

    @property
    def t_start(self) -> float:
        return float(self.t[0])

    @property
    def t_end(self) -> float:
        return float(self.t[-1])

    @property
    def resampling(self) -> str:
        return f"linear interpolation from {self.input_rate_hz:.4g} Hz to {self.rate_hz:.4g} Hz"


def select_window(record: SurfaceRecord, seq_len: int, duration: float) -> Window:
    """The last `duration` seconds of `record`, resampled linearly onto `seq_len` samples.

    Raises:
        InputError: if the record is shorter than `duration`.
    """
    rate = (seq_len - 1) / duration
    # Half a model sample of slack: a record of 0 … 99.99 s still fills a 100-s window.
    if record.span_s < duration - 0.5 / rate:
        need = math.ceil(duration * record.rate_hz - 1e-9) + 1
        raise InputError(
            f"the record spans {record.span_s:g} s ({record.t.size} samples at "
            f"{record.rate_hz:.4g} Hz) but the model needs a window of at least {duration:g} s "
            f"(e.g. {need} samples at {record.rate_hz:.4g} Hz)"
        )
    t = window_grid(record.t, seq_len, duration)  # t[0] within the half-sample slack
    surface = np.stack(
        [np.interp(t, record.t, record.omega_td), np.interp(t, record.t, record.tau_m)], axis=-1
    )
    first = max(int(np.searchsorted(record.t, t[0], side="right")) - 1, 0)
    used = record.t[first:]
    warnings = []
    if used.size > 1:
        steps = np.diff(used)
        limit = max(GAP_WARN_S, 2 / record.rate_hz)
        if np.any(steps > limit):
            i = int(np.argmax(steps))
            warnings.append(
                f"the record has a gap of {steps[i]:g} s after t = {used[i]:g} s inside the "
                "window; it was bridged by linear interpolation"
            )
    return Window(t, surface, record.rate_hz, rate, int(used.size), tuple(warnings))


# ---------------------------------------------------------------------------------------------
# model


@dataclass(frozen=True)
class LoadedModel:
    """A dual PINN ready to estimate, and where it came from.

    Attributes:
        source: the path or MLflow URI it was loaded from; kind: "file" or "mlflow".
        files: the estimator file on disk beside which its calibration and CNN are looked for
            (`mu_source`): a file model's own path, the downloaded folder of the registered
            pair (`serving_pair`), None for an MLflow model of the dual PINN alone.
    """

    estimator: Estimator
    source: str
    kind: str  # "file" or "mlflow"
    run_id: str | None = None
    files: Path | None = None
    # the downloaded pair's temporary folder: removed once the model is garbage-collected
    download: Any = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.kind == "file" and self.files is None:
            object.__setattr__(self, "files", Path(self.source))

    def shown(self, path: Path) -> str:
        """How the JSON names a file of the model: its path, or for a downloaded model the
        URI and the file's place in the model's artifacts."""
        if self.kind == "file":
            return str(path)
        return f"{self.source} ({path.parent.name}/{path.name})"


def is_model_uri(spec: str) -> bool:
    """`models:/…`, `runs:/…` and other MLflow artifact URIs (anything else is a path)."""
    return bool(_URI.match(spec))


def model_window(spec: str | Path) -> tuple[int, float] | None:
    """(seq_len, duration [s]) of the estimator file `spec`, from its header alone: neither the
    weights nor torch are loaded, so a record too short for the model is refused at once. None
    for an MLflow URI (known once downloaded) or a header without them (`load_model` says why).

    Raises:
        InputError: if `spec` is no estimator file (as `load_model` would).
    """
    from drillpinn.estimator_file import read_header

    if is_model_uri(str(spec)):
        return None
    meta = read_header(spec).get("metadata")
    if not isinstance(meta, dict):
        return None
    seq_len, duration = meta.get("seq_len"), meta.get("duration")
    if not isinstance(seq_len, int) or not isinstance(duration, (int, float)):
        return None
    return seq_len, float(duration)


def load_model(spec: str | Path, tracking_uri: str | None = None) -> LoadedModel:
    """A dual PINN from an `.estimator` file or an MLflow model URI.

    A URI's model directory is downloaded (against `tracking_uri` when given, which also
    serves as the registry) and its `.estimator` artifact is loaded like a file: the model's
    code is not run, so a URI is as safe as a path.

    Raises:
        InputError: missing file, not an estimator file (a pickle, a checkpoint, another
            format version), the CNN baseline (no state field), or an MLflow URI that cannot
            be resolved.
    """
    from drillpinn.estimator import Estimator

    spec = str(spec)
    if is_model_uri(spec):
        model = _load_from_mlflow(spec, tracking_uri)
    else:
        model = LoadedModel(Estimator.load(spec), spec, "file")
    if not model.estimator.has_field:
        raise InputError(
            f"model {spec!r} is the CNN baseline, which estimates μ only; `estimate` needs the "
            "dual PINN (models/dual_pinn.estimator)"
        )
    return model


def _load_from_mlflow(spec: str, tracking_uri: str | None) -> LoadedModel:
    """The model at an MLflow URI: the dual PINN's (`serving`), its `.estimator` artifact; or
    the registered pair's (`serving_pair`), whose folder is kept on disk while the model lives,
    so that its calibration and CNN are read as they are beside a file (`mu_source`)."""
    import tempfile

    import mlflow
    import yaml
    from mlflow.exceptions import MlflowException

    from drillpinn.estimator import Estimator

    if tracking_uri:
        mlflow.set_tracking_uri(tracking_uri)
    tmp = tempfile.TemporaryDirectory(prefix="drillpinn-model-")
    try:
        try:
            local = Path(mlflow.artifacts.download_artifacts(artifact_uri=spec, dst_path=tmp.name))
        except (MlflowException, OSError) as err:
            raise InputError(f"cannot load MLflow model {spec!r}: {err}") from err
        try:
            path, pair = _estimator_artifact(local)
        except ValueError as err:
            raise InputError(f"MLflow model {spec!r} is not a drillpinn estimator: {err}") from err
        estimator = Estimator.load(path)
        run_id = (yaml.safe_load((local / "MLmodel").read_text()) or {}).get("run_id")
    except BaseException:
        tmp.cleanup()
        raise
    if not pair:
        tmp.cleanup()
        return LoadedModel(estimator, spec, "mlflow", run_id)
    return LoadedModel(estimator, spec, "mlflow", run_id, files=path, download=tmp)


def _estimator_artifact(model_dir: Path) -> tuple[Path, bool]:
    """The dual PINN's `.estimator` file inside a downloaded pyfunc model directory (found in
    MLmodel, read as YAML data, without loading the model), and whether it is the pair's.

    Raises:
        ValueError: the directory is not a drillpinn estimator model.
    """
    import yaml

    from drillpinn.estimator import MLFLOW_ARTIFACT
    from drillpinn.intervals import DUAL_FILE, PAIR_ARTIFACT

    mlmodel = model_dir / "MLmodel"
    if not mlmodel.is_file():
        raise ValueError("it has no MLmodel file")
    meta = yaml.safe_load(mlmodel.read_text()) or {}
    artifacts = (meta.get("flavors", {}).get("python_function", {}) or {}).get("artifacts") or {}
    for key, pair in ((MLFLOW_ARTIFACT, False), (PAIR_ARTIFACT, True)):
        entry = artifacts.get(key)
        path = entry.get("path") if isinstance(entry, dict) else None
        if path:
            return (model_dir / path / DUAL_FILE if pair else model_dir / path), pair
    raise ValueError(f"it has neither a {MLFLOW_ARTIFACT!r} nor a {PAIR_ARTIFACT!r} artifact")


def check_length(length: float, envelope: Envelope, well: WellProfile | None = None) -> list[str]:
    """Warnings for L outside the trained range.

    Raises:
        InputError: L not longer than the BHA, or beyond the survey (`well`, the user's, or
            by default the estimator's).
    """
    survey = envelope.well if well is None else well
    if not (math.isfinite(length) and length > envelope.bha_length):
        raise InputError(f"length L = {length:g} m must exceed the {envelope.bha_length:g}-m BHA")
    if length > survey.max_depth:
        raise InputError(
            f"length L = {length:g} m is beyond the survey {survey.name!r}, which covers "
            f"0–{survey.max_depth:g} m"
            + (
                " (the model's default survey, assumed without --well; give the well's own "
                "with --well survey.csv)"
                if well is None
                else ""
            )
        )
    lo, hi = envelope.length_range
    if not lo <= length <= hi:
        return [
            f"length L = {length:g} m is outside the trained range {lo:.0f}–{hi:.0f} m; the "
            "estimate is an extrapolation"
        ]
    return []


# ---------------------------------------------------------------------------------------------
# estimate


@dataclass(frozen=True)
class Estimate:
    """Friction and state of one well.

    Attributes:
        mu_k, mu_s: friction coefficients.
        t: (time,) [s] on the record's clock; x: (depth,) [m] from the top drive (0) to the bit.
        omega: (time, depth) [rad/s]; tau: (time, depth) [N m]; None when not asked for.
        mu_source: whose μ it is (`with_mu_source`: "pinn_cnn" or "dual_pinn"; None for the
            filter methods); members: each network's own μ (the CNN's with its file).
    """

    mu_k: float
    mu_s: float
    t: np.ndarray | None = None
    x: np.ndarray | None = None
    omega: np.ndarray | None = None
    tau: np.ndarray | None = None
    mu_source: str | None = None
    members: dict[str, Any] | None = None

    def arrays(self) -> dict[str, np.ndarray]:
        """The npz entries: t, x, omega, tau, omega_last, tau_last, mu_k, mu_s and mu_source
        (whose μ: "pinn_cnn", "dual_pinn", or "" for a filter method's)."""
        if self.omega is None or self.tau is None:
            raise ValueError("this estimate holds no state field")
        return {
            "t": self.t,
            "x": self.x,
            "omega": self.omega,
            "tau": self.tau,
            "omega_last": self.omega[-1],
            "tau_last": self.tau[-1],
            "mu_k": np.float64(self.mu_k),
            "mu_s": np.float64(self.mu_s),
            "mu_source": np.str_(self.mu_source or ""),
        }


def field_times(estimator: Estimator, n_times: int | None = None) -> np.ndarray:
    """Normalised times t/T of the field: `n_times` even steps over the window, by default the
    training label times; the last is exactly 1 (the end of the window)."""
    if n_times is not None:
        if n_times < 2:
            raise InputError(f"the field needs at least 2 times, got {n_times}")
        return np.linspace(0.0, 1.0, n_times)
    t_hat = estimator.label_times().numpy().astype(np.float64)
    if t_hat.size == 0 or t_hat[-1] < 1.0 - 1e-6:
        t_hat = np.append(t_hat, 1.0)
    t_hat[-1] = 1.0
    return t_hat


def estimate_window(
    estimator: Estimator,
    window: Window,
    length: float,
    n_depths: int | None = 100,
    n_times: int | None = None,
    well: WellProfile | None = None,
) -> Estimate:
    """(μk, μs), and with `n_depths` the field on (times × n_depths depths from 0 to L).

    Args:
        estimator: a dual PINN.
        window: the model's input (`select_window`); length: L [m].
        well: the well's survey (`--well`), which an estimator with physics inputs reads
            (default: the survey it was trained on); others ignore it.
        n_depths: depths of the field grid (2 … MAX_DEPTHS), or None for μ only.
        n_times: times of the field grid over the window (default: the training label times,
            every 0.2 s with the default params); evaluation cost is linear in the grid size.
    """
    if window.surface.shape != (estimator.seq_len, 2):
        raise ValueError(
            f"window must hold ({estimator.seq_len}, 2) samples, got {window.surface.shape}"
        )
    if n_depths is not None and not 2 <= n_depths <= MAX_DEPTHS:
        raise InputError(f"the field needs 2 … {MAX_DEPTHS} depths, got {n_depths}")
    surface, lengths = window.surface[None], np.array([float(length)])
    wells = None if well is None else [well]
    if n_depths is None:
        mu = estimator.mu(surface, lengths, wells)[0]
        return Estimate(float(mu[0]), float(mu[1]))
    t_hat = field_times(estimator, n_times)
    out = estimator.field(surface, lengths, t_hat, n_depths, wells)
    t = window.t_start + t_hat * (window.t_end - window.t_start)
    x = np.linspace(0.0, float(length), n_depths)
    mu_k, mu_s = (float(v) for v in out.mu[0])
    return Estimate(mu_k, mu_s, t, x, out.omega[0], out.tau[0])


def driller_quantities(
    est: Estimate, omega_c: float | None = None, startup_s: float | None = None
) -> dict[str, float] | None:
    """What a driller reads off the estimated field (None when it holds no field).

    The bit statistics use the window's times from `startup_s` after its start on (the
    evaluate stage's rule, `drillpinn.driller`: the model was trained on windows that start
    from rest), peak torque every time and depth.

    Args:
        est: an estimate with its field. omega_c: stick threshold [rad/s] (default: the
            reference's 1.5 rad/s, params.yaml simulate.omega_c). startup_s: default 20 s.

    Returns:
        bit_rpm_mean, bit_rpm_min, bit_rpm_max [RPM]; stuck_fraction (fraction of the times with
        |ω_bit| < ω_c); severity_index ((max − min) / (2 · mean) of the bit speed);
        peak_torque_Nm (max |τ|) and peak_torque_depth_m; and the omega_c_rad_per_s,
        startup_s and t_from_s (first time counted, on the record's clock) used.
    """
    if est.omega is None or est.tau is None:
        return None
    from drillpinn import driller
    from drillpinn.sim.params import StringParams
    from drillpinn.startup import STARTUP_S

    # the simulated string's threshold (the estimator does not store simulate.omega_c)
    omega_c = StringParams().omega_c if omega_c is None else float(omega_c)
    startup_s = STARTUP_S if startup_s is None else float(startup_s)
    omega, tau = est.omega[None], est.tau[None]  # (1, time, depth)
    after = driller.after_startup(est.t, startup_s)
    bit = driller.bit_rpm(omega)[0, after]
    return {
        "bit_rpm_mean": float(bit.mean()),
        "bit_rpm_min": float(bit.min()),
        "bit_rpm_max": float(bit.max()),
        "stuck_fraction": float(driller.stuck_fraction(omega, est.t, omega_c, startup_s)[0]),
        "severity_index": float(driller.severity_index(omega, est.t, omega_c, startup_s)[0]),
        "peak_torque_Nm": float(driller.peak_torque(tau)[0]),
        "peak_torque_depth_m": float(driller.peak_torque_depth(tau, est.x)[0]),
        "omega_c_rad_per_s": omega_c,
        "startup_s": startup_s,
        "t_from_s": float(est.t[after][0]),
    }


MU_FROM = ("pair", "dual_pinn")  # `--mu-from`: the pair's combined μ (default) or the dual PINN's


@dataclass(frozen=True)
class MuSource:
    """Which μ `drillpinn estimate` returns, and the calibration of that μ.

    Attributes:
        name: `intervals.PAIR` (the geometric mean of the dual PINN's and the CNN's μ) or
            "dual_pinn" (its own).
        calibration: the calibration of that μ, or None (no interval).
        calibration_path: its file. companion, companion_path: the CNN, for the pair.
        no_interval: the warning that says why there is no interval (None when there is one).
        warnings: why the pair was asked for and not given.
        shown: how the JSON names those files (`LoadedModel.shown`).
    """

    name: str
    calibration: Calibration | None = None
    calibration_path: Path | None = None
    companion: Estimator | None = None
    companion_path: Path | None = None
    no_interval: str | None = None
    warnings: tuple[str, ...] = ()
    shown: Callable[[Path], str] = str


def mu_source(model: LoadedModel, mu_from: str = "pair") -> MuSource:
    """The μ to return and its calibration (`drillpinn.intervals`, "The pair").

    The calibration is the file beside the estimator (`models/dual_pinn.intervals.json`, the
    calibrate stage's; the shipped default has its own). The pair needs it, since it names the
    CNN (`cnn.estimator` beside the estimator) by its SHA-256: a missing or other CNN, or a
    calibration without the pair, falls back to the dual PINN's own μ and interval, with a
    warning saying why.
    """
    from drillpinn import intervals as iv
    from drillpinn.estimator import Estimator

    if mu_from not in MU_FROM:
        raise InputError(f"--mu-from {mu_from!r} is not allowed; allowed: {', '.join(MU_FROM)}")
    cal, path, why, shown = None, None, None, model.shown
    if model.files is None:
        why = (
            "intervals are calibrated beside estimator files, and this MLflow model of the "
            "dual PINN alone carries none (pass the .estimator file, or the registered pair "
            "models:/drillpinn-pair@latest, to get one)"
        )
    else:
        path = iv.sidecar(model.files)
        if not path.is_file():
            why = (
                f"{shown(path)} (the calibrate stage's output) is missing; run `dvc repro "
                "calibrate`"
            )
        else:
            try:
                cal = iv.Calibration.load(path, iv.sha256_of(model.files))
            except InputError as err:
                why = str(err)
    if cal is None:
        suffix = (
            ""
            if mu_from == "dual_pinn"
            else "; μ is the dual PINN's alone (the calibration names the CNN it is paired with)"
        )
        return MuSource("dual_pinn", no_interval=f"no μ interval: {why}{suffix}", shown=shown)
    if mu_from == "dual_pinn":
        return MuSource("dual_pinn", cal, path, shown=shown)

    def alone(reason: str) -> MuSource:
        reasons = (f"μ is the dual PINN's alone: {reason}",)
        return MuSource("dual_pinn", cal, path, warnings=reasons, shown=shown)

    if cal.pair is None:
        return alone(
            f"{shown(path)} calibrates no CNN to pair it with (written before the pair); "
            "rerun `dvc repro calibrate`"
        )
    companion = model.files.with_name(cal.pair.companion)
    if not companion.is_file():
        return alone(
            f"its CNN {shown(companion)}, which the calibration {shown(path)} names, is missing"
        )
    data = companion.read_bytes()  # hashed and loaded from the same bytes
    sha = hashlib.sha256(data).hexdigest()
    if sha != cal.pair.companion_sha256:
        return alone(
            f"{shown(companion)} is not the CNN calibrated with it (sha256 {sha[:12]}…, calibrated "
            f"{cal.pair.companion_sha256[:12]}…); rerun `dvc repro calibrate`"
        )
    try:
        cnn = Estimator.from_bytes(data, str(companion))
    except InputError as err:
        return alone(str(err))
    return MuSource(iv.PAIR, cal.pair.calibration, path, cnn, companion, shown=shown)


def with_mu_source(
    source: MuSource,
    est: Estimate,
    window: Window,
    length: float,
    well: WellProfile | None = None,
) -> Estimate:
    """The network's estimate with the μ of `source`: for the pair the geometric mean of the
    dual PINN's and the CNN's (`intervals.combine`), each member's in `members`. The field is
    the dual PINN's (its state network is conditioned on its own μ̂)."""
    from dataclasses import replace

    from drillpinn import intervals as iv

    members: dict[str, Any] = {"dual_pinn": {"mu_k": est.mu_k, "mu_s": est.mu_s}}
    if source.companion is None:
        return replace(est, mu_source=source.name, members=members)
    wells = None if well is None else [well]
    cnn = source.companion.mu(window.surface[None], np.array([float(length)]), wells)[0]
    members["cnn"] = {
        "mu_k": float(cnn[0]),
        "mu_s": float(cnn[1]),
        "file": source.shown(source.companion_path),
    }
    mu = iv.combine([np.array([[est.mu_k, est.mu_s]]), cnn[None]])[0]
    return replace(
        est, mu_k=float(mu[0]), mu_s=float(mu[1]), mu_source=source.name, members=members
    )


def mu_interval(
    model: LoadedModel,
    source: MuSource,
    window: Window,
    length: float,
    est: Estimate,
    flagged: bool = False,
    well: WellProfile | None = None,
) -> tuple[dict[str, Any] | None, list[str]]:
    """The calibrated interval of the returned (μk, μs) (`drillpinn.intervals`), and warnings.

    The calibration is `source`'s (`mu_source`: the pair's, or the dual PINN's own); its group
    is the regime (does the bit stick), read off the dual PINN's own bit speed on the training
    label times, and, with the calibrate stage's rule, the start (is the top drive at rest at
    the window's first sample: `intervals.groups_of`).
    `flagged`: the window already drew a warning about being unlike the training windows,
    where the calibration promises nothing.

    Returns:
        {level, regime, stuck_fraction, start, group, mu_k: [lo, hi], mu_s: [lo, hi],
        mu_source, calibration, n_wells (in that group), pooled (whether the group had too few
        wells for its own quantiles: then the pooled ones, with a warning)} (hi None when
        unbounded), or None with a warning saying why there is no interval.
    """
    from drillpinn import intervals as iv

    cal = source.calibration
    if cal is None:
        return None, [str(source.no_interval)]
    estimator = model.estimator
    if est.omega is not None and est.t is not None and est.t.size == len(estimator.t_label):
        # the estimate's own field on the training label times: its last depth is the bit
        bit, t = est.omega[None], est.t - est.t[0]
    else:  # μ only, or another time grid: the bit on the label times, as calibrated
        wells = None if well is None else [well]
        bit = estimator.field(window.surface[None], np.array([float(length)]), None, 2, wells).omega
        t = np.asarray(estimator.t_label, float)
    found = iv.groups_of(bit, t, window.surface[None, :, 0], cal.rule)
    group = str(found.names[0])
    bounds = cal.interval(np.array([[est.mu_k, est.mu_s]]), found.names, iv.LEVEL)[0]
    pooled = group in cal.pooled

    def pair(b: np.ndarray) -> list[float | None]:
        return [float(b[0]), float(b[1]) if math.isfinite(b[1]) else None]

    doc = {
        "level": iv.LEVEL,
        "regime": str(found.regimes[0]),
        "stuck_fraction": float(found.stuck[0]),
        "start": str(found.starts[0]),
        "group": group,
        "mu_k": pair(bounds[0]),
        "mu_s": pair(bounds[1]),
        "mu_source": source.name,
        "calibration": source.shown(source.calibration_path),
        "n_wells": cal.n_wells[group],
        "pooled": pooled,
    }
    warnings = []
    if flagged:
        warnings.append(
            f"the {100 * iv.LEVEL:.0f} % μ interval is calibrated on windows like the training "
            "ones; after the warnings above it may not hold the true μ"
        )
    open_ended = [
        c for c, b in zip(iv.COEFFICIENTS, bounds, strict=True) if not math.isfinite(b[1])
    ]
    if open_ended:
        warnings.append(
            f"the {100 * iv.LEVEL:.0f} % interval of {', '.join(open_ended)} has no upper bound: "
            f"the calibration has too few wells for that level ({doc['n_wells']} in the "
            f"{group} group); recalibrate on more wells (dvc repro calibrate)"
        )
    elif pooled:
        warnings.append(
            f"the {group} group has {doc['n_wells']} calibration wells, fewer than the "
            f"{iv.MIN_WELLS} its own interval needs: the interval is that of all "
            f"{sum(cal.n_wells.values())} calibration wells pooled"
        )
    return doc, warnings


def result_warnings(est: Estimate) -> list[str]:
    """Warnings about an estimate that is physically doubtful."""
    if est.mu_k > est.mu_s or est.mu_k <= 0:
        return [
            f"the estimate μk = {est.mu_k:.4g}, μs = {est.mu_s:.4g} violates 0 < μk ≤ μs; the "
            "record may be unlike the training data"
        ]
    return []


def summary(
    est: Estimate,
    *,
    input_file: str,
    record: SurfaceRecord,
    window: Window,
    model: LoadedModel,
    length: float,
    envelope: Envelope,
    warnings: list[str],
    state_out: str | None = None,
    method: str = "network",
    mu_spread: dict[str, Any] | None = None,
    cost_s: float | None = None,
    filter_info: dict[str, Any] | None = None,
    interval: dict[str, Any] | None = None,
    survey: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The JSON document of one estimate; the same keys for every method (`method`: network,
    assimilation or hybrid). The network adds whose μ it is (`mu_source`, `members`:
    `with_mu_source`) and its calibrated μ intervals (`mu_interval`; null without a
    calibration); the filter methods (`drillpinn.estimate_filter`) add the ensemble's
    spread of μ, their cost [s] and their settings; the network leaves those null. `survey`:
    the user's `--well` compared with the trained one (`plausibility.survey_check`), or None
    (the estimate then assumed `model.well`)."""
    from drillpinn import __version__

    return {
        "method": method,
        "mu_k": est.mu_k,
        "mu_s": est.mu_s,
        "mu_source": est.mu_source,
        "members": est.members,
        "mu_k_interval": None if interval is None else interval["mu_k"],
        "mu_s_interval": None if interval is None else interval["mu_s"],
        "interval": interval,
        "mu_spread": mu_spread,
        "cost_s": cost_s,
        "filter": filter_info,
        "length_m": float(length),
        "input": {
            "file": input_file,
            "columns": record.columns,
            "n_samples": int(record.t.size),
            "rate_hz": record.rate_hz,
            "t_start_s": float(record.t[0]),
            "t_end_s": float(record.t[-1]),
        },
        "window": {
            "t_start_s": window.t_start,
            "t_end_s": window.t_end,
            "duration_s": window.t_end - window.t_start,
            "n_samples": int(window.t.size),
            "n_input_samples": window.n_input,
            "resample_rate_hz": window.rate_hz,
            "resampling": window.resampling,
        },
        "model": {
            "source": model.source,
            "kind": model.kind,
            "run_id": model.run_id,
            "trained_length_range_m": list(envelope.length_range),
            "trained_length_range_source": envelope.length_source,
            "well": envelope.well.name,
            "well_source": envelope.well_source,
            # how the network's field was formed: its state network's alone (null) or blended
            # with the sideways march by these depth weights (docs/state_blend.md)
            "state_blend": None
            if model.estimator.blend is None
            else model.estimator.blend.to_dict(),
        },
        "survey": survey,
        "driller": driller_quantities(est),
        "state_out": state_out,
        "warnings": list(warnings),
        "drillpinn_version": __version__,
    }
