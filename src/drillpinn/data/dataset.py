"""The simulated dataset: scenario sampling, batched generation, storage on disk.

Layout of a dataset directory (every array `.npy`, so the same params give byte-identical files;
`.npz` would stamp zip entries with the write time):

    manifest.parquet  one row per well: well_id, length_m, mu_s, mu_k, ratio, rpm (mean
                      set-point target over the window), rpm_min, rpm_max, duration_s (the
                      window), window_start_s (in the simulated record), omega_c, kp, ki, n_sub,
                      bit_stuck_fraction
    surface.npy       (well, time, 2) float64: ω_TD [rad/s], τ_m [N m] at `surface_rate_hz`
    t_surface.npy     (time,) [s]
    tau_m_full.npy    (well, step) float64: τ_m at every 0.01-s controller step [N m], what the
                      model-based baseline replays (zero-order hold, exactly as simulated)
    t_label.npy       (label_time,) [s]
(every time is relative to the window's start: 0 … `duration`)
    x_label.npy       (well, depth) [m], `label_depths` points from 0 to L
    omega.npy, tau.npy (well, label_time, depth) float32 [rad/s], [N m]
    meta.json         the simulate config and the sizes
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from dataclasses import replace as dataclass_replace
from pathlib import Path

import numpy as np
import pandas as pd

from drillpinn.config import SimulateConfig
from drillpinn.errors import InputError
from drillpinn.files import directory_hash  # noqa: F401 (the dataset's identity, re-exported)
from drillpinn.sim.params import StringParams
from drillpinn.sim.simulate import SimulationResult, simulate, steps_for
from drillpinn.sim.surveys import draw_surveys
from drillpinn.sim.well import WellProfile, resolve_well
from drillpinn.startup import STARTUP_S  # bit speed below ω_c after it counts as stuck

ARRAY_FILES = ("surface", "t_surface", "tau_m_full", "t_label", "x_label", "omega", "tau")
# independent streams of the field scenario's draws (the paper draws come first, from the seed)
_FIELD_STREAM, _SCHEDULE_STREAM, _SURVEY_STREAM = 1, 2, 3
SURVEYS_FILE = "surveys.json"
FIELD_CHUNK = 64  # wells simulated per call in the field scenario (memory: their full records)


@dataclass(frozen=True)
class Scenarios:
    """Sampled wells, one entry per well (arrays of shape (well,)).

    The paper scenario fills the field entries with its constants: every window starts at 0
    from rest under the one set point `rpm`, with `omega_c` and the reference gains.
    `schedules[i]` is well i's set-point schedule as knots (times [s], targets [rpm]) of a
    piecewise-linear function of time, held after its last knot.
    """

    length: np.ndarray
    mu_s: np.ndarray
    ratio: np.ndarray
    window_start: np.ndarray
    omega_c: np.ndarray
    kp: np.ndarray
    ki: np.ndarray
    schedules: tuple[tuple[np.ndarray, np.ndarray], ...]

    @property
    def mu_k(self) -> np.ndarray:
        return self.ratio * self.mu_s


def sample_schedule(
    cfg: SimulateConfig, record_s: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Knots (times [s], targets [rpm]) of one well's set-point schedule over `record_s`.

    The first set point holds from 0 s; after each hold ~ U[hold_s] the set point moves to a new
    value ~ U[rpm], as a step (probability `step_fraction`, one controller step long) or a ramp
    of U[ramp_s] seconds.
    """
    f = cfg.field
    times, values = [0.0], [float(rng.uniform(*f.rpm))]
    t = 0.0
    while True:
        t += float(rng.uniform(*f.hold_s))
        if t >= record_s:
            break
        target = float(rng.uniform(*f.rpm))
        ramp = 0.01 if rng.random() < f.step_fraction else float(rng.uniform(*f.ramp_s))
        times += [t, t + ramp]
        values += [values[-1], target]
        t += ramp
    return np.asarray(times), np.asarray(values)


def schedule_targets(knots: tuple[np.ndarray, np.ndarray], n_steps: int, dt: float) -> np.ndarray:
    """(n_steps,) the schedule's target [rpm] at every controller step t_k = k·dt."""
    return np.interp(np.arange(n_steps) * dt, knots[0], knots[1])


def sample_scenarios(cfg: SimulateConfig, rng: np.random.Generator) -> Scenarios:
    """L ~ U[length], μs ~ U[mu_s], μk = r·μs with r ~ U[ratio] (so μk ≤ μs by construction),
    drawn from `rng` first; in the field scenario then the window start, ω_c and the PI gains
    (stream (seed, 1)) and each well's schedule (stream (seed, 2, well)), so a well's L and μ
    are those of the paper scenario with the same seed, and its schedule does not depend on how
    many wells are drawn."""
    n = cfg.n_wells
    length = rng.uniform(cfg.length_min, cfg.length_max, n)
    mu_s = rng.uniform(cfg.mu_s_min, cfg.mu_s_max, n)
    ratio = rng.uniform(cfg.ratio_min, cfg.ratio_max, n)
    top = StringParams().top_drive
    if cfg.scenario == "paper":
        const = (np.array([0.0]), np.array([cfg.rpm]))
        return Scenarios(
            length,
            mu_s,
            ratio,
            np.zeros(n),
            np.full(n, cfg.omega_c),
            np.full(n, top.kp),
            np.full(n, top.ki),
            (const,) * n,
        )
    f = cfg.field
    extra = np.random.default_rng([cfg.seed, _FIELD_STREAM])
    low, high = f.window_start_s
    start = extra.integers(round(np.ceil(low)), round(np.floor(high)) + 1, n).astype(float)
    start[extra.random(n) < f.from_rest] = 0.0
    omega_c = extra.uniform(*f.omega_c, n)
    log_gain = np.log(f.gain_factor)
    kp = top.kp * np.exp(extra.uniform(*log_gain, n))
    ki = top.ki * np.exp(extra.uniform(*log_gain, n))
    # each schedule spans the longest possible record, so it depends on (seed, well) only
    longest = float(high) + cfg.duration
    schedules = tuple(
        sample_schedule(cfg, longest, np.random.default_rng([cfg.seed, _SCHEDULE_STREAM, i]))
        for i in range(n)
    )
    return Scenarios(length, mu_s, ratio, start, omega_c, kp, ki, schedules)


@dataclass(frozen=True)
class Dataset:
    """A dataset in memory; see the module docstring for shapes and units."""

    manifest: pd.DataFrame
    surface: np.ndarray
    t_surface: np.ndarray
    tau_m_full: np.ndarray
    t_label: np.ndarray
    x_label: np.ndarray
    omega: np.ndarray
    tau: np.ndarray
    meta: dict
    surveys: tuple[WellProfile, ...] = ()

    @property
    def n_wells(self) -> int:
        return len(self.manifest)

    def wells(self, ids: np.ndarray | list[int] | None = None) -> list[WellProfile]:
        """The inclination profile of each well in `ids` (row positions; default all).

        A dataset written before surveys were stored has every well on the configured
        `simulate.well` of its `meta["config"]` (a survey CSV is read relative to the working
        directory)."""
        ids = np.arange(self.n_wells) if ids is None else np.asarray(ids, dtype=np.int64)
        if "survey" not in self.manifest.columns:
            return [resolve_well(self.meta["config"]["well"])] * len(ids)
        index = self.manifest["survey"].to_numpy(np.int64)[ids]
        if index.size and (index.min() < 0 or index.max() >= len(self.surveys)):
            bad = int(index[(index < 0) | (index >= len(self.surveys))][0])
            raise InputError(
                f"dataset: a well refers to survey {bad}, but {len(self.surveys)} surveys are "
                "stored (surveys.json missing or damaged); re-run the simulate stage"
            )
        return [self.surveys[i] for i in index]


@dataclass(frozen=True)
class _Window:
    """The training window of every well: what `generate` keeps of the simulated records."""

    omega_td: np.ndarray  # (well, step) at every controller step of the window
    tau_m: np.ndarray
    omega: np.ndarray  # (well, label_time, depth)
    tau: np.ndarray
    rpm: np.ndarray  # (well, step) target [rpm]
    n_sub: np.ndarray
    cell_updates: int


def _simulate_paper(
    cfg: SimulateConfig, sc: Scenarios, params, well, t_label, depths, on_progress
) -> _Window:
    res = simulate(
        params,
        well,
        sc.length,
        sc.mu_s,
        sc.mu_k,
        cfg.rpm,
        cfg.duration,
        t_field=t_label,
        depths=depths,
        on_progress=on_progress,
    )
    rpm = np.full(res.tau_m.shape, cfg.rpm)
    return _Window(res.omega_td, res.tau_m, res.omega, res.tau, rpm, res.n_sub, res.cell_updates)


def _simulate_field(
    cfg: SimulateConfig, sc: Scenarios, params, well, t_label, depths, on_progress
) -> _Window:
    """Simulate each well's whole record in chunks and keep its window (the last
    `cfg.duration` s), so memory holds the records of one chunk only."""
    dt = params.numerics.dt_out
    n, n_win = cfg.n_wells, steps_for(cfg.duration, dt)
    first = np.rint(sc.window_start / dt).astype(np.int64)
    out = _Window(
        np.empty((n, n_win)),
        np.empty((n, n_win)),
        np.empty((n, t_label.size, depths.shape[1]), dtype=np.float32),
        np.empty((n, t_label.size, depths.shape[1]), dtype=np.float32),
        np.empty((n, n_win)),
        np.empty(n, dtype=np.int64),
        0,
    )
    updates = 0
    for lo in range(0, n, FIELD_CHUNK):
        sl = slice(lo, min(lo + FIELD_CHUNK, n))
        record = sc.window_start[sl] + cfg.duration
        n_rec = steps_for(float(record.max()), dt)
        rpm = np.stack([schedule_targets(k, n_rec, dt) for k in sc.schedules[sl]])
        res = simulate(
            params,
            well[sl],
            sc.length[sl],
            sc.mu_s[sl],
            sc.mu_k[sl],
            rpm,
            record,
            t_field=sc.window_start[sl, None] + t_label[None, :],
            depths=depths[sl],
            omega_c=sc.omega_c[sl],
            kp=sc.kp[sl],
            ki=sc.ki[sl],
            chunk_size=FIELD_CHUNK,
        )
        for j, i in enumerate(range(sl.start, sl.stop)):
            win = slice(first[i], first[i] + n_win)
            out.omega_td[i], out.tau_m[i] = res.omega_td[j, win], res.tau_m[j, win]
            out.rpm[i] = rpm[j, win]
        out.omega[sl], out.tau[sl], out.n_sub[sl] = res.omega, res.tau, res.n_sub
        updates += res.cell_updates
        if on_progress is not None:
            on_progress(sl.stop - lo)
    return dataclass_replace(out, cell_updates=updates)


def generate(
    cfg: SimulateConfig,
    on_progress: Callable[[int], None] | None = None,
) -> Dataset:
    """Sample the wells (seeded) and simulate them in batches."""
    rng = np.random.default_rng(cfg.seed)
    sc = sample_scenarios(cfg, rng)
    params = cfg.string_params()
    surveys, survey_index = well_surveys(cfg, sc.length)
    well = [surveys[i] for i in survey_index]
    t_label = np.arange(round(cfg.duration / cfg.label_dt) + 1) * cfg.label_dt
    depths = np.linspace(0.0, 1.0, cfg.label_depths)[None, :] * sc.length[:, None]
    run = _simulate_paper if cfg.scenario == "paper" else _simulate_field
    res = run(cfg, sc, params, well, t_label, depths, on_progress)
    stride = round(100 / cfg.surface_rate_hz)  # plain decimation, as Redaud et al. (spec §4)
    surface = np.stack([res.omega_td[:, ::stride], res.tau_m[:, ::stride]], axis=-1)
    t = np.arange(res.tau_m.shape[1]) * params.numerics.dt_out
    manifest = pd.DataFrame(
        {
            "well_id": np.arange(cfg.n_wells, dtype=np.int64),
            "length_m": sc.length,
            "mu_s": sc.mu_s,
            "mu_k": sc.mu_k,
            "ratio": sc.ratio,
            "rpm": res.rpm.mean(axis=1),
            "rpm_min": res.rpm.min(axis=1),
            "rpm_max": res.rpm.max(axis=1),
            "duration_s": np.full(cfg.n_wells, cfg.duration),
            "window_start_s": sc.window_start,
            "omega_c": sc.omega_c,
            "kp": sc.kp,
            "ki": sc.ki,
            "n_sub": res.n_sub.astype(np.int64),
            "bit_stuck_fraction": bit_stuck_fraction(_Labels(t_label, res.omega), cfg.omega_c),
            "survey": survey_index,
        }
    )
    meta = {
        "config": cfg.model_dump(),
        "n_wells": cfg.n_wells,
        "surface_shape": list(surface.shape),
        "label_shape": list(res.omega.shape),
        "cell_updates": res.cell_updates,
        "channels": ["omega_td_rad_per_s", "tau_m_Nm"],
    }
    return Dataset(
        manifest,
        surface,
        t[::stride].copy(),
        res.tau_m,
        t_label,
        depths,
        res.omega,
        res.tau,
        meta,
        tuple(surveys),
    )


def well_surveys(cfg: SimulateConfig, lengths: np.ndarray) -> tuple[list[WellProfile], np.ndarray]:
    """The distinct surveys and each well's index into them: `simulate.well` for all wells
    (mode well), or one drawn per well from stream (seed, 3) (mode drawn), so drawing surveys
    leaves every well's L, μ and schedule as they were."""
    n = lengths.size
    if cfg.survey.mode == "drawn":
        rng = np.random.default_rng([cfg.seed, _SURVEY_STREAM])
        return draw_surveys(rng, n, cfg.survey.drawn, lengths), np.arange(n, dtype=np.int64)
    well = resolve_well(cfg.well)
    if float(np.max(lengths)) > well.max_depth:
        raise InputError(
            f"simulate.length_max = {cfg.length_max} m is beyond the survey {well.name!r} "
            f"(0–{well.max_depth:g} m)"
        )
    return [well], np.zeros(n, dtype=np.int64)


def surveys_to_json(surveys: tuple[WellProfile, ...] | list[WellProfile]) -> str:
    """The surveys as JSON text: a list of {name, md, inclination_deg}."""
    rows = [
        {"name": w.name, "md": list(w.md), "inclination_deg": list(w.inclination_deg)}
        for w in surveys
    ]
    return json.dumps(rows, indent=1) + "\n"


def surveys_from_json(text: str, source: str = SURVEYS_FILE) -> tuple[WellProfile, ...]:
    """Inverse of `surveys_to_json`; a malformed entry is one InputError naming it."""
    try:
        rows = json.loads(text)
        return tuple(
            WellProfile(r["name"], tuple(r["md"]), tuple(r["inclination_deg"])) for r in rows
        )
    except (ValueError, KeyError, TypeError) as err:
        raise InputError(f"{source} is not a list of {{name, md, inclination_deg}}: {err}") from err


@dataclass(frozen=True)
class _Labels:
    """What `bit_stuck_fraction` reads: the label times and the ω labels."""

    t_field: np.ndarray
    omega: np.ndarray


def bit_stuck_fraction(res: SimulationResult | _Labels, omega_c: float) -> np.ndarray:
    """Fraction of label times after start-up at which the bit (last depth) is below ω_c."""
    after = res.t_field >= STARTUP_S
    if not np.any(after):
        after = np.ones_like(res.t_field, dtype=bool)
    bit = np.abs(res.omega[:, after, -1])
    return np.mean(bit < omega_c, axis=1).astype(np.float64)


def write_dataset(ds: Dataset, directory: Path) -> None:
    """Write every file into an existing (temporary) directory."""
    ds.manifest.to_parquet(directory / "manifest.parquet", index=False)
    for name in ARRAY_FILES:
        np.save(directory / f"{name}.npy", getattr(ds, name), allow_pickle=False)
    (directory / "meta.json").write_text(json.dumps(ds.meta, indent=2, sort_keys=True) + "\n")
    if ds.surveys:
        (directory / SURVEYS_FILE).write_text(surveys_to_json(ds.surveys))


def read_dataset(directory: str | Path, mmap: bool = True) -> Dataset:
    """Load a dataset directory (arrays memory-mapped by default)."""
    directory = Path(directory)
    missing = [
        f
        for f in ("manifest.parquet", "meta.json", *(f"{n}.npy" for n in ARRAY_FILES))
        if not (directory / f).is_file()
    ]
    if missing:
        raise InputError(
            f"dataset {directory} is incomplete (missing {', '.join(missing)}); "
            "run the simulate stage (dvc repro simulate)"
        )
    arrays = {
        n: np.load(directory / f"{n}.npy", mmap_mode="r" if mmap else None) for n in ARRAY_FILES
    }
    surveys_path = directory / SURVEYS_FILE
    surveys = (
        surveys_from_json(surveys_path.read_text(), str(surveys_path))
        if surveys_path.is_file()
        else ()
    )
    return Dataset(
        manifest=pd.read_parquet(directory / "manifest.parquet"),
        meta=json.loads((directory / "meta.json").read_text()),
        surveys=surveys,
        **arrays,
    )


def dataset_sizes(ds: Dataset) -> dict[str, float]:
    """Sizes to print and log: wells, samples and megabytes per array."""
    sizes: dict[str, float] = {
        "n_wells": ds.n_wells,
        "n_surface_samples": ds.surface.shape[1],
        "n_label_times": ds.t_label.size,
        "n_label_depths": ds.x_label.shape[1],
    }
    for name in ARRAY_FILES:
        sizes[f"mb_{name}"] = round(getattr(ds, name).nbytes / 2**20, 3)
    return sizes
