"""The reduced-protocol experiments behind docs/state_head.md (validation wells only).

    python experiments/reduced_protocol.py train NAME '{"state_head": "fourier"}' [EPOCHS] [WELLS]
        [DATA]
        trains the dual PINN with `train` overrides on the first WELLS (400) train wells and
        WELLS/4 validation wells of DATA (data/sim) + data/split for EPOCHS (15) epochs, seed
        from params.yaml, one thread; prints the validation metrics; runs land in
        experiments/runs/NAME/ (git-ignored), its per-epoch history in models/dual_pinn/.
    python experiments/reduced_protocol.py paper_data [DIR]
        the paper-scenario twin of data/sim (same seed and count: the same wells' L and μ,
        from rest at 60 rpm) into DIR (experiments/runs/paper_data), for the scenario
        comparison on validation wells.
    python experiments/reduced_protocol.py variant_data DIR '{"field": {"from_rest": 0.5}}'
        data/sim's wells (same seed and count) with `simulate` overrides, into DIR.
    python experiments/reduced_protocol.py score CKPT DATA [N_WELLS] [NOISE]
        μk, μs (mean relative error, with its 95 % bootstrap interval over wells) and ω, τ
        (pooled relative L2) of a checkpoint on the first N_WELLS (100) validation wells of the
        split, read from the dataset DATA, with seeded white noise of NOISE (0) × each
        channel's training std on the surface signals (as the noise suites).
    python experiments/reduced_protocol.py compare CKPT_A CKPT_B DATA [N_WELLS] [NOISE]
        two checkpoints on the same wells as `score` reads them, paired per well: the mean of
        a − b (95 % paired bootstrap interval) of the μk, μs relative errors and of the
        per-well ω, τ relative L2. CKPT@adaptive (or @central) reads the measured boundary
        that way at inference, whatever the checkpoint was trained with. A CKPT ending in
        .estimator is an exported estimator file; a DATA other than data/sim (data/test) is
        read from its first N_WELLS wells instead of the split's validation wells.
    python experiments/reduced_protocol.py lift [N_WELLS]
        how well the local head's boundary lift reproduces the simulated surface node on the
        first N_WELLS (100) wells: τ_m − J_TD·dω_TD/dt (central, backward, forward differences)
        and τ_m alone against τ(t, 0), ω_TD against ω(t, 0) (relative L2).
    python experiments/reduced_protocol.py profile CKPT [N_WELLS] [val|train]
        a checkpoint's field error by depth and by time on the first N_WELLS (40) validation
        (or training) wells, each read on its own survey, as fractions of the field's RMS, the
        correlation of the per-well ω error with the bit's stuck fraction and with L, and its
        mean over each quarter of the wells ranked by stuck fraction.

Needs `dvc repro split` first. Not part of the pipeline: a record of how the defaults were chosen.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def train(name: str, overrides: dict, epochs: int, wells: int, data: str = "data/sim") -> dict:
    import torch

    from drillpinn import tracking
    from drillpinn.config import load_params
    from drillpinn.training.fit import FitBudget, fit

    torch.set_num_threads(1)
    out = ROOT / "experiments" / "runs" / name
    out.mkdir(parents=True, exist_ok=True)
    params = load_params(ROOT / "params.yaml")
    base = params.train.model_dump()
    for key, value in overrides.items():  # a nested section takes a partial override
        base[key] = {**base[key], **value} if isinstance(value, dict) else value
    cfg = type(params.train).model_validate(base)
    uri = f"sqlite:///{out / 'mlflow.db'}"
    tracking.configure(uri, out)
    t0 = time.time()
    with tracking.tracked_run(f"reduced/{name}"):
        res = fit(
            cfg,
            params.simulate,
            ROOT / data,
            ROOT / "data/split",
            out / "models",
            uri,
            resume=False,
            progress=False,
            budget=FitBudget(max_epochs=epochs, max_wells=wells),
            estimators=("dual_pinn",),
        )
    result = {k: v for k, v in res["dual_pinn"].metrics.items() if "loss" not in k}
    result["minutes"] = (time.time() - t0) / 60
    (out / "result.json").write_text(json.dumps(result, indent=1))
    return result


def lift(n: int) -> dict:
    from drillpinn.data.dataset import read_dataset
    from drillpinn.sim.params import StringParams

    ds = read_dataset(ROOT / "data/sim")
    surface = np.asarray(ds.surface[:n])
    omega, tau = np.asarray(ds.omega[:n]), np.asarray(ds.tau[:n])
    dt = float(ds.t_surface[1] - ds.t_surface[0])
    stride = round(float(ds.t_label[1] - ds.t_label[0]) / dt)
    w, tm = surface[..., 0], surface[..., 1]
    inertia = StringParams().top_drive.inertia
    zero = np.zeros((n, 1))
    slopes = {
        "central": np.gradient(w, dt, axis=1),
        "backward": np.concatenate([zero, np.diff(w, axis=1) / dt], axis=1),
        "forward": np.concatenate([np.diff(w, axis=1) / dt, zero], axis=1),
    }

    def rel(a, b):
        return float(np.linalg.norm(a - b) / np.linalg.norm(b))

    out = {
        f"tau_top_{k}": rel((tm - inertia * d)[:, ::stride], tau[:, :, 0])
        for k, d in slopes.items()
    }
    out["tau_top_motor_only"] = rel(tm[:, ::stride], tau[:, :, 0])
    out["omega_top"] = rel(w[:, ::stride], omega[:, :, 0])
    return out


def profile(ckpt: str, n: int, which: str = "val") -> dict:
    import torch

    from drillpinn.data.dataset import read_dataset
    from drillpinn.data.split import read_split
    from drillpinn.estimator import Estimator

    torch.set_num_threads(1)
    est = Estimator.from_lightning_checkpoint(ckpt)
    ds = read_dataset(ROOT / "data/sim")
    split, _ = read_split(ROOT / "data/split")
    ids = getattr(split, which)[:n]
    length = ds.manifest["length_m"].to_numpy()[ids]
    f = est.field(np.asarray(ds.surface[ids]), length, wells=ds.wells(ids))  # own surveys
    out = {}
    for name, pred in (("omega", f.omega), ("tau", f.tau)):
        true = np.asarray(getattr(ds, name)[ids])
        rms = np.sqrt((true**2).mean())
        out[f"{name}_rel_l2"] = float(np.linalg.norm(pred - true) / np.linalg.norm(true))
        out[f"{name}_by_depth"] = (
            (np.sqrt(((pred - true) ** 2).mean(axis=(0, 1))) / rms)[::10].round(3).tolist()
        )
        out[f"{name}_by_time"] = (
            (np.sqrt(((pred - true) ** 2).mean(axis=(0, 2))) / rms)[::50].round(3).tolist()
        )
        if name == "omega":
            per = np.linalg.norm((pred - true).reshape(n, -1), axis=1) / np.linalg.norm(
                true.reshape(n, -1), axis=1
            )
            stuck = ds.manifest["bit_stuck_fraction"].to_numpy()[ids]
            out["omega_error_vs_stuck_corr"] = float(np.corrcoef(per, stuck)[0, 1])
            out["omega_error_vs_length_corr"] = float(np.corrcoef(per, length)[0, 1])
            # per-well ω error by quarter of the wells ranked by the bit's stuck fraction
            # (ranks, not quantile edges: a quarter of the wells or more never stick)
            quarters = np.array_split(np.argsort(stuck, kind="stable"), 4)
            out["omega_error_by_stuck_quarter"] = [round(float(per[q].mean()), 4) for q in quarters]
            out["stuck_fraction_by_quarter"] = [round(float(stuck[q].mean()), 3) for q in quarters]
            # where the error sits: the share of the squared ω error at points whose true speed
            # is below 0.1 rad/s (≈ 1 rpm: the string stands there), and how much of it a
            # per-well time shift of the prediction (up to ±2 s) would remove: an error of
            # timing (slip events drawn early or late) rather than of shape
            sq = (pred - true) ** 2
            still = np.abs(true) < 0.1
            out["omega_still_point_share"] = round(float(still.mean()), 4)
            out["omega_error_share_at_still_points"] = round(float(sq[still].sum() / sq.sum()), 4)
            dt = float(ds.t_label[1] - ds.t_label[0])
            best = np.full(n, np.inf)
            for shift in range(-round(2.0 / dt), round(2.0 / dt) + 1):
                a = pred[:, max(0, shift) : pred.shape[1] + min(0, shift)]
                b = true[:, max(0, -shift) : true.shape[1] + min(0, -shift)]
                err = np.linalg.norm((a - b).reshape(n, -1), axis=1)
                best = np.minimum(best, err / np.linalg.norm(b.reshape(n, -1), axis=1))
            out["omega_per_well_mean"] = round(float(per.mean()), 4)
            out["omega_per_well_mean_best_shift_2s"] = round(float(best.mean()), 4)
    return out


def paper_data(directory: str, overrides: dict | None = None) -> dict:
    from drillpinn.config import load_params
    from drillpinn.data.dataset import generate, write_dataset
    from drillpinn.files import atomic_dir

    params = load_params(ROOT / "params.yaml")
    base = params.simulate.model_dump()
    for key, value in (overrides or {"scenario": "paper"}).items():
        base[key] = {**base[key], **value} if isinstance(value, dict) else value
    cfg = type(params.simulate).model_validate(base)
    out = ROOT / directory
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_dir(out) as tmp:
        write_dataset(generate(cfg), tmp)
    return {"written": str(out), "n_wells": cfg.n_wells}


def _inputs(ckpt: str, data: str, n: int, noise: float):
    """(estimator, dataset, ids, surface, length, mu_true) of `score`'s wells: the first `n`
    validation wells of DATA, with seeded white noise of `noise` × each channel's training std
    (as the noise suites add it). CKPT@adaptive (or @central) reads the measured boundary that
    way at inference, whatever the checkpoint was trained with."""
    import torch

    from drillpinn.data.dataset import read_dataset
    from drillpinn.data.split import read_split
    from drillpinn.estimator import Estimator

    torch.set_num_threads(1)
    ckpt, _, smoothing = ckpt.partition("@")
    if ckpt.endswith(".estimator"):  # an exported estimator (e.g. an earlier shipped one)
        est = Estimator.load(ckpt)
    else:
        est = Estimator.from_lightning_checkpoint(ckpt)
    if smoothing:
        from dataclasses import replace

        from drillpinn.models.local import SurfaceLift

        for module in est.network.modules():
            if isinstance(getattr(module, "lift", None), SurfaceLift):
                module.lift = replace(module.lift, smoothing=smoothing)
    ds = read_dataset(ROOT / data)
    split, _ = read_split(ROOT / "data/split")
    # data/sim: the split's first n validation wells; another dataset (data/test): its first n
    ids = split.val[:n] if Path(data).name == "sim" else list(range(min(n, ds.n_wells)))
    surface, length = np.asarray(ds.surface[ids]), ds.manifest["length_m"].to_numpy()[ids]
    if noise:
        train = ds if Path(data).name == "sim" else read_dataset(ROOT / "data/sim")
        std = np.asarray(train.surface[split.train], dtype=np.float64).reshape(-1, 2).std(axis=0)
        rng = np.random.default_rng(0)
        surface = (surface + noise * std * rng.standard_normal(surface.shape)).astype(np.float32)
    return est, ds, ids, surface, length, ds.manifest[["mu_k", "mu_s"]].to_numpy()[ids]


def _predict(ckpt: str, data: str, n: int, noise: float):
    """(dataset, ids, (well, 2) relative μ errors, field) of `ckpt` on `_inputs`' wells, each
    well read on its own survey (the geometry inputs read it)."""
    est, ds, ids, surface, length, mu_true = _inputs(ckpt, data, n, noise)
    wells = ds.wells(ids)
    rel = np.abs(est.mu(surface, length, wells) - mu_true) / mu_true
    return ds, ids, rel, est.field(surface, length, wells=wells)


def score(ckpt: str, data: str, n: int, noise: float = 0.0) -> dict:
    from drillpinn.evaluation.uncertainty import bootstrap_mean

    ds, ids, rel, f = _predict(ckpt, data, n, noise)
    out: dict = {"n_wells": len(ids)}
    for c, key in enumerate(("mu_k_rel_err", "mu_s_rel_err")):  # [mean, 95 % low, high]
        iv = bootstrap_mean(rel[:, c], n_boot=2000, seed=0)
        out[key] = [round(iv.estimate, 5), round(iv.low, 5), round(iv.high, 5)]
    for name, pred in (("omega", f.omega), ("tau", f.tau)):
        true = np.asarray(getattr(ds, name)[ids])
        out[f"{name}_rel_l2"] = float(np.linalg.norm(pred - true) / np.linalg.norm(true))
    return out


def _per_well(ckpt: str, data: str, n: int, noise: float) -> dict[str, np.ndarray]:
    """Per-well μ relative errors and ω, τ relative L2 of a checkpoint (`score`'s wells)."""
    from drillpinn.metrics import score as score_metrics

    ds, ids, rel, f = _predict(ckpt, data, n, noise)
    out = {"mu_k_rel_err": rel[:, 0], "mu_s_rel_err": rel[:, 1]}
    for name, pred in (("omega", f.omega), ("tau", f.tau)):
        true = np.asarray(getattr(ds, name)[ids], dtype=np.float64)
        err = np.linalg.norm((pred - true).reshape(len(ids), -1), axis=1)
        out[f"{name}_rel_l2_per_well"] = err / np.linalg.norm(true.reshape(len(ids), -1), axis=1)
    # the sweep's objective per well: metrics.score of each well's errors
    out["score_per_well"] = score_metrics(
        {
            "mu_k_rel_err": out["mu_k_rel_err"],
            "mu_s_rel_err": out["mu_s_rel_err"],
            "omega_rel_l2": out["omega_rel_l2_per_well"],
            "tau_rel_l2": out["tau_rel_l2_per_well"],
        },
        prefix="",
    )
    return out


def compare(a: str, b: str, data: str, n: int, noise: float = 0.0) -> dict:
    pa, pb = _per_well(a, data, n, noise), _per_well(b, data, n, noise)
    return {"n_wells": len(pa["mu_k_rel_err"]), "noise": noise, **paired(pa, pb)}


def paired(pa: dict[str, np.ndarray], pb: dict[str, np.ndarray]) -> dict:
    """Per key of two sides' per-well errors on the same wells: each side's mean and the mean
    of a − b with its 95 % paired bootstrap interval (2000 resamples, seed 0)."""
    from drillpinn.evaluation.uncertainty import paired_difference

    out: dict = {}
    for key in pa:
        d = paired_difference(pa[key], pb[key], n_boot=2000, seed=0)
        out[key] = {
            "a": round(float(pa[key].mean()), 5),
            "b": round(float(pb[key].mean()), 5),
            "a_minus_b": [round(d.estimate, 5), round(d.low, 5), round(d.high, 5)],
        }
    return out


def main(argv: list[str]) -> None:
    what, rest = argv[0], argv[1:]
    if what == "train":
        overrides = json.loads(rest[1]) if len(rest) > 1 else {}
        epochs = int(rest[2]) if len(rest) > 2 else 15
        wells = int(rest[3]) if len(rest) > 3 else 400
        result = train(rest[0], overrides, epochs, wells, rest[4] if len(rest) > 4 else "data/sim")
    elif what == "paper_data":
        result = paper_data(rest[0] if rest else "experiments/runs/paper_data")
    elif what == "variant_data":
        result = paper_data(rest[0], json.loads(rest[1]))
    elif what == "score":
        noise = float(rest[3]) if len(rest) > 3 else 0.0
        result = score(rest[0], rest[1], int(rest[2]) if len(rest) > 2 else 100, noise)
    elif what == "compare":
        noise = float(rest[4]) if len(rest) > 4 else 0.0
        n = int(rest[3]) if len(rest) > 3 else 100
        result = compare(rest[0], rest[1], rest[2], n, noise)
    elif what == "lift":
        result = lift(int(rest[0]) if rest else 100)
    elif what == "profile":
        n = int(rest[1]) if len(rest) > 1 else 40
        result = profile(rest[0], n, rest[2] if len(rest) > 2 else "val")
    else:
        raise SystemExit(
            f"unknown experiment {what!r}; allowed: train, lift, profile, paper_data, "
            "variant_data, score, compare"
        )
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main(sys.argv[1:])
