"""Optimiser steps per second of the default models on this CPU, and the projected training time.

Uses the default `train` section of params.yaml and synthetic batches of the default dataset's
shapes (a forward + backward + AdamW step is the same work on synthetic numbers). Prints steps/s
for the dual PINN (with its physics loss) and the CNN, and the projected wall time of the
default run: epochs × ceil(n_train / batch) steps of each.

    python benchmarks/train.py [--steps 20] [--threads N]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
import torch

from drillpinn.config import load_params
from drillpinn.models.cnn import CNNBaseline
from drillpinn.models.configs import model_configs
from drillpinn.models.dual import DualPINN
from drillpinn.normaliser import Normaliser
from drillpinn.physics.profile import StringProfile
from drillpinn.sim.well import resolve_well
from drillpinn.training.fit import surface_lift
from drillpinn.training.module import CNNModule, DualPINNModule

ROOT = Path(__file__).resolve().parents[1]


def synthetic_batch(batch: int, seq_len: int, n_t: int, n_x: int, g: torch.Generator) -> dict:
    return {
        "well": torch.arange(batch),
        "surface": torch.randn(batch, seq_len, 2, generator=g),
        "scalars": torch.randn(batch, 1, generator=g),
        "mu": torch.randn(batch, 2, generator=g),
        "state": torch.randn(batch, n_t, n_x, 2, generator=g),
        "tau_m": 2e4 + 5e3 * torch.randn(batch, seq_len, generator=g),
        "length": torch.full((batch,), 3000.0),
    }


def time_steps(module, batch: dict, steps: int) -> float:
    """Seconds per optimiser step (after 2 warm-up steps)."""
    opt = module.configure_optimizers()
    module.train()
    for i in range(steps + 2):
        if i == 2:
            t0 = time.perf_counter()
        opt.zero_grad()
        loss = module._shared_step(batch, "train")
        loss.backward()
        opt.step()
    return (time.perf_counter() - t0) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--threads", type=int, default=None)
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    params = load_params(ROOT / "params.yaml")
    # a step costs the same under any schedule; a cosine schedule needs a Trainer's step count
    sim, cfg = params.simulate, params.train.model_copy(update={"lr_schedule": "constant"})
    seq_len = params.seq_len
    n_t = round(sim.duration / sim.label_dt) + 1
    n_x = sim.label_depths
    n_train = round(sim.n_wells * (1 - params.split.val_fraction))
    b = cfg.batch_size
    norm = Normaliser((6.3, 2e4), (1.0, 5e3), 3250.0, 430.0, (0.25, 0.5), (0.12, 0.17), 4.0, 2e4)
    g = torch.Generator().manual_seed(0)
    batch = synthetic_batch(b, seq_len, n_t, n_x, g)
    t_label = (np.arange(n_t) * sim.label_dt).tolist()

    # Silence Lightning's "no trainer attached" logging: these modules run outside a Trainer.
    DualPINNModule.log_dict = CNNModule.log_dict = lambda *a, **k: None
    CNNModule.log = lambda *a, **k: None
    dual_cfg, cnn_cfg = model_configs(
        cfg, seq_len, surface_lift(norm, sim.string_params(), sim.duration, cfg.boundary_smoothing)
    )
    dual = DualPINNModule(DualPINN(dual_cfg), cfg, norm, seq_len, sim.duration, t_label)
    lengths = np.linspace(sim.length_min, sim.length_max, b)
    dual.attach_physics(
        StringProfile.from_params(sim.string_params(), lengths, resolve_well(sim.well))
    )
    cnn = CNNModule(CNNBaseline(cnn_cfg), cfg, norm, seq_len)
    t_dual = time_steps(dual, batch, args.steps)
    t_cnn = time_steps(cnn, batch, args.steps)
    steps_epoch = math.ceil(n_train / b)
    total = cfg.epochs * steps_epoch * (t_dual + t_cnn)
    n_par = sum(p.numel() for p in dual.parameters())
    print(
        f"threads: {torch.get_num_threads()}, batch {b}, seq_len {seq_len}, "
        f"label grid {n_t}x{n_x}, {cfg.n_data_points} data + "
        f"{cfg.n_collocation} collocation points per well"
    )
    print(f"dual PINN: {n_par} parameters, {t_dual * 1e3:.1f} ms/step = {1 / t_dual:.2f} steps/s")
    print(
        f"CNN:       {sum(p.numel() for p in cnn.parameters())} parameters, "
        f"{t_cnn * 1e3:.1f} ms/step = {1 / t_cnn:.2f} steps/s"
    )
    print(
        f"projected default training ({cfg.epochs} epochs x {steps_epoch} steps, both "
        f"estimators, validation excluded): {total / 60:.1f} min"
    )


if __name__ == "__main__":
    main()
