"""Reduced protocol for issue 15/16: does training on drawn surveys with the physics inputs
(`simulate.survey.mode: drawn`, `train.physics_inputs`) carry μ to unseen well shapes?

A project directory PROJECT holds a drawn-survey dataset, its split and suites (its own
params.yaml; `stages/simulate.py`, `split.py`, `simulate_suites.py` run there). Then

    python experiments/geometry_protocol.py train PROJECT NAME OVERRIDES [EPOCHS] [WELLS]
    python experiments/geometry_protocol.py compare PROJECT CKPT_A CKPT_B WHERE [N]

`train` fits the dual PINN on the first WELLS training wells for EPOCHS (default 15, 400) with
the train-section OVERRIDES (JSON) into PROJECT/runs/NAME/; `compare` scores two checkpoints
on the same wells, paired per well: WHERE is `val` (the split's first N validation wells) or
a suite name (data/suites/<suite>/, all its wells). Each well is read with its own survey.
Prints JSON: per-checkpoint mean μk, μs relative error, ω and τ relative L2 per well, and the
paired difference a − b with its 95 % bootstrap interval.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np


def train(project: str, name: str, overrides: dict, epochs: int, wells: int) -> dict:
    import torch

    from drillpinn import tracking
    from drillpinn.config import load_params
    from drillpinn.training.fit import FitBudget, fit

    torch.set_num_threads(1)
    root = Path(project)
    out = root / "runs" / name
    out.mkdir(parents=True, exist_ok=True)
    params = load_params(root / "params.yaml")
    cfg = type(params.train).model_validate({**params.train.model_dump(), **overrides})
    uri = f"sqlite:///{out / 'mlflow.db'}"
    tracking.configure(uri, out)
    t0 = time.time()
    with tracking.tracked_run(f"geometry/{name}"):
        res = fit(
            cfg,
            params.simulate,
            root / "data/sim",
            root / "data/split",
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


def _per_well(ckpt: str, project: str, where: str, n: int) -> dict[str, np.ndarray]:
    import torch

    from drillpinn.data.dataset import read_dataset
    from drillpinn.data.split import read_split
    from drillpinn.estimator import Estimator

    torch.set_num_threads(1)
    root = Path(project)
    est = Estimator.from_lightning_checkpoint(ckpt)
    if where == "val":
        ds = read_dataset(root / "data/sim")
        ids = list(read_split(root / "data/split")[0].val[:n])
    else:
        ds = read_dataset(root / "data/suites" / where)
        ids = list(range(min(n, ds.n_wells)))
    surface, length = np.asarray(ds.surface[ids]), ds.manifest["length_m"].to_numpy()[ids]
    wells = ds.wells(ids)
    mu_true = ds.manifest[["mu_k", "mu_s"]].to_numpy()[ids]
    parts = [
        est.field(
            surface[i : i + 16], length[i : i + 16], None, ds.omega.shape[2], wells[i : i + 16]
        )
        for i in range(0, len(ids), 16)
    ]
    mu = np.concatenate([p.mu for p in parts])
    rel = np.abs(mu - mu_true) / mu_true
    out = {"mu_k_rel_err": rel[:, 0], "mu_s_rel_err": rel[:, 1]}
    for name in ("omega", "tau"):
        pred = np.concatenate([getattr(p, name) for p in parts]).reshape(len(ids), -1)
        true = np.asarray(getattr(ds, name)[ids], dtype=np.float64).reshape(len(ids), -1)
        out[f"{name}_rel_l2"] = np.linalg.norm(pred - true, axis=1) / np.linalg.norm(true, axis=1)
    return out


def compare(project: str, a: str, b: str, where: str, n: int) -> dict:
    from reduced_protocol import paired  # this folder is on sys.path when run as a script

    pa, pb = _per_well(a, project, where, n), _per_well(b, project, where, n)
    return {"where": where, "n_wells": len(pa["mu_k_rel_err"]), **paired(pa, pb)}


def main(argv: list[str]) -> None:
    what, rest = argv[0], argv[1:]
    if what == "train":
        epochs = int(rest[3]) if len(rest) > 3 else 15
        wells = int(rest[4]) if len(rest) > 4 else 400
        result = train(rest[0], rest[1], json.loads(rest[2]), epochs, wells)
    elif what == "compare":
        n = int(rest[4]) if len(rest) > 4 else 200
        result = compare(rest[0], rest[1], rest[2], rest[3], n)
    else:
        raise SystemExit(f"unknown experiment {what!r}; allowed: train, compare")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main(sys.argv[1:])
