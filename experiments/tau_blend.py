"""Would averaging the dual PINN's field with the sideways march's lower the field error?
(issue 13; an inference-only question, chosen on validation wells only).

    python experiments/tau_blend.py [ESTIMATOR] [DATA] [N_WELLS] [NAME]

The dual PINN's state network and the sideways march (`physics/sideways.py`, the steady torque
profile with the dual PINN's own μk) read the same surface record in two different ways: one
learned, one the wave equation's d'Alembert solution. Where their errors are not the same
errors, a weighted mean of the two is better than either (the ensemble argument). On the first
N_WELLS (200) wells of DATA (data/sim: its validation wells; another directory: its first
wells), this scores

    f_w = (1 − w) · f_net + w · f_sideways,   w = 0, 0.05, …, 1,

separately for ω and τ, pooled relative L2 over the label grid (metrics.json's figure) and the
mean over wells of each well's, and for τ also a weight linear in depth,
w(x̂) = w₀ + (w₁ − w₀)·x̂; then the least-squares weights of that linear form, one weight per
depth (the ceiling), and the form the export fits (`state_blend.basis`: τ's weight vanishes
at the bit), each also on the windows from rest and mid-operation. Both fields equal the
measured boundary at the surface, so any blend keeps that boundary; the sideways torque does
not vanish at the bit, so a blend with w(1) > 0 gives up τ(t, L) = 0 by w(1) times the
march's bit torque (its size is printed; the exported form keeps it).

Writes experiments/results/tau_blend_NAME.json.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))

WEIGHTS = np.round(np.arange(0.0, 1.0001, 0.05), 2)


def fields(estimator: str, data: str, n: int):
    """(true ω, true τ, net ω, net τ, sideways ω, sideways τ, x̂, from-rest mask) on the wells."""
    from reduced_protocol import _inputs

    from drillpinn.config import load_params
    from drillpinn.evaluation.predict import predict_sideways

    est, ds, ids, surface, length, _ = _inputs(estimator, data, n, 0.0)
    wells = ds.wells(ids)
    mu = est.mu(surface, length, wells)
    net = est.field(surface, length, wells=wells)
    params = load_params(ROOT / "params.yaml")
    sw = predict_sideways(params.simulate, ds, ids, mu, float(est.norm.surface_std[0]), repeats=1)
    x_hat = np.asarray(ds.x_label[ids], dtype=np.float64) / length[:, None]
    man = ds.manifest.iloc[ids]
    from_rest = (
        (man["window_start_s"].to_numpy() == 0)
        if "window_start_s" in man
        else np.ones(len(ids), bool)
    )
    true = [np.asarray(getattr(ds, k)[ids], dtype=np.float64) for k in ("omega", "tau")]
    return (
        *true,
        net.omega.astype(np.float64),
        net.tau.astype(np.float64),
        sw.omega.astype(np.float64),
        sw.tau.astype(np.float64),
        x_hat,
        from_rest,
    )


def errors(pred: np.ndarray, true: np.ndarray) -> tuple[float, float]:
    """(pooled relative L2, mean over wells of each well's relative L2)."""
    n = len(true)
    d = (pred - true).reshape(n, -1)
    t = true.reshape(n, -1)
    pooled = float(np.linalg.norm(d) / np.linalg.norm(t))
    per_well = float(np.mean(np.linalg.norm(d, axis=1) / np.linalg.norm(t, axis=1)))
    return pooled, per_well


def least_squares_weights(
    true: np.ndarray, a: np.ndarray, b: np.ndarray, x_hat: np.ndarray
) -> np.ndarray:
    """(w₀, w₁) in [0, 1] minimising Σ (a + w(x̂)(b − a) − true)², w(x̂) = w₀(1 − x̂) + w₁x̂."""
    xh = x_hat[:, None, :]
    d, r = b - a, true - a
    basis = np.stack([(d * (1 - xh)).ravel(), (d * xh).ravel()], axis=1)
    w, *_ = np.linalg.lstsq(basis, r.ravel(), rcond=None)
    return np.clip(w, 0.0, 1.0)


def run(estimator: str, data: str, n: int) -> dict:
    w_true, t_true, w_net, t_net, w_sw, t_sw, x_hat, from_rest = fields(estimator, data, n)
    out: dict = {"estimator": estimator, "data": data, "n_wells": len(w_true)}
    out["n_from_rest"] = int(from_rest.sum())
    for name, true, a, b in (("omega", w_true, w_net, w_sw), ("tau", t_true, t_net, t_sw)):
        rows = {}
        for w in WEIGHTS:
            rows[f"{w:.2f}"] = [round(v, 5) for v in errors((1 - w) * a + w * b, true)]
        best = min(rows, key=lambda k: rows[k][0])
        out[name] = {"by_weight": rows, "best_pooled": best}
    # τ with a weight linear in depth
    grid = {}
    xh = x_hat[:, None, :]
    for w0 in WEIGHTS[::2]:
        for w1 in WEIGHTS[::2]:
            wx = w0 + (w1 - w0) * xh
            grid[f"{w0:.1f},{w1:.1f}"] = round(errors((1 - wx) * t_net + wx * t_sw, t_true)[0], 5)
    best = min(grid, key=grid.get)
    out["tau_linear_in_depth"] = {"best": best, "pooled": grid[best], "w0_w1_0_0": grid["0.0,0.0"]}
    # least squares: w(x̂) = w₀(1 − x̂) + w₁x̂ per channel (pooled squared error), and the
    # per-depth optimum (one weight per label depth: the most any depth-only weight can give)
    for name, true, a, b in (("omega", w_true, w_net, w_sw), ("tau", t_true, t_net, t_sw)):
        w01 = least_squares_weights(true, a, b, x_hat)
        wx = w01[0] + (w01[1] - w01[0]) * xh
        d, r_ = b - a, true - a
        per_depth = np.clip((d * r_).sum(axis=(0, 1)) / (d * d).sum(axis=(0, 1)), 0.0, 1.0)
        out[f"{name}_least_squares"] = {
            "w0_w1": [round(float(v), 4) for v in w01],
            "errors": [round(v, 5) for v in errors(a + wx * d, true)],
            "per_depth_errors": [round(v, 5) for v in errors(a + per_depth * d, true)],
            "per_depth_w_every_10th": [round(float(v), 3) for v in per_depth[::10]],
        }
        # the same weights on the windows from rest and mid-operation, and each part's own fit
        for label, m in (("from_rest", from_rest), ("mid_operation", ~from_rest)):
            if m.sum() < 5:
                continue
            own = least_squares_weights(true[m], a[m], b[m], x_hat[m])
            wo = own[0] + (own[1] - own[0]) * x_hat[m][:, None, :]
            out[f"{name}_least_squares"][label] = {
                "net": round(errors(a[m], true[m])[0], 5),
                "all_wells_weights": round(errors(a[m] + wx[m] * d[m], true[m])[0], 5),
                "own_w0_w1": [round(float(v), 4) for v in own],
                "own_weights": round(errors(a[m] + wo * d[m], true[m])[0], 5),
            }
    # the exported form (state_blend.basis: τ's weight vanishes at the bit, so τ(t, L) = 0
    # stays exact), fitted as the export fits it
    from drillpinn.state_blend import NormalEquations, basis

    for name, true, a, b in (("omega", w_true, w_net, w_sw), ("tau", t_true, t_net, t_sw)):
        sums = NormalEquations(name)
        sums.add(true, a, b, x_hat)
        c = sums.solve()
        f0, f1 = basis(name, xh)
        blended = a + (c[0] * f0 + c[1] * f1) * (b - a)
        out[f"{name}_exported_form"] = {
            "c0_c1": [round(v, 4) for v in c],
            "errors": [round(v, 5) for v in errors(blended, true)],
            "bit_rms_over_field_rms": round(
                float(np.sqrt((blended[..., -1] ** 2).mean() / (true**2).mean())), 5
            ),
            **{
                label: round(errors(blended[m], true[m])[0], 5)
                for label, m in (("from_rest", from_rest), ("mid_operation", ~from_rest))
                if m.sum() >= 5
            },
        }
    # the march's torque at the bit, relative to the field's RMS (what w(1) > 0 gives up)
    out["sideways_bit_tau_rel_rms"] = round(
        float(np.sqrt((t_sw[:, :, -1] ** 2).mean()) / np.sqrt((t_true**2).mean())), 5
    )
    # the errors' correlation per well (an ensemble gains most where it is low)
    e_net = np.linalg.norm((t_net - t_true).reshape(len(t_true), -1), axis=1)
    e_sw = np.linalg.norm((t_sw - t_true).reshape(len(t_true), -1), axis=1)
    r = np.corrcoef((t_net - t_true).ravel(), (t_sw - t_true).ravel())[0, 1]
    out["tau_error_correlation_pointwise"] = round(float(r), 4)
    out["tau_error_norm_correlation_per_well"] = round(float(np.corrcoef(e_net, e_sw)[0, 1]), 4)
    for label, mask in (("from_rest", from_rest), ("mid_operation", ~from_rest)):
        if mask.sum() >= 5:
            part = (t_net[mask], t_sw[mask], t_true[mask])
            out[f"tau_{label}"] = {
                f"{w:.2f}": round(errors((1 - w) * part[0] + w * part[1], part[2])[0], 5)
                for w in WEIGHTS[::2]
            }
    return out


def main(argv: list[str]) -> None:
    estimator = argv[0] if argv else "models/dual_pinn.estimator"
    data = argv[1] if len(argv) > 1 else "data/sim"
    n = int(argv[2]) if len(argv) > 2 else 200
    name = argv[3] if len(argv) > 3 else Path(data).name
    out = run(estimator, data, n)
    print(json.dumps(out, indent=1))
    path = ROOT / f"experiments/results/tau_blend_{name}.json"
    path.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
