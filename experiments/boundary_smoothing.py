"""The measured boundary's smoothing (models/boundary.py), chosen on validation wells.

For the first 100 validation wells of data/sim (the split's), with white noise of 0–10 % of each
channel's training std added to the surface signals (seeded), the relative L2 error of the
surface torque the lift imposes, τ_m − J_TD·dω_TD/dt, against the simulated τ(t, 0) on the
label grid, and of the surface speed, for the central difference and Savitzky–Golay filters of
order 2 and 3; then the adaptive rule (each well's filter picked by its measured noise).

    python experiments/boundary_smoothing.py [N_WELLS]

Prints one JSON line per filter and writes experiments/results/boundary_smoothing.json.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import torch

from drillpinn.data.dataset import read_dataset
from drillpinn.data.split import read_split
from drillpinn.models.boundary import boundary_signals, noise_level, savgol
from drillpinn.sim.params import StringParams

ROOT = Path(__file__).resolve().parents[1]
LEVELS = (0.0, 0.005, 0.01, 0.02, 0.05, 0.1)


def main(n: int = 100) -> list[dict]:
    torch.set_num_threads(1)
    ds = read_dataset(ROOT / "data/sim")
    split, _ = read_split(ROOT / "data/split")
    ids = np.asarray(split.val[:n])
    train = np.asarray(split.train)
    surface = np.asarray(ds.surface[ids], dtype=np.float64)
    std = np.asarray(ds.surface[train], dtype=np.float64).reshape(-1, 2).std(axis=0)
    omega0 = np.asarray(ds.omega[ids])[:, :, 0]
    tau0 = np.asarray(ds.tau[ids])[:, :, 0]
    dt = float(ds.t_surface[1] - ds.t_surface[0])
    stride = round(float(ds.t_label[1] - ds.t_label[0]) / dt)
    inertia = StringParams().top_drive.inertia
    rng = np.random.default_rng(0)
    noisy = {f: surface + rng.standard_normal(surface.shape) * std * f for f in LEVELS}

    def rel(a: torch.Tensor, b: np.ndarray) -> float:
        a = a.numpy()[:, ::stride]
        return round(100 * float(np.linalg.norm(a - b) / np.linalg.norm(b)), 2)

    filters = [("central", None, None)] + [
        ("savgol", o, w) for o in (2, 3) for w in (5, 7, 9, 11, 13, 17, 21, 25, 33, 41)
    ]
    rows = []
    for kind, order, window in [*filters, ("adaptive", None, None)]:
        name = kind if order is None else f"savgol order {order}, window {window}"
        row: dict = {"filter": name}
        for f, s in noisy.items():
            w_td, t_m = torch.from_numpy(s[..., 0]), torch.from_numpy(s[..., 1])
            if kind == "savgol":
                w, dw = savgol(w_td, order, window)
                tau, _ = savgol(t_m, order, window)
                dw = dw / dt
            else:
                w, tau, dw = boundary_signals(w_td, t_m, dt, kind, float(std[0]))
            row[f"tau_top_{f:g}"] = rel(tau - inertia * dw, tau0)
            row[f"omega_top_{f:g}"] = rel(w, omega0)
        rows.append(row)
        print(json.dumps(row), flush=True)
    level = {
        f"{f:g}": np.percentile(
            noise_level(torch.from_numpy(s[..., 0])).numpy() / std[0], [0, 50, 100]
        )
        .round(4)
        .tolist()
        for f, s in noisy.items()
    }
    print(json.dumps({"measured noise / std (min, median, max)": level}))
    out = ROOT / "experiments/results/boundary_smoothing.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"n_wells": n, "rows": rows, "noise_level": level}, indent=1))
    return rows


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100)
