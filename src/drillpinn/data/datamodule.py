"""LightningDataModule over the simulated dataset and its recorded split.

A sample is one well: its normalised surface sequence, known scalars, normalised (μk, μs), its
full state-label grid (normalised) and the raw motor torque for the boundary residual. Which
label and collocation points a step uses is drawn in the training step from a generator seeded
by (seed, global step), and the shuffle order from (seed, epoch): a run resumed from a
checkpoint sees exactly the batches an uninterrupted run sees. Under DDP each rank takes every
world-th well of that order (the data module's own split: `fit` turns Lightning's distributed
sampler off, which would shuffle the order again), so the ranks' batches at batch_size B / world
together are the single-process batches at B.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import lightning.pytorch as pl
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, Sampler

from drillpinn.data.dataset import Dataset as SimDataset
from drillpinn.data.dataset import read_dataset
from drillpinn.data.split import read_split
from drillpinn.normaliser import Normaliser


class WellDataset(Dataset):
    """Tensors of the wells `ids` of a simulated dataset, normalised by `norm`.

    Item keys and shapes: `surface` (time, 2), `scalars` (1,) = normalised L, `mu` (2,)
    normalised (μk, μs), `state` (label_time, depth, 2) normalised (ω, τ), `tau_m` (time,) [N m],
    `length` () [m], `well` () int.
    """

    def __init__(self, ds: SimDataset, ids: list[int], norm: Normaliser):
        idx = np.asarray(ids, dtype=np.int64)
        man = ds.manifest.iloc[idx]
        surface = np.asarray(ds.surface[idx])
        state = np.stack([np.asarray(ds.omega[idx]), np.asarray(ds.tau[idx])], axis=-1)
        length = man["length_m"].to_numpy()
        self.well = torch.as_tensor(idx)
        self.surface = torch.as_tensor(norm.surface(surface), dtype=torch.float32)
        self.scalars = torch.as_tensor(norm.length(length)[:, None], dtype=torch.float32)
        self.mu = torch.as_tensor(norm.mu(man[["mu_k", "mu_s"]].to_numpy()), dtype=torch.float32)
        self.state = torch.as_tensor(norm.state(state.astype(np.float64)), dtype=torch.float32)
        self.tau_m = torch.as_tensor(surface[..., 1], dtype=torch.float32)
        self.length = torch.as_tensor(length, dtype=torch.float32)
        self.surveys = ds.wells(idx)  # each well's own survey (WellProfile)
        self.length_m = np.asarray(length, dtype=np.float64)  # L [m] exactly (surveys end at L)
        self._length_scalars = self.scalars

    def set_geometry(self, extra: np.ndarray) -> None:
        """scalars = (L̂, *extra) per well (extra: (well, k) normalised geometry scalars)."""
        extra_t = torch.as_tensor(np.asarray(extra), dtype=torch.float32)
        self.scalars = torch.cat([self._length_scalars, extra_t], dim=1)

    def __len__(self) -> int:
        return int(self.well.shape[0])

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        return {
            "well": self.well[i],
            "surface": self.surface[i],
            "scalars": self.scalars[i],
            "mu": self.mu[i],
            "state": self.state[i],
            "tau_m": self.tau_m[i],
            "length": self.length[i],
        }


class EpochSeededSampler(Sampler[int]):
    """Shuffle from (seed, epoch) (or keep the order, `shuffle=False`); Lightning calls
    `set_epoch` before each epoch.

    With `world` > 1 (DDP) rank `rank` takes the positions rank, rank + world, … of the order,
    padded with the order's first wells to an equal share for every rank (as torch's
    DistributedSampler pads).
    """

    def __init__(self, n: int, seed: int, rank: int = 0, world: int = 1, shuffle: bool = True):
        if not 0 <= rank < world:
            raise ValueError(f"rank {rank} is not in [0, world size {world})")
        self.n, self.seed, self.epoch = n, seed, 0
        self.rank, self.world, self.shuffle = rank, world, shuffle

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __iter__(self) -> Iterator[int]:
        if self.shuffle:
            g = torch.Generator().manual_seed(self.seed * 1_000_003 + self.epoch)
            order = torch.randperm(self.n, generator=g).tolist()
        else:
            order = list(range(self.n))
        if self.world == 1:
            return iter(order)
        padded = order + order[: len(self) * self.world - self.n]
        return iter(padded[self.rank :: self.world])

    def __len__(self) -> int:
        return -(-self.n // self.world)


class WellDataModule(pl.LightningDataModule):
    """Reads `data/sim` and `data/split`; builds the train and validation `WellDataset`s."""

    def __init__(
        self,
        data_dir: str | Path,
        split_dir: str | Path,
        batch_size: int,
        seed: int,
        num_workers: int = 0,
        max_wells: int | None = None,
    ):
        super().__init__()
        self.data_dir, self.split_dir = Path(data_dir), Path(split_dir)
        self.batch_size, self.seed, self.num_workers = batch_size, seed, num_workers
        self.max_wells = max_wells  # reduced budget (tuning): first wells of each split
        self.dataset: SimDataset | None = None

    def setup(self, stage: str | None = None) -> None:
        if self.dataset is not None:
            return
        self.dataset = read_dataset(self.data_dir)
        self.split, self.norm = read_split(self.split_dir)
        train, val = self.split.train, self.split.val
        if self.max_wells is not None:
            train = train[: self.max_wells]
            val = val[: max(1, self.max_wells // 4)]
        self.train_set = WellDataset(self.dataset, train, self.norm)
        self.val_set = WellDataset(self.dataset, val, self.norm)
        meta = self.dataset.meta
        self.duration = float(meta["config"]["duration"])
        self.t_label = torch.as_tensor(np.asarray(self.dataset.t_label), dtype=torch.float32)

    def _ranks(self) -> tuple[int, int]:
        """(rank, world size) of the attached Trainer; (0, 1) without one."""
        trainer = self.trainer
        return (0, 1) if trainer is None else (trainer.global_rank, trainer.world_size)

    def train_dataloader(self) -> DataLoader:
        return DataLoader(
            self.train_set,
            batch_size=self.batch_size,
            sampler=EpochSeededSampler(len(self.train_set), self.seed, *self._ranks()),
            num_workers=self.num_workers,
            drop_last=False,
        )

    def val_dataloader(self) -> DataLoader:
        rank, world = self._ranks()
        if world == 1:
            return DataLoader(
                self.val_set,
                batch_size=self.batch_size,
                shuffle=False,
                num_workers=self.num_workers,
            )
        sampler = EpochSeededSampler(len(self.val_set), self.seed, rank, world, shuffle=False)
        return DataLoader(
            self.val_set, batch_size=self.batch_size, sampler=sampler, num_workers=self.num_workers
        )
