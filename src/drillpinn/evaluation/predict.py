"""Run every estimator on the validation wells: μ, the state field, and their latency.

Estimators (design.md decision 7):
    dual_pinn    network 1 gives μ, network 2 the field on the label grid;
    cnn          μ only;
    replay       the simulator re-run from rest with the dual PINN's μ and the measured motor
                 torque (every 0.01-s controller sample, replayed open loop), a non-learned state
                 estimate; `replay_cnn` does the same with the CNN's μ;
    sideways     the state marched from the measured surface down the string
                 (`drillpinn.physics.sideways`: d'Alembert through each section, the steady
                 torque profile with the dual PINN's μk), a physics state estimate that needs
                 no initial state and no training;
    model_based  the ensemble Kalman filter (`drillpinn.assimilation`) from its own prior;
    hybrid       the same filter started from the dual PINN's μ.
The simulator needs 0 < μk ≤ μs: estimates are clipped into that cone first (documented in the
report; with the true μ the re-simulation reproduces the labels to round-off).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from drillpinn.assimilation import EnKFSettings, MuPrior, assimilate
from drillpinn.config import AssimilationConfig, SimulateConfig
from drillpinn.data.dataset import Dataset
from drillpinn.estimator import Estimator, FieldEstimate
from drillpinn.intervals import MU_FLOOR  # also the smallest μ handed to the simulator
from drillpinn.sim.simulate import simulate


@dataclass(frozen=True)
class Prediction:
    """One estimator's output on a split's wells.

    Attributes:
        mu: (well, 2) (μk, μs).
        omega, tau: (well, label_time, depth) [rad/s], [N m], or None (μ-only estimators).
        latency_ms: per well, μ only; latency_field_ms: per well, μ + field (or None).
    """

    mu: np.ndarray
    omega: np.ndarray | None
    tau: np.ndarray | None
    latency_ms: float
    latency_field_ms: float | None = None


def _inputs(ds: Dataset, ids: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Physical surface signals (well, time, 2) and L (well,) of the wells `ids`."""
    return np.asarray(ds.surface[ids]), ds.manifest["length_m"].to_numpy()[ids]


def _median_ms(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def predict_dual(
    estimator: Estimator, ds: Dataset, ids: list[int], repeats: int = 5, chunk: int = 16
) -> Prediction:
    """μ and the field of every well `ids` from the dual PINN (on the label grid)."""
    surface, length = _inputs(ds, ids)
    wells = ds.wells(ids)
    n_x = ds.omega.shape[2]
    # in chunks of wells: bounded memory, and the batch shapes of the original evaluation
    parts = [
        estimator.field(
            surface[i : i + chunk],
            length[i : i + chunk],
            None,
            n_x,
            wells[i : i + chunk],
        )
        for i in range(0, len(ids), chunk)
    ]
    mu, omega, tau = (np.concatenate([getattr(p, k) for p in parts]) for k in FieldEstimate._fields)
    one_s, one_l, one_w = surface[:1], length[:1], wells[:1]
    lat_mu = _median_ms(lambda: estimator.mu(one_s, one_l, one_w), repeats)
    lat_field = _median_ms(lambda: estimator.field(one_s, one_l, None, n_x, one_w), repeats)
    return Prediction(mu, omega, tau, lat_mu, lat_field)


def predict_cnn(estimator: Estimator, ds: Dataset, ids: list[int], repeats: int = 5) -> Prediction:
    """μ of every well `ids` from the CNN baseline."""
    surface, length = _inputs(ds, ids)
    wells = ds.wells(ids)
    mu = estimator.mu(surface, length, wells)
    one_w = wells[:1]
    lat = _median_ms(lambda: estimator.mu(surface[:1], length[:1], one_w), repeats)
    return Prediction(mu, None, None, lat)


def feasible_mu(mu: np.ndarray) -> np.ndarray:
    """Clip (μk, μs) into the simulator's cone MU_FLOOR ≤ μk ≤ μs."""
    mu_s = np.maximum(mu[:, 1], MU_FLOOR)
    mu_k = np.clip(mu[:, 0], MU_FLOOR, mu_s)
    return np.stack([mu_k, mu_s], axis=1)


def predict_replay(cfg: SimulateConfig, ds: Dataset, ids: list[int], mu: np.ndarray) -> Prediction:
    """Re-simulate the wells from rest with estimated μ, their measured motor torque (open
    loop) and their own ω_c (a window that does not start from rest is replayed from rest)."""
    mu = feasible_mu(mu)
    man = ds.manifest.iloc[ids]
    params, well = cfg.string_params(), ds.wells(ids)
    t_label = np.asarray(ds.t_label)

    def run(sel: slice):
        return simulate(
            params,
            well[sel],
            man["length_m"].to_numpy()[sel],
            mu[sel, 1],
            mu[sel, 0],
            man["rpm"].to_numpy()[sel],
            man["duration_s"].to_numpy()[sel],
            t_field=t_label,
            depths=np.asarray(ds.x_label[ids])[sel],
            motor_torque=np.asarray(ds.tau_m_full[ids])[sel],
            omega_c=man["omega_c"].to_numpy()[sel],
        )

    res = run(slice(None))
    # real-time latency: one well alone (the batch amortises nothing a rig would have)
    lat = _median_ms(lambda: run(slice(0, 1)), repeats=1)
    return Prediction(mu, res.omega, res.tau, float("nan"), lat)


def predict_sideways(
    cfg: SimulateConfig,
    ds: Dataset,
    ids: list[int],
    mu: np.ndarray,
    omega_std: float,
    repeats: int = 5,
    chunk: int = 32,
) -> Prediction:
    """The field of every well `ids` marched sideways from its surface record (on the label
    grid), the steady torque profile from `mu`'s μk; the surface read through the adaptive
    filter on the scale `omega_std` (the training wells' ω_TD std, as the dual PINN reads it)."""
    import torch

    from drillpinn.models.boundary import measured_boundary
    from drillpinn.physics.profile import StringProfile
    from drillpinn.physics.sideways import sideways_field

    mu = feasible_mu(mu)
    man = ds.manifest.iloc[ids]
    params = cfg.string_params()
    surface = np.asarray(ds.surface[ids])
    t_surface = np.asarray(ds.t_surface)
    dt = float(t_surface[1] - t_surface[0])
    t_label = torch.as_tensor(np.asarray(ds.t_label, dtype=np.float64))
    x_label = np.asarray(ds.x_label[ids], dtype=np.float64)
    lengths, omega_c = man["length_m"].to_numpy(), man["omega_c"].to_numpy()
    wells = ds.wells(ids)

    def run(sel: slice) -> tuple[np.ndarray, np.ndarray]:
        profile = StringProfile.from_params(params, lengths[sel], wells[sel], omega_c=omega_c[sel])
        s = torch.as_tensor(surface[sel])
        w, tau_top = measured_boundary(
            s[..., 0], s[..., 1], dt, "adaptive", omega_std, params.top_drive.inertia
        )
        out = sideways_field(
            w,
            tau_top,
            dt,
            profile,
            torch.as_tensor(mu[sel, 0]),
            t_label,
            torch.as_tensor(x_label[sel]),
        )
        return out.omega.numpy().astype(np.float32), out.tau.numpy().astype(np.float32)

    parts = [run(slice(i, i + chunk)) for i in range(0, len(ids), chunk)]
    omega = np.concatenate([p[0] for p in parts])
    tau = np.concatenate([p[1] for p in parts])
    lat = _median_ms(lambda: run(slice(0, 1)), repeats)
    return Prediction(mu, omega, tau, float("nan"), lat)


def filter_settings(cfg: AssimilationConfig) -> EnKFSettings:
    """The filter's settings from params.yaml's `evaluate.assimilation` (the rest: defaults)."""
    return EnKFSettings(
        n_members=cfg.n_members,
        update_s=cfg.update_s,
        torque_obs_std=cfg.torque_obs_std,
        inflation=cfg.inflation,
        param_jitter=cfg.param_jitter,
    )


def hybrid_prior(cfg: AssimilationConfig, sim: SimulateConfig, mu: np.ndarray) -> MuPrior:
    """The hybrid's prior: the network's (μk, μs) with std `prior_rel_std` × each value.

    The filter needs 0 < μk < μs: μs is floored at MU_FLOOR and μk/μs clipped into the training
    range [ratio_min, ratio_max] (a ratio near 1 would make the spread of logit μk/μs blow up)."""
    mu_s = np.maximum(mu[:, 1], MU_FLOOR)
    ratio = np.clip(mu[:, 0] / mu_s, sim.ratio_min, min(sim.ratio_max, 0.99))
    mean = np.stack([ratio * mu_s, mu_s], axis=1)
    return MuPrior(mean=mean, std=np.asarray(cfg.prior_rel_std) * mean)


def predict_assimilation(
    cfg: AssimilationConfig,
    sim: SimulateConfig,
    ds: Dataset,
    ids: list[int],
    prior: MuPrior | None = None,
    desc: str = "filter",
    progress: bool = True,
) -> Prediction:
    """(μk, μs) and the fields on the label grid of the wells `ids` from the ensemble Kalman
    filter (`prior`: its own default when None). Every well is filtered with `sim.omega_c`:
    a field well's own threshold is unknown to every estimator. `latency_field_ms`: the wall
    time per well of the whole window (all wells in one batch)."""
    from tqdm import tqdm

    surface, length = _inputs(ds, ids)
    with tqdm(total=100, desc=desc, unit="%", disable=not progress) as bar:

        def advance(fraction: float) -> None:
            bar.update(round(100 * fraction) - bar.n)

        res = assimilate(
            surface,
            np.asarray(ds.t_surface),
            length,
            sim,
            filter_settings(cfg),
            cfg.seed,
            t_label=np.asarray(ds.t_label),
            x_label=np.asarray(ds.x_label[ids]),
            prior=prior,
            wells=ds.wells(ids),
            on_progress=advance,
        )
    return Prediction(res.mu, res.omega, res.tau, float("nan"), 1e3 * res.cost_s / len(ids))
