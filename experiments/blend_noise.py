"""Would the state blend's weights need to depend on the noise? (validation wells only)

    python experiments/blend_noise.py [CKPT] [N_WELLS]

The exported blend (`drillpinn.state_blend`) is fitted on clean validation windows. On the
noise suites its ω is worse than the state network's alone (docs/state_blend.md). On the first
N_WELLS (200) validation wells of data/sim with seeded white noise of 0, 2 % and 10 % of each
channel's training std (as the noise suites add it; `reduced_protocol._inputs`), this fits the
exported form's weights at each noise level and scores every fit at every level (pooled
relative L2), against the network alone. If the clean weights are near the best at each level,
one table of weights is enough; if not, weights per noise band (picked by the noise the
adaptive filter measures) would be the next step. Writes experiments/results/blend_noise.json.
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))
LEVELS = (0.0, 0.02, 0.1)


def _level(ckpt: str, n: int, noise: float):
    from reduced_protocol import _inputs

    from drillpinn.state_blend import StateBlend, estimator_march

    est, ds, ids, surface, length, _ = _inputs(ckpt, "data/sim", n, noise)
    est = replace(est, blend=None)
    wells = ds.wells(ids)
    x_hat = np.linspace(0.0, 1.0, ds.omega.shape[2])
    net = est.field(surface, length, None, x_hat, wells)
    t_hat = est.label_times().numpy().astype(np.float64)
    string = StateBlend((0.0, 0.0), (0.0, 0.0), "reference", 1000)
    march = estimator_march(est, string, surface, length, wells, net.mu[:, 0], t_hat, x_hat)
    true = [np.asarray(getattr(ds, k)[ids], dtype=np.float64) for k in ("omega", "tau")]
    return true, (net.omega, net.tau), march, np.tile(x_hat, (len(ids), 1))


def run(ckpt: str, n: int) -> dict:
    from drillpinn.state_blend import CHANNELS, NormalEquations, basis

    data = {lv: _level(ckpt, n, lv) for lv in LEVELS}
    fits = {}
    for lv, (true, net, march, x_hat) in data.items():
        fits[lv] = {}
        for c, ch in enumerate(CHANNELS):
            sums = NormalEquations(ch)
            sums.add(true[c], net[c], march[c], x_hat)
            fits[lv][ch] = sums.solve()
    out: dict = {"checkpoint": ckpt, "n_wells": n, "fits": {str(k): v for k, v in fits.items()}}
    for lv, (true, net, march, x_hat) in data.items():
        row: dict = {}
        for c, ch in enumerate(CHANNELS):
            ref = np.linalg.norm(true[c])
            row[f"{ch}_network"] = round(float(np.linalg.norm(net[c] - true[c]) / ref), 5)
            f0, f1 = basis(ch, x_hat[:, None, :])
            for fit_lv, coef in fits.items():
                w = coef[ch][0] * f0 + coef[ch][1] * f1
                err = np.linalg.norm(net[c] + w * (march[c] - net[c]) - true[c]) / ref
                row[f"{ch}_weights_fitted_at_{fit_lv}"] = round(float(err), 5)
        out[f"scored_at_{lv}"] = row
    return out


def main(argv: list[str]) -> None:
    ckpt = argv[0] if argv else "models/dual_pinn.ckpt"
    n = int(argv[1]) if len(argv) > 1 else 200
    out = run(ckpt, n)
    print(json.dumps(out, indent=1))
    (ROOT / "experiments/results/blend_noise.json").write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
