"""LightningModules: the dual PINN (both transformers, trained together) and the CNN baseline.

Loss of the dual PINN (paper eq. 5 plus network 1's L2 loss, design.md decision 5–6):

    L = w_l2·L_L2 + w_data·L_D + w_pde·(r_compat² + r_momentum²) + w_bc·(r_top² + r_bit²)

each term a mean over the batch's wells and points, optionally re-weighted by ReLoBRaLo. With
`physics_to_param_net: false` neither the state data loss (through M̂ fed to network 2) nor the
physics residuals (through F_k, F_s) reach network 1, which then learns from L_L2 alone.

Every random draw of a step (label points, collocation points, look-back) comes from a generator
seeded by (seed, global_step), so a resumed run repeats the uninterrupted one exactly.

Under DDP each rank holds the rows rank, rank + world, … of the global batch (the distributed
sampler splits the training order by stride), so a draw is made for the global batch and each
rank keeps its own rows; the validation rows of all ranks are gathered before the metrics. A
DDP run at batch_size = B / world therefore sees the batches and draws of a single-process run
at B, whenever the wells divide evenly among the ranks.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any

import lightning.pytorch as pl
import numpy as np
import torch
from torch import Tensor, nn

from drillpinn.config import RUN_ONLY, AugmentConfig, TrainConfig
from drillpinn.data.augment import Augmentation, augment_batch
from drillpinn.metrics import field_errors, mu_metrics, score
from drillpinn.models.dual import DualPINN
from drillpinn.normaliser import Normaliser
from drillpinn.physics.collocation import interpolate_signal, sample_collocation
from drillpinn.physics.profile import StringProfile
from drillpinn.physics.residuals import FieldSample, physics_loss
from drillpinn.physics.scaling import Scales
from drillpinn.training.balancing import ReLoBRaLo

TERMS = ("l2", "data", "pde", "bc")
VAL_TIME_STRIDE = 5  # validation field metrics on every 5th label time (1 s): 5x cheaper
_AUGMENT_STREAM = 1  # SeedSequence entry of the augmentation stream (see _augment_generator)


def _step_generator(seed: int, step: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed * 1_000_003 + step)


def _augment_generator(seed: int, step: int) -> torch.Generator:
    """The input augmentation's own stream for (seed, step), apart from `_step_generator`'s:
    switching augmentation on or off leaves a step's label and collocation points as they were."""
    base = _step_generator(seed, step).initial_seed()
    state = np.random.SeedSequence([base, _AUGMENT_STREAM]).generate_state(1)[0]
    return torch.Generator().manual_seed(int(state))


def label_indices(
    rows: int, n: int, n_t: int, n_x: int, depth_weight: float, g: torch.Generator
) -> Tensor:
    """Flat indices it·n_x + ix of `n` label points per row of an (n_t, n_x) label grid: time
    uniform, depth with density ∝ 1 + depth_weight·x/L (0: uniform over the grid, the draws of
    one `randint`, so a zero weight trains exactly as before the option existed)."""
    if depth_weight == 0:
        return torch.randint(0, n_t * n_x, (rows, n), generator=g)
    depth = 1.0 + depth_weight * torch.linspace(0.0, 1.0, n_x, dtype=torch.float64)
    ix = torch.multinomial(depth.expand(rows, n_x), n, replacement=True, generator=g)
    return torch.randint(0, n_t, (rows, n), generator=g) * n_x + ix


def _own_rows(draw: Tensor, rank: int, world: int) -> Tensor:
    """This rank's rows of a draw made for the global batch (the first dimension)."""
    return draw if world == 1 else draw[rank::world]


def augmentation(cfg: AugmentConfig) -> Augmentation | None:
    """The effect ranges of the `train.augment` section, or None when it is disabled."""
    if not cfg.enabled:
        return None
    values = cfg.model_dump(exclude={"enabled"})
    return Augmentation(**{**values, "rates_hz": tuple(values["rates_hz"])})


class _EstimatorModule(pl.LightningModule):
    """What both estimators share: optimiser, normaliser, μ metrics, the shared step.

    Handed its network (built by the caller from `models.configs.model_configs`) and the typed
    `train` section. The checkpoint's hyper-parameters record them as plain data (the train
    section, the normaliser, the network's config dataclass as a dict, `kind`), which is what
    `Estimator.from_lightning_checkpoint` rebuilds the network from; a checkpoint therefore
    loads with `torch.load(weights_only=True)`.

    With `train.augment` enabled the training step augments the input surface signals
    (`drillpinn.data.augment`) before the network sees them, which needs `surface_rate_hz`
    (the input grid's rate); validation batches are never augmented.
    """

    kind = ""

    def __init__(
        self,
        network: nn.Module,
        train: TrainConfig,
        norm: Normaliser,
        seq_len: int,
        record: dict[str, Any] | None = None,
        surface_rate_hz: float | None = None,
    ):
        super().__init__()
        self.model = network
        self.train_cfg = train
        self.augmentation = augmentation(train.augment)
        self.surface_rate_hz = surface_rate_hz
        self.norm = norm
        self.seq_len = seq_len
        self.save_hyperparameters(
            {
                "kind": self.kind,
                "train": train.model_dump(mode="json", exclude=set(RUN_ONLY)),
                "norm": asdict(norm),
                "seq_len": seq_len,
                "network_config": asdict(network.config),
                **(record or {}),
            }
        )
        self._val: list[dict[str, Tensor]] = []

    def ranks(self) -> tuple[int, int]:
        """(rank, world size) of this process (0, 1 outside a distributed Trainer)."""
        trainer = self._trainer
        if trainer is None:
            return 0, 1
        return trainer.global_rank, trainer.world_size

    def gathered(self, rows: dict[str, Tensor]) -> dict[str, Tensor]:
        """The validation rows of every rank in the single-process order, each well once.

        Rank r holds the sequential order's rows r, r + world, …; the distributed sampler pads
        the last ones with repeats of the first wells, dropped here by well id.
        """
        _, world = self.ranks()
        if world == 1:
            return rows
        # all_gather: (world, rows, ...); interleaving the ranks restores the sequential order
        rows = {k: self.all_gather(v).transpose(0, 1).flatten(0, 1) for k, v in rows.items()}
        _, first = np.unique(rows["well"].cpu().numpy(), return_index=True)
        keep = torch.as_tensor(np.sort(first), device=rows["well"].device)
        return {k: v[keep] for k, v in rows.items()}

    def param_groups(self) -> list[dict[str, Any]]:
        """The optimiser's parameter groups: one at `lr` (the state network's differs)."""
        return [{"params": list(self.parameters()), "lr": self.train_cfg.lr}]

    def configure_optimizers(self):
        cfg = self.train_cfg
        cls = torch.optim.AdamW if cfg.optimizer == "adamw" else torch.optim.Adam
        opt = cls(self.param_groups(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        if cfg.lr_schedule == "constant":
            return opt
        # The paper gives an *initial* learning rate; a cosine decay of every group to 1/100 of
        # its own rate over the run (per step) settles the estimates instead of leaving them at
        # a noisy last step.
        steps = max(1, int(self.trainer.estimated_stepping_batches))

        def cosine(step: int) -> float:
            return 0.01 + 0.99 * 0.5 * (1 + math.cos(math.pi * min(step, steps) / steps))

        sched = torch.optim.lr_scheduler.LambdaLR(opt, cosine)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "step"}}

    def predict_mu(self, surface: Tensor, scalars: Tensor) -> Tensor:
        """Physical (μk, μs) (batch, 2) from normalised inputs."""
        raise NotImplementedError

    def training_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor:
        return self._shared_step(self.augmented(batch), "train")

    def augmented(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """The batch with its input surface signals augmented (a new dict; the state labels,
        μ and the raw τ_m of the boundary residual are the batch's own)."""
        if self.augmentation is None:
            return batch
        if self.surface_rate_hz is None:
            raise ValueError("train.augment is enabled but the module was given no surface_rate_hz")
        g = _augment_generator(self.train_cfg.seed, self.global_step)
        rank, world = self.ranks()
        surface = batch["surface"]
        if world > 1:  # augment the global batch (each well on its own), keep this rank's rows
            full = surface.new_zeros((surface.shape[0] * world, *surface.shape[1:]))
            full[rank::world] = surface
            surface = full
        surface = augment_batch(
            surface,
            self.norm.surface_mean,
            self.norm.surface_std,
            self.surface_rate_hz,
            self.augmentation,
            g,
        )
        return {**batch, "surface": _own_rows(surface, rank, world)}

    def validation_step(self, batch: dict[str, Tensor], batch_idx: int) -> None:
        self._shared_step(batch, "val")

    def on_validation_epoch_start(self) -> None:
        self._val = []

    def on_validation_epoch_end(self) -> None:
        if not self._val:
            return
        rows = self.gathered({k: torch.cat([v[k] for v in self._val]) for k in self._val[0]})
        metrics = mu_metrics(rows["mu_true"], rows["mu_pred"], "val")
        for name in ("omega", "tau"):
            if f"{name}_rel_l2" in rows:
                metrics[f"val/{name}_rel_l2"] = float(rows[f"{name}_rel_l2"].mean())
                metrics[f"val/{name}_mae"] = float(rows[f"{name}_mae"].mean())
        # the same values on every rank (gathered rows): sync_dist only keeps Lightning quiet
        self.log_dict(metrics, prog_bar=False, sync_dist=True)
        self.log("val/score", score(metrics, "val"), prog_bar=True, sync_dist=True)

    def _shared_step(self, batch: dict[str, Tensor], split: str) -> Tensor:
        raise NotImplementedError


class DualPINNModule(_EstimatorModule):
    """Parameter transformer + state transformer with the physics-informed loss.

    Args:
        network: the `DualPINN` to train.
        train, norm, seq_len: as `_EstimatorModule`.
        duration: the window T [s]; t_label: the label times [s].
        length_range: [min, max] trained L [m]; well: the training wells' survey (name, md,
            inclination_deg). Both only describe where the model is valid; the exported
            `Estimator` carries them as its envelope.
    """

    kind = "dual_pinn"

    def __init__(
        self,
        network: DualPINN,
        train: TrainConfig,
        norm: Normaliser,
        seq_len: int,
        duration: float,
        t_label: list[float],
        length_range: list[float] | None = None,
        well: dict[str, Any] | None = None,
        surveys: str | None = None,
        shape_ranges: dict[str, list[float]] | None = None,
    ):
        surface_rate_hz = (seq_len - 1) / duration
        record = {
            "duration": duration,
            "t_label": list(t_label),
            "length_range": length_range,
            "well": well,
            "surveys": surveys,
            "shape_ranges": shape_ranges,
        }
        super().__init__(network, train, norm, seq_len, record, surface_rate_hz)
        self.duration = duration
        self.register_buffer(
            "t_label", torch.tensor(t_label, dtype=torch.float32) / duration, persistent=False
        )
        self.profile: StringProfile | None = None
        self.balancer = ReLoBRaLo(len(TERMS)) if train.balancing == "relobralo" else None

    def param_groups(self) -> list[dict[str, Any]]:
        """Network 1 at `lr`, network 2 (the state field) at `lr_state`: with
        `physics_to_param_net: false` nothing couples the two through the loss, so the state
        network's rate can be raised without touching how μ is learned (the global gradient-norm
        clip still sees both)."""
        groups = [
            {
                "name": "parameter_net",
                "params": list(self.model.parameter.parameters()),
                "lr": self.train_cfg.lr,
            },
            {
                "name": "state_net",
                "params": list(self.model.state.parameters()),
                "lr": self.train_cfg.lr_state,
            },
        ]
        assert sum(len(g["params"]) for g in groups) == len(list(self.parameters()))
        return groups

    def attach_physics(self, profile: StringProfile) -> None:
        """The physics residuals need every well's string profile (indexed by well id)."""
        self.profile = profile.to(dtype=torch.float32)

    def predict_mu(self, surface: Tensor, scalars: Tensor) -> Tensor:
        return self.norm.mu_inverse(self.model.parameter(surface, scalars))

    def _scales(self, profile: StringProfile) -> Scales:
        return Scales.for_profile(
            profile, self.duration, omega_ref=self.norm.omega_ref, tau_ref=self.norm.tau_ref
        )

    def _label_points(self, state: Tensor, n: int, g: torch.Generator) -> tuple[Tensor, Tensor]:
        """Random label points: coords (batch, n, 2) and targets (batch, n, 2)."""
        b, n_t, n_x, _ = state.shape
        rank, world = self.ranks()
        flat = label_indices(b * world, n, n_t, n_x, self.train_cfg.label_depth_weight, g)
        flat = _own_rows(flat, rank, world).to(state.device)
        it, ix = flat // n_x, flat % n_x
        coords = torch.stack([self.t_label[it], ix.to(state.dtype) / (n_x - 1)], dim=-1)
        target = state.reshape(b, n_t * n_x, 2).gather(1, flat[..., None].expand(b, n, 2))
        return coords, target

    def _losses(self, batch: dict[str, Tensor], g: torch.Generator) -> dict[str, Tensor]:
        cfg = self.train_cfg
        out = self.model(batch["surface"], batch["scalars"])
        losses = {"l2": torch.mean((out.mu_hat - batch["mu"]) ** 2)}
        coords, target = self._label_points(batch["state"], cfg.n_data_points, g)
        losses["data"] = torch.mean((out.state(coords) - target) ** 2)
        if self.profile is None or (cfg.w_pde == 0 and cfg.w_bc == 0):
            zero = losses["l2"].new_zeros(())
            losses.update(pde=zero, bc=zero)
            return losses
        profile = self.profile.select(batch["well"].cpu()).to(device=self.device)
        scales = self._scales(profile)
        mu_hat = out.mu_hat if cfg.physics_to_param_net else out.mu_hat.detach()
        rank, world = self.ranks()
        col = sample_collocation(len(batch["well"]) * world, cfg.n_collocation, g)
        col_int, col_top, col_bit = (
            _own_rows(c, rank, world).to(self.device) for c in (col.interior, col.top, col.bit)
        )
        v, d_t, d_x = out.state.with_derivatives(col_int)
        v_top, dt_top, _ = out.state.with_derivatives(col_top)
        tau_m = interpolate_signal(batch["tau_m"], col_top[..., 0])
        phys = physics_loss(
            profile,
            scales,
            self.norm.mu_inverse(mu_hat),
            FieldSample(col_int[..., 1], v, d_t, d_x),
            top=FieldSample(col_top[..., 1], v_top, dt_top),
            tau_m_top=tau_m,
            bit=FieldSample(col_bit[..., 1], out.state(col_bit)),
        )
        losses["pde"] = phys["pde_compat"] + phys["pde_momentum"]
        losses["bc"] = phys["bc_top"] + phys["bc_bit"]
        for name, value in phys.items():
            losses[f"raw_{name}"] = value
        return losses

    def _shared_step(self, batch: dict[str, Tensor], split: str) -> Tensor:
        g = _step_generator(self.train_cfg.seed, self.global_step)
        losses = self._losses(batch, g)
        cfg = self.train_cfg
        weights = torch.tensor([getattr(cfg, f"w_{t}") for t in TERMS])
        if self.balancer is not None and split == "train":
            stacked = torch.stack([losses[t].detach() for t in TERMS])
            if self.ranks()[1] > 1:  # the global batch's mean losses, the same on every rank
                stacked = self.all_gather(stacked).mean(dim=0)
            weights = weights * self.balancer.update(stacked, g)
        weighted = {t: weights[i].item() * losses[t] for i, t in enumerate(TERMS)}
        total = sum(weighted.values())
        n = len(batch["well"])
        log = {f"{split}/loss": total}
        log.update({f"{split}/loss_{k}": v for k, v in losses.items()})
        log.update({f"{split}/weighted_{k}": v for k, v in weighted.items()})
        self.log_dict(
            log,
            batch_size=n,
            on_step=split == "train",
            on_epoch=split != "train",
            sync_dist=split != "train",  # a validation epoch's mean over all ranks' wells
        )
        if split == "val":
            self._collect_val(batch)
        return total

    @torch.no_grad()
    def _collect_val(self, batch: dict[str, Tensor]) -> None:
        out = self.model(batch["surface"], batch["scalars"])
        # every VAL_TIME_STRIDE-th label time: monitoring only (the evaluate stage uses all)
        state = batch["state"][:, ::VAL_TIME_STRIDE]
        b, n_t, n_x, _ = state.shape
        x = torch.linspace(0, 1, n_x, device=state.device)
        pred = out.state.on_grid(self.t_label[::VAL_TIME_STRIDE], x)
        pred = pred.reshape(b, n_t * n_x, 2)
        pred = self.norm.state_inverse(pred.double())
        true = self.norm.state_inverse(state.reshape(b, -1, 2).double())
        row = {
            "well": batch["well"],
            "mu_true": self.norm.mu_inverse(batch["mu"].double()),
            "mu_pred": self.norm.mu_inverse(out.mu_hat.double()),
        }
        for c, name in enumerate(("omega", "tau")):
            row[f"{name}_rel_l2"], row[f"{name}_mae"] = field_errors(true[..., c], pred[..., c])
        self._val.append(row)

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        if self.balancer is not None:
            checkpoint["relobralo"] = self.balancer.state_dict()

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        if self.balancer is not None and "relobralo" in checkpoint:
            self.balancer.load_state_dict(checkpoint["relobralo"])


class CNNModule(_EstimatorModule):
    """The CNN baseline: (μk, μs) from the same inputs, L2 loss on normalised μ."""

    kind = "cnn"

    def param_groups(self) -> list[dict[str, Any]]:
        """One group at `cnn_lr`: the baseline keeps its own rate when the dual PINN's is tuned."""
        return [{"params": list(self.parameters()), "lr": self.train_cfg.cnn_lr}]

    def predict_mu(self, surface: Tensor, scalars: Tensor) -> Tensor:
        return self.norm.mu_inverse(self.model(surface, scalars))

    def _shared_step(self, batch: dict[str, Tensor], split: str) -> Tensor:
        mu_hat = self.model(batch["surface"], batch["scalars"])
        loss = torch.mean((mu_hat - batch["mu"]) ** 2)
        n = len(batch["well"])
        self.log(
            f"{split}/loss",
            loss,
            batch_size=n,
            on_step=split == "train",
            on_epoch=split != "train",
            sync_dist=split != "train",
        )
        if split == "val":
            self._val.append(
                {
                    "well": batch["well"],
                    "mu_true": self.norm.mu_inverse(batch["mu"].double()),
                    "mu_pred": self.norm.mu_inverse(mu_hat.detach().double()),
                }
            )
        return loss
