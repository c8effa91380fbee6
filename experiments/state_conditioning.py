"""How much the dual PINN's field depends on the μ its state network is conditioned on
(validation wells only; issue 13).

    python experiments/state_conditioning.py [ESTIMATOR] [N_WELLS] [CNN]

The state network (network 2) is conditioned on network 1's μ̂ (design.md decision 5). On the
first N_WELLS (200) validation wells of data/sim, each read on its own survey, the field of
ESTIMATOR (models/dual_pinn.estimator) is decoded three ways from the same tokens:

- `own`: its own μ̂ (what `estimate` and the evaluate stage give);
- `pair`: the pair's μ, the geometric mean of its μ̂ and the CNN's (CNN: models/cnn.estimator),
  which is the better μ on every set (README);
- `true`: the wells' true μ (an oracle: the most any better μ could buy the field).

Prints and writes experiments/results/state_conditioning.json: per condition the mean μ errors
and the mean over wells of each well's ω, τ relative L2, and each condition minus `own` with
its 95 % paired bootstrap interval; for `own`, the share of the squared ω and τ error in the
window's first and last 2 s. An inference-only question: if `true` does not beat `own`,
no μ estimate can improve the field through the conditioning.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))


def run(estimator: str, n: int, cnn_file: str) -> dict:
    import torch
    from reduced_protocol import _inputs

    from drillpinn.estimator import Estimator
    from drillpinn.evaluation.uncertainty import paired_difference
    from drillpinn.intervals import combine

    est, ds, ids, surface, length, mu_true = _inputs(estimator, "data/sim", n, 0.0)
    cnn = Estimator.load(ROOT / cnn_file)
    wells = ds.wells(ids)
    own = est.mu(surface, length, wells)
    pair = combine([own, cnn.mu(surface, length, wells)])
    t = est.label_times()
    x = torch.as_tensor(np.asarray(ds.x_label[ids], dtype=np.float64) / length[:, None])
    true_w = np.asarray(ds.omega[ids], dtype=np.float64)
    true_t = np.asarray(ds.tau[ids], dtype=np.float64)
    net = est.network
    per_well: dict[str, dict[str, np.ndarray]] = {}
    with torch.inference_mode():
        s, scalars = est.inputs(surface, length, wells)
        for name, mu in (("own", own), ("pair", pair), ("true", mu_true)):
            mu_hat = torch.as_tensor(est.norm.mu(mu), dtype=torch.float32)
            omega, tau = [], []
            for i in range(len(ids)):  # each well on its own label depths
                field = net.state.encode(s[i : i + 1], scalars[i : i + 1], mu_hat[i : i + 1])
                grid = field.on_grid(t, x[i].float()).double()
                state = est.norm.state_inverse(grid).numpy()[0]
                omega.append(state[..., 0])
                tau.append(state[..., 1])
            omega, tau = np.stack(omega), np.stack(tau)
            rel_mu = np.abs(mu - mu_true) / mu_true
            if name == "own":  # where the error sits in time: the share in the window's edges
                edge = (t.numpy() * est.duration < 2.0) | (
                    t.numpy() * est.duration > est.duration - 2.0
                )
                shares = {
                    f"{key}_sq_error_share_first_last_2s": round(
                        float(((p - q)[:, edge] ** 2).sum() / ((p - q) ** 2).sum()), 4
                    )
                    for key, p, q in (("omega", omega, true_w), ("tau", tau, true_t))
                }
            per_well[name] = {
                "mu_k_rel_err": rel_mu[:, 0],
                "mu_s_rel_err": rel_mu[:, 1],
                "omega_rel_l2": _rel(omega, true_w),
                "tau_rel_l2": _rel(tau, true_t),
            }
    out: dict = {"estimator": estimator, "cnn": cnn_file, "n_wells": len(ids)}
    for name, errs in per_well.items():
        out[name] = {k: round(float(v.mean()), 5) for k, v in errs.items()}
        if name == "own":
            out[name].update(shares)
        if name == "own":
            continue
        for key in ("omega_rel_l2", "tau_rel_l2"):
            d = paired_difference(errs[key], per_well["own"][key], n_boot=2000, seed=0)
            out[name][f"{key}_minus_own"] = [
                round(d.estimate, 5),
                round(d.low, 5),
                round(d.high, 5),
            ]
    return out


def _rel(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    n = len(pred)
    err = np.linalg.norm((pred - true).reshape(n, -1), axis=1)
    return err / np.linalg.norm(true.reshape(n, -1), axis=1)


def main(argv: list[str]) -> None:
    estimator = argv[0] if argv else "models/dual_pinn.estimator"
    n = int(argv[1]) if len(argv) > 1 else 200
    cnn = argv[2] if len(argv) > 2 else "models/cnn.estimator"
    out = run(estimator, n, cnn)
    print(json.dumps(out, indent=1))
    path = ROOT / "experiments/results/state_conditioning.json"
    path.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
