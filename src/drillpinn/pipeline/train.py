"""Stage `train`: data/sim + data/split → models/ (dual PINN and CNN, checkpoint and estimator).

A killed run is resumed from models/<estimator>/latest.ckpt by the next run when its
fingerprint (data, split, train params, training source) matches, and a finished run with the
same fingerprint is reused, not retrained. The stage's outputs are `models/<estimator>.ckpt`,
exported path-free (weights, hyper-parameters, epoch: no optimiser state, no callback state with
the absolute checkpoint paths of this machine), so the same params give byte-identical files in
any clone, `models/<estimator>.estimator`, the same weights in the weights-only format that
inference loads (`drillpinn.estimator`), and `models/<estimator>/history.csv`; the per-epoch
checkpoints beside them are the resume points, not outputs.

Model export lives here, at the pipeline level, not in `fit`: `fit` returns what it trained
(`drillpinn.training.fit.Trained`: network, checkpoint, MLflow run, metrics), and
`export_trained` writes the files and logs the MLflow model into each estimator's own run
(registering the dual PINN).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

from drillpinn.config import Params
from drillpinn.paths import DATA_DIR, MODELS_DIR, SPLIT_DIR, TUNED_FILE
from drillpinn.pipeline.stage import set_threads, stage_main
from drillpinn.shipped import PROJECT_PATH as SHIPPED_FILE

if TYPE_CHECKING:
    from drillpinn.input_stats import InputStats
    from drillpinn.training.fit import Trained


def run_train(
    params: Params,
    data_dir: Path,
    split_dir: Path,
    models_dir: Path,
    uri: str,
    resume: bool = True,
    progress: bool = True,
    budget=None,
    tuned_file: Path = TUNED_FILE,
    shipped_file: Path | None = None,
) -> dict[str, float]:
    """Train both estimators (inside the stage's MLflow run); flat `estimator/split/key` dict.

    The exported estimators carry the training windows' input statistics in their envelope
    (`drillpinn.plausibility` checks records against them), computed from the data here, outside
    the training fingerprint.
    """
    from drillpinn.distributed import is_rank_zero
    from drillpinn.training.fit import ESTIMATORS, fit, is_trained

    cfg = params.train
    if cfg.use_tuned:
        from drillpinn.config import apply_tuned

        cfg = apply_tuned(cfg, tuned_file)

    set_threads(cfg.num_threads)
    noise = cfg.augment.noise_max if cfg.augment.enabled else 0.0
    stats = dataset_input_stats(data_dir, split_dir, noise)  # refuses missing inputs first
    models_dir.mkdir(parents=True, exist_ok=True)
    blend = blend_wells(params, data_dir, split_dir)
    if resume and is_trained(cfg, data_dir, split_dir, models_dir, budget):
        results: dict[str, dict[str, float]] = {"reused": {"finished_models": 1.0}}
        for name in ESTIMATORS if is_rank_zero() else ():
            export_estimator(models_dir, name, stats, cfg.inference_smoothing, blend)
    else:
        trained = fit(
            cfg,
            params.simulate,
            data_dir,
            split_dir,
            models_dir,
            uri,
            resume=resume,
            progress=progress,
            budget=budget,
        )
        if is_rank_zero():  # DDP: rank 0 writes the outputs
            export_trained(
                models_dir,
                trained,
                stats=stats,
                boundary_smoothing=cfg.inference_smoothing,
                blend=blend,
            )
        results = {name: t.metrics for name, t in trained.items()}
    if shipped_file is not None and is_rank_zero():
        ship(models_dir / "dual_pinn.estimator", shipped_file)
    return {f"{name}/{key}": value for name, m in results.items() for key, value in m.items()}


def dataset_input_stats(data_dir: Path, split_dir: Path, noise_fraction: float = 0.0) -> InputStats:
    """`input_stats` of the training wells' surface windows (the split's train indices), with
    the white noise training adds (`noise_fraction` × each channel's std at most)."""
    import numpy as np

    from drillpinn.data.dataset import read_dataset
    from drillpinn.data.split import read_split
    from drillpinn.input_stats import input_stats

    ds = read_dataset(data_dir)
    indices, _ = read_split(split_dir)
    surface = np.asarray(ds.surface[np.asarray(indices.train)], dtype=np.float64)
    rate = 1.0 / float(np.median(np.diff(np.asarray(ds.t_surface, dtype=np.float64))))
    return input_stats(surface, rate, noise_fraction)


def ship(estimator_file: Path, target: Path) -> None:
    """Copy the trained dual PINN to the package's shipped default (atomically)."""
    from drillpinn.files import write_bytes

    target.parent.mkdir(parents=True, exist_ok=True)
    write_bytes(target, estimator_file.read_bytes())


# What `load_from_checkpoint` needs; the rest (optimiser, loops, callbacks with this machine's
# absolute paths) is resume state, which stays in models/<estimator>/latest.ckpt.
EXPORTED_KEYS = (
    "epoch",
    "global_step",
    "pytorch-lightning_version",
    "state_dict",
    "hparams_name",
    "hyper_parameters",
)


def export_checkpoint(source: Path, target: Path) -> None:
    """Write the path-free, deterministic copy of a finished checkpoint (atomically)."""
    import io

    import torch

    from drillpinn.files import write_bytes

    ckpt = torch.load(source, map_location="cpu", weights_only=False)  # our own resume file
    buf = io.BytesIO()  # a buffer, so the archive's inner name does not depend on `target`
    torch.save({k: ckpt[k] for k in EXPORTED_KEYS if k in ckpt}, buf)
    write_bytes(target, buf.getvalue())


@dataclass(frozen=True)
class BlendWells:
    """Where the exported dual PINN's state blend is fitted (`train.state_blend: sideways`):
    the validation wells of the training data, on the string they were simulated with."""

    data_dir: Path
    split_dir: Path
    variant: str
    n_cells: int


def blend_wells(params: Params, data_dir: Path, split_dir: Path) -> BlendWells | None:
    """The wells to fit the state blend on, or None if `train.state_blend` is none."""
    if params.train.state_blend == "none":
        return None
    return BlendWells(data_dir, split_dir, params.simulate.variant, params.simulate.n_cells)


def fit_state_blend(estimator, wells: BlendWells, progress: bool = False):
    """`state_blend.fit_blend` on every validation well (`wells`); returns the StateBlend."""
    import numpy as np

    from drillpinn.data.dataset import read_dataset
    from drillpinn.data.split import read_split
    from drillpinn.state_blend import fit_blend

    ds = read_dataset(wells.data_dir)
    indices, _ = read_split(wells.split_dir)
    ids = list(indices.val)
    return fit_blend(
        estimator,
        np.asarray(ds.surface[ids]),
        ds.manifest["length_m"].to_numpy()[ids],
        ds.wells(ids),
        (ds.omega[ids], ds.tau[ids]),
        np.asarray(ds.x_label[ids]),
        (wells.variant, wells.n_cells),
        progress=progress,
    )


def export_estimator(
    models_dir: Path,
    name: str,
    stats: InputStats | None = None,
    boundary_smoothing: str | None = None,
    blend: BlendWells | None = None,
) -> Path:
    """models/<name>/latest.ckpt → models/<name>.ckpt (path-free) and models/<name>.estimator
    (with `stats`, the training windows' statistics, in its envelope, the local head reading
    the measured boundary as `boundary_smoothing` says: `train.inference_smoothing`, default the
    checkpoint's, and, with `blend`, the dual PINN's field blended with the sideways march by
    weights fitted on those wells); returns the estimator file."""
    from drillpinn.estimator import Estimator
    from drillpinn.estimator_file import SUFFIX
    from drillpinn.training.fit import LATEST

    checkpoint = models_dir / f"{name}.ckpt"
    export_checkpoint(models_dir / name / f"{LATEST}.ckpt", checkpoint)
    target = models_dir / f"{name}{SUFFIX}"
    estimator = Estimator.from_lightning_checkpoint(checkpoint, boundary_smoothing)
    if stats is not None:
        estimator = replace(estimator, envelope=replace(estimator.envelope, input_stats=stats))
    if blend is not None and estimator.has_field:
        estimator = replace(estimator, blend=fit_state_blend(estimator, blend))
    estimator.save(target)
    return target


def export_trained(
    models_dir: Path,
    trained: dict[str, Trained],
    registered_name: str | None = None,
    stats: InputStats | None = None,
    boundary_smoothing: str | None = None,
    blend: BlendWells | None = None,
) -> dict[str, Path]:
    """Export what `fit` returned: each estimator's file (with `stats` in its envelope), logged
    as an MLflow model in the estimator's own (nested) run, the dual PINN registered as
    `registered_name` (default serving.REGISTERED_MODEL); returns {name: estimator file}."""
    import mlflow

    from drillpinn.estimator import Estimator
    from drillpinn.serving import REGISTERED_MODEL, log_estimator

    out: dict[str, Path] = {}
    for name, t in trained.items():
        path = export_estimator(models_dir, name, stats, boundary_smoothing, blend)
        register = (registered_name or REGISTERED_MODEL) if name == "dual_pinn" else None
        with mlflow.start_run(run_id=t.run_id, nested=mlflow.active_run() is not None):
            log_estimator(path, Estimator.load(path).seq_len, registered_name=register)
        out[name] = path
    return out


def run(params: Params, work: Path, uri: str, resume: bool = True) -> dict[str, float]:
    return run_train(
        params,
        work / DATA_DIR,
        work / SPLIT_DIR,
        work / MODELS_DIR,
        uri,
        resume=resume,
        tuned_file=work / TUNED_FILE,
        shipped_file=work / SHIPPED_FILE,
    )


def main(argv: list[str] | None = None) -> int:
    return stage_main("train", run, argv, data_dir=DATA_DIR)
