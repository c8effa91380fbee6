"""Out-of-distribution test suites (issue 14): the paper protocol with one condition changed.

Each suite is its own seeded set of `suites.n_wells` wells, stored in data/suites/<suite>/ in the
layout of data/sim (`drillpinn.data.dataset`), and read by the evaluate stage only:

    paper          the paper protocol itself (`simulate.scenario: paper`): from rest, the one
                   set point `simulate.rpm`, `simulate.omega_c`, the reference gains, clean, 20 Hz
    mid_operation  a `mid_operation_s` record of which the last `simulate.duration` seconds are
                   kept, re-timed to start at 0: the window opens with the string twisted
    rpm_<v>        set point v [rpm]
    noise_<level>  white noise on both surface channels, std = level × that channel's std over
                   the training wells (the split's normaliser); the state labels stay clean
    logger         the surface record sampled at `logger_hz`, brought back onto the model's grid
                   by linear interpolation as `drillpinn.estimate.select_window` does
    omega_c        the stick/slip threshold `suites.omega_c` (outside the training range)
    unseen_shapes  one drawn survey per well (`sim.surveys`) from `suites.unseen_shapes`, whose
                   ranges lie partly outside `simulate.survey.drawn` (up to horizontal, S-shapes,
                   near-vertical wells) and lengths `unseen_shapes.length`; surveys.json holds them

Every suite but unseen_shapes lies on the one survey `simulate.well` (`survey.mode: well`),
whatever survey mode training draws from; when training draws surveys its L may pass the end of
`simulate.well`, and these suites' L range then stops at its last station.

Every suite is built on the paper protocol whatever `simulate.scenario` trains on, so the suites
of a field-trained and a paper-trained model are the same wells, and each suite differs from the
`paper` suite by the one condition it names.

Wells of a suite are drawn as `data.dataset.sample_scenarios` draws them, from a generator
seeded by (suites.seed, the suite's kind, its position within the kind): suites differ from each
other, from the test wells and from training, and adding a set point or a noise level leaves the
other suites' wells as they were. `meta["config"]` is the configuration the suite was simulated
with (its own seed, record length, set point, ω_c); `meta["suite"]` says what was changed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drillpinn.config import Params, SimulateConfig, SurveyConfig
from drillpinn.data.dataset import Dataset, bit_stuck_fraction, generate, write_dataset
from drillpinn.errors import InputError
from drillpinn.files import atomic_dir
from drillpinn.sim.well import resolve_well
from drillpinn.window import window_grid

# suite kind -> its entry in the seed: fixed, so a new suite never moves another's wells
KINDS = {
    "paper": 0,
    "mid_operation": 1,
    "rpm": 2,
    "noise": 3,
    "logger": 4,
    "omega_c": 5,
    "unseen_shapes": 6,
}
# the wells of a suite are its SeedSequence's first child, the noise its second
_SCENARIO, _NOISE = 0, 1


@dataclass(frozen=True)
class SuiteSpec:
    """One suite: its name, the configuration it is simulated with and what follows.

    Attributes:
        name: directory name under data/suites/. kind: a key of `KINDS`.
        seed: (suites.seed, kind, position within the kind), the root of its SeedSequence.
        cfg: the simulate configuration (with the suite's own scenario seed and n_wells).
        window_s: seconds kept at the end of the record (= the training window).
        noise: noise std as a fraction of each channel's training std, or None.
        logger_hz: rate the surface record is sampled at before resampling, or None.
        changed: what differs from the paper protocol (meta["suite"]).
    """

    name: str
    kind: str
    seed: tuple[int, int, int]
    cfg: SimulateConfig
    window_s: float
    noise: float | None = None
    logger_hz: float | None = None
    changed: dict = dataclasses.field(default_factory=dict)


def _scenario_seed(seed: tuple[int, int, int]) -> int:
    child = np.random.SeedSequence(list(seed)).spawn(2)[_SCENARIO]
    return int(child.generate_state(1)[0])


def _noise_rng(seed: tuple[int, int, int]) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(list(seed)).spawn(2)[_NOISE])


def suite_specs(params: Params) -> list[SuiteSpec]:
    """Every suite of `params.suites`, in report order (paper first)."""
    s, sim = params.suites, params.simulate
    entries: list[tuple[str, str, int, dict, dict]] = [
        ("paper", "paper", 0, {}, {}),
        (
            "mid_operation",
            "mid_operation",
            0,
            {"duration": s.mid_operation_s},
            {"record_s": s.mid_operation_s, "window_start_s": s.mid_operation_s - sim.duration},
        ),
        *((f"rpm_{v:g}", "rpm", i, {"rpm": v}, {"rpm": v}) for i, v in enumerate(s.rpm)),
        *((f"noise_{v:g}", "noise", i, {}, {"noise": v}) for i, v in enumerate(s.noise)),
        ("logger", "logger", 0, {}, {"logger_hz": s.logger_hz}),
        ("omega_c", "omega_c", 0, {"omega_c": s.omega_c}, {"omega_c": s.omega_c}),
        (
            "unseen_shapes",
            "unseen_shapes",
            0,
            {
                "survey": SurveyConfig(mode="drawn", drawn=s.unseen_shapes.survey),
                "length_min": s.unseen_shapes.length[0],
                "length_max": s.unseen_shapes.length[1],
            },
            {"length": s.unseen_shapes.length, "survey": s.unseen_shapes.survey.model_dump()},
        ),
    ]
    # every suite but unseen_shapes: simulate.well, and the suites' own L range (the paper's),
    # so the suites keep their wells whatever range and surveys training draws
    reach = resolve_well(sim.well).max_depth
    paper_length = sim.paper_length
    if paper_length[1] > reach:
        raise InputError(
            f"simulate.paper_length reaches {paper_length[1]:g} m, beyond the survey {sim.well!r} "
            f"(0–{reach:g} m) the suites lie on; allowed: up to {reach:g} m"
        )
    one_survey = {
        "survey": sim.survey.model_copy(update={"mode": "well"}),
        "length_min": paper_length[0],
        "length_max": paper_length[1],
    }
    names = [e[0] for e in entries]
    if len(set(names)) != len(names):
        raise InputError(f"suites: two suites share a name in {names}; list each value once")
    specs = []
    for name, kind, pos, update, changed in entries:
        seed = (s.seed, KINDS[kind], pos)
        cfg = sim.model_copy(
            update={
                "scenario": "paper",
                "seed": _scenario_seed(seed),
                "n_wells": s.n_wells,
                **one_survey,
                **update,
            }
        )
        specs.append(
            SuiteSpec(
                name,
                kind,
                seed,
                cfg,
                sim.duration,
                noise=changed.get("noise"),
                logger_hz=changed.get("logger_hz"),
                changed=changed,
            )
        )
    return specs


def suite_names(params: Params) -> list[str]:
    """Names of the suites, in report order."""
    return [spec.name for spec in suite_specs(params)]


def last_window(ds: Dataset, window_s: float, dt_out: float) -> Dataset:
    """The last `window_s` seconds of `ds`, re-timed to start at 0 (surface, motor torque and
    labels; the manifest's duration_s becomes the window's)."""
    offset = float(ds.t_label[-1]) - window_s
    t_surf = np.asarray(ds.t_surface)
    i_surf = int(np.argmin(np.abs(t_surf - offset)))
    i_label = int(np.argmin(np.abs(np.asarray(ds.t_label) - offset)))
    i_motor = round(offset / dt_out)
    for times, i in ((t_surf, i_surf), (ds.t_label, i_label)):
        if abs(times[i] - offset) > 1e-9:
            raise InputError(
                f"the window start {offset:g} s is not a sample time of the record (sampled "
                f"every {times[1] - times[0]:g} s); choose suites.mid_operation_s accordingly"
            )
    manifest = ds.manifest.copy()
    manifest["duration_s"] = window_s
    return dataclasses.replace(
        ds,
        manifest=manifest,
        surface=ds.surface[:, i_surf:],
        t_surface=t_surf[: t_surf.size - i_surf].copy(),
        tau_m_full=ds.tau_m_full[:, i_motor:],
        t_label=np.asarray(ds.t_label)[: ds.t_label.size - i_label].copy(),
        omega=ds.omega[:, i_label:],
        tau=ds.tau[:, i_label:],
    )


def logged(surface: np.ndarray, t_surface: np.ndarray, logger_hz: float) -> np.ndarray:
    """The surface record (well, time, 2) sampled every 1/logger_hz s, then linearly
    interpolated back onto the model's grid over the same span (well, time, 2)."""
    rate = 1.0 / float(t_surface[1] - t_surface[0])
    stride = rate / logger_hz
    if abs(stride - round(stride)) > 1e-9 or round(stride) < 1:
        raise InputError(
            f"suites.logger_hz = {logger_hz:g} must divide the surface rate ({rate:g} Hz)"
        )
    stride = round(stride)
    t_log = t_surface[::stride]
    duration = float(t_surface[-1] - t_surface[0])
    t = window_grid(t_log, t_surface.size, duration)
    out = np.empty_like(surface, dtype=np.float64)
    for w in range(surface.shape[0]):
        for c in range(surface.shape[2]):
            out[w, :, c] = np.interp(t, t_log, surface[w, ::stride, c])
    return out


def noisy(
    surface: np.ndarray, level: float, channel_std: tuple[float, float], rng: np.random.Generator
) -> np.ndarray:
    """surface (well, time, 2) plus white noise of std level × channel_std[c] per channel."""
    scale = level * np.asarray(channel_std, dtype=np.float64)
    return surface + rng.standard_normal(surface.shape) * scale


def generate_suite(
    spec: SuiteSpec,
    channel_std: tuple[float, float],
    on_progress: Callable[[int], None] | None = None,
) -> Dataset:
    """Simulate one suite (seeded by `spec.seed`) and apply its window and measurement effects.

    Args:
        channel_std: std of (ω_TD [rad/s], τ_m [N m]) over the training wells (the noise scale).
    """
    ds = generate(spec.cfg, on_progress=on_progress)
    dt_out = spec.cfg.string_params().numerics.dt_out
    if spec.cfg.duration > spec.window_s:
        ds = last_window(ds, spec.window_s, dt_out)
        res = _LabelView(ds.t_label, ds.omega)
        ds.manifest["bit_stuck_fraction"] = bit_stuck_fraction(res, spec.cfg.omega_c)
    surface = np.asarray(ds.surface, dtype=np.float64)
    if spec.logger_hz is not None:
        surface = logged(surface, np.asarray(ds.t_surface), spec.logger_hz)
    if spec.noise is not None:
        surface = noisy(surface, spec.noise, channel_std, _noise_rng(spec.seed))
    meta = {
        **ds.meta,
        "surface_shape": list(surface.shape),
        "label_shape": list(ds.omega.shape),
        "suite": {
            "name": spec.name,
            "seed": list(spec.seed),
            "changed": spec.changed,
            "window_s": spec.window_s,
            "noise_std": (
                [spec.noise * s for s in channel_std] if spec.noise is not None else None
            ),
            "tau_m_full": "as simulated (no measurement effects)",
        },
    }
    return dataclasses.replace(
        ds,
        surface=np.ascontiguousarray(surface),
        t_surface=np.ascontiguousarray(ds.t_surface),
        tau_m_full=np.ascontiguousarray(ds.tau_m_full),
        t_label=np.ascontiguousarray(ds.t_label),
        omega=np.ascontiguousarray(ds.omega),
        tau=np.ascontiguousarray(ds.tau),
        meta=meta,
    )


@dataclass(frozen=True)
class _LabelView:
    """What `bit_stuck_fraction` reads of a simulation result (after the window is cut)."""

    t_field: np.ndarray
    omega: np.ndarray


def generate_suites(
    params: Params, channel_std: tuple[float, float]
) -> Iterator[tuple[SuiteSpec, Dataset]]:
    """Every suite in report order, one in memory at a time."""
    for spec in suite_specs(params):
        yield spec, generate_suite(spec, channel_std)


def write_suites(
    params: Params,
    channel_std: tuple[float, float],
    out_dir: Path,
    on_suite: Callable[[SuiteSpec, Dataset], None] | None = None,
) -> None:
    """Generate every suite into out_dir/<suite>/; out_dir is replaced only once all are done."""
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    with atomic_dir(out_dir) as tmp:
        for spec, ds in generate_suites(params, channel_std):
            (tmp / spec.name).mkdir()
            write_dataset(ds, tmp / spec.name)
            if on_suite is not None:
                on_suite(spec, ds)
