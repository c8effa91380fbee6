"""Loss history of a training run as a CSV next to its checkpoints (for the report's curves).

Lightning's CSVLogger deletes its file when a run restarts; this callback keeps the rows up to
the step the run resumes from, so a resumed run's history reads like an uninterrupted one.
Rows: one per logged training step (`train/...` values) and one per validation epoch (`val/...`).
"""

from __future__ import annotations

from pathlib import Path

import lightning.pytorch as pl
import pandas as pd

from drillpinn import files


class LossHistory(pl.Callback):
    """Append logged metrics to `path` (rewritten atomically at each epoch end)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.rows: list[dict] = []

    def on_train_start(self, trainer: pl.Trainer, pl_module: pl.LightningModule) -> None:
        self.rows = []
        if self.path.is_file() and trainer.global_step > 0:  # resumed: keep what came before
            old = pd.read_csv(self.path)
            self.rows = old[old["step"] <= trainer.global_step].to_dict("records")

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        logged = {k: float(v) for k, v in trainer.logged_metrics.items() if k.startswith("train/")}
        if logged:
            self.rows.append(
                {"step": trainer.global_step, "epoch": trainer.current_epoch, **logged}
            )

    def on_validation_end(self, trainer, pl_module) -> None:
        if trainer.sanity_checking:
            return
        logged = {k: float(v) for k, v in trainer.callback_metrics.items() if k.startswith("val/")}
        self.rows.append({"step": trainer.global_step, "epoch": trainer.current_epoch, **logged})

    def on_train_epoch_end(self, trainer, pl_module) -> None:
        if trainer.is_global_zero:  # DDP: one writer
            self._save()

    def on_fit_end(self, trainer, pl_module) -> None:
        if trainer.is_global_zero:
            self._save()

    def _save(self) -> None:
        if self.rows:
            files.write_text(self.path, pd.DataFrame(self.rows).to_csv(index=False))
