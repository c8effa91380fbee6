"""fit(): train the dual PINN and the CNN baseline on the same split, budget and seed.

Each estimator trains in its own nested MLflow run (`train/dual_pinn`, `train/cnn`) under the
stage's run, with a checkpoint every epoch in `models/<name>/`. A run that was killed is
resumed from `models/<name>/latest.ckpt` when the fingerprint of its config and data matches
(`models/<name>/state.json`); a changed config starts afresh. The final weights are copied
atomically to `models/<name>.ckpt` only when training completes.

Under DDP (`train.strategy: ddp`, `devices` > 1) every rank runs `fit`; only rank 0
(`drillpinn.distributed.is_rank_zero`) clears or writes `models/` and opens MLflow runs (the
pipeline exports on rank 0 only). The others train beside it and return the same validation
metrics. For the
batches of a single-process run at batch B, set `batch_size` to B / (devices × num_nodes).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import shutil
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drillpinn import files, tracking
from drillpinn.config import RUN_ONLY, SimulateConfig, TrainConfig

ESTIMATORS = ("dual_pinn", "cnn")
LATEST = "latest"  # models/<name>/latest.ckpt: the end of the last completed epoch
# train params that change the export, not the training
EXPORT_ONLY = {"inference_smoothing", "state_blend"}


@dataclass(frozen=True)
class Trained:
    """One estimator as `fit` trained it: the network, its final weights as a Lightning
    checkpoint (`models/<name>.ckpt`), the MLflow run it was trained in, and its final
    validation metrics. Exporting it (estimator file, MLflow model) is the pipeline's job
    (`drillpinn.pipeline.train.export_trained`)."""

    name: str
    network: Any  # torch.nn.Module: the DualPINN or the CNNBaseline, in eval mode
    checkpoint: Path  # written by rank 0 (under DDP the other ranks return its path)
    run_id: str | None  # None on a DDP rank other than 0 (rank 0 owns the MLflow runs)
    metrics: dict[str, float]


@dataclass(frozen=True)
class FitBudget:
    """Overrides for tests and tuning trials (never from params.yaml)."""

    max_epochs: int | None = None
    limit_train_batches: int | float | None = None
    limit_val_batches: int | float | None = None
    max_wells: int | None = None


def fingerprint(
    cfg: dict[str, Any],
    data_hash: str,
    budget: FitBudget,
    split_hash: str,
    code_hash: str,
) -> str:
    """Identity of a training run: what a finished model may be reused for, and what an
    interrupted one may be resumed from. It covers the data, the split (a model trained on
    other wells would be scored on wells it saw), the train params, the budget and the source
    of every module training runs (`training_source_hash`); not the git commit, so a commit
    that leaves the training code alone does not defeat resume."""
    blob = json.dumps(
        {
            "train": cfg,
            "data": data_hash,
            "split": split_hash,
            "code": code_hash,
            "budget": budget.__dict__,
        },
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def training_source_hash() -> str:
    """sha256 of the source files that `fit` can import (static closure, provenance.py)."""
    from drillpinn.provenance import import_closure, source_hash

    return source_hash(import_closure(Path(__file__)))


def run_fingerprint(
    cfg: TrainConfig, data_dir: Path, split_dir: Path, budget: FitBudget | None = None
) -> str:
    """`fingerprint` of training `cfg` on the dataset and split on disk."""
    from drillpinn.files import directory_hash

    return fingerprint(
        cfg.model_dump(exclude=set(EXPORT_ONLY | RUN_ONLY)),
        directory_hash(data_dir),
        budget or FitBudget(),
        directory_hash(split_dir),
        training_source_hash(),
    )


def is_trained(
    cfg: TrainConfig,
    data_dir: Path,
    split_dir: Path,
    models_dir: Path,
    budget: FitBudget | None = None,
    estimators: tuple[str, ...] = ESTIMATORS,
) -> bool:
    """Whether `fit` already completed every estimator in `models_dir` with this config, data,
    split, training source and budget (state.json complete, same fingerprint, final
    checkpoint present)."""
    fp = run_fingerprint(cfg, data_dir, split_dir, budget)
    for name in estimators:
        state_file = models_dir / name / "state.json"
        if not (state_file.is_file() and (models_dir / f"{name}.ckpt").is_file()):
            return False
        state = json.loads(state_file.read_text())
        if state.get("fingerprint") != fp or not state.get("complete"):
            return False
    return True


# What Lightning logs when a signal stops training ("[rank: 0] Received SIGTERM: 15", "Detected
# KeyboardInterrupt, attempting graceful shutdown ..."): the command says it in its one line
# (`argtypes.exit_status`: "train: interrupted (SIGTERM)"), so these are dropped.
_INTERRUPT_NOTICES = ("Received SIGTERM", "Detected KeyboardInterrupt")
_NOTICE_LOGGERS = (
    "lightning.pytorch.trainer.connectors.signal_connector",
    "lightning.pytorch.utilities.rank_zero",
)


class _DropInterruptNotices(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return not any(n in record.getMessage() for n in _INTERRUPT_NOTICES)


@contextlib.contextmanager
def _without_interrupt_notices() -> Iterator[None]:
    drop = _DropInterruptNotices()
    loggers = [logging.getLogger(name) for name in _NOTICE_LOGGERS]
    for logger in loggers:
        logger.addFilter(drop)
    try:
        yield
    finally:
        for logger in loggers:
            logger.removeFilter(drop)


class _StopAtBatchEnd:
    """Ctrl-C and SIGTERM during training stop it at the next batch boundary, not in the middle
    of whatever Python was doing: an interrupt raised inside an MLflow or checkpoint write left
    the store's connection mid-transaction, and closing the run then waited on its own lock and
    printed a traceback. `_signals_recorded` only records the signal; this callback raises it
    as the KeyboardInterrupt every `with` block unwinds from (runs FAILED, one line)."""

    def __init__(self) -> None:
        self.caught: list[int] = []

    def check(self) -> None:
        if self.caught:
            raise KeyboardInterrupt(f"signal {self.caught[0]}")

    def callback(self):
        import lightning.pytorch as pl

        outer = self

        class StopAtBatchEnd(pl.Callback):
            def on_train_batch_start(self, *args, **kwargs):
                outer.check()

            def on_train_batch_end(self, *args, **kwargs):
                outer.check()

            def on_validation_batch_end(self, *args, **kwargs):
                outer.check()

        return StopAtBatchEnd()


@contextlib.contextmanager
def _signals_recorded(caught: list[int]) -> Iterator[None]:
    """SIGINT and SIGTERM append to `caught` instead of raising (main thread only)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {
        s: signal.signal(s, lambda n, f: caught.append(n)) for s in (signal.SIGINT, signal.SIGTERM)
    }
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _resume_path(ckpt_dir: Path, fp: str, resume: bool, write: bool = True) -> Path | None:
    """latest.ckpt of an unfinished run with the same fingerprint, else None (dir cleared,
    unless `write` is False: a DDP rank other than 0 reads what rank 0 left)."""
    state_file = ckpt_dir / "state.json"
    if resume and state_file.is_file() and (ckpt_dir / f"{LATEST}.ckpt").is_file():
        state = json.loads(state_file.read_text())
        if state.get("fingerprint") == fp and not state.get("complete"):
            return ckpt_dir / f"{LATEST}.ckpt"
    if not write:
        return None
    if ckpt_dir.exists():
        shutil.rmtree(ckpt_dir)
    ckpt_dir.mkdir(parents=True)
    files.write_json(state_file, {"fingerprint": fp, "complete": False})
    return None


def surface_lift(norm, params, duration: float, smoothing: str = "central", march: str = "surface"):
    """The local state head's physical constants: the normaliser of the training wells, the
    simulated string's top-drive inertia and BHA length, the window, how the measured
    boundary is read, and for the marched lift (`march`) the sections' wave speeds and
    impedances J G / c as the simulator applies them (`march`: `train.state_lift`;
    `models.local.SurfaceLift`)."""
    from drillpinn.models.local import SurfaceLift

    sections = {}
    if march != "surface":
        mat = params.material
        sections = {
            "march": True,
            "march_torque": march == "sideways",
            "c_pipe": params.c_pipe,
            "c_collar": params.c_collar,
            "z_pipe": params.j_pipe * mat.shear_modulus_pipe / params.c_pipe,
            "z_collar": params.j_collar * mat.shear_modulus_collar / params.c_collar,
        }
    return SurfaceLift(
        surface_mean=norm.surface_mean,
        surface_std=norm.surface_std,
        omega_ref=norm.omega_ref,
        tau_ref=norm.tau_ref,
        length_mean=norm.length_mean,
        length_std=norm.length_std,
        top_inertia=params.top_drive.inertia,
        bha_length=params.bha.length,
        duration=duration,
        smoothing=smoothing,
        **sections,
    )


def section_coefficients(params) -> tuple[float, float]:
    """(w_pipe, w_collar): friction torque per metre per unit μ of a horizontal section of the
    simulated string `params` [N m/m], g ρ A r_o / κ as the simulator applies it
    (`physics.profile.StringProfile`, whose κ the torque-and-drag T₁ divides by too)."""
    import numpy as np

    from drillpinn.physics.profile import StringProfile
    from drillpinn.sim.well import WellProfile

    length = 4.0 * params.bha.length  # any string with a pipe and a collar section
    flat = WellProfile("horizontal", (0.0, length), (90.0, 90.0))
    prof = StringProfile.from_params(params, np.array([length]), flat)
    nodes, fs, lp = prof.nodes[0].numpy(), prof.fs_unit[0].numpy(), float(prof.lp[0])
    w_pipe = float(fs[nodes < lp].mean() / float(prof.kappa_pipe[0]))
    w_collar = float(fs[nodes > lp].mean() / float(prof.kappa_collar[0]))
    return w_pipe, w_collar


def physics_inputs(dm, params, smoothing: str = "central", n_profile: int = 0):
    """The physics-normalised inputs' constants (`models.inputs.PhysicsInputs`), fitted on the
    data module's training wells (each on its own survey): log T₁ (floored as the networks get
    it) and the two friction ratios standardised."""
    import numpy as np
    import torch

    from drillpinn.models.inputs import PhysicsInputs, floored_log_t1

    w_pipe, w_collar = section_coefficients(params)
    train = dm.train_set
    wells = train.surveys
    lengths = train.length_m
    log_t1 = floored_log_t1(w_pipe, w_collar, params.bha.length, lengths, wells)
    norm = dm.norm
    base = dict(
        w_pipe=w_pipe,
        w_collar=w_collar,
        bha_length=params.bha.length,
        top_inertia=params.top_drive.inertia,
        duration=dm.duration,
        surface_mean=norm.surface_mean,
        surface_std=norm.surface_std,
        log_t1_mean=float(log_t1.mean()),
        log_t1_std=float(log_t1.std()) if log_t1.std() > 1e-9 else 1.0,
        smoothing=smoothing,
        log_t1_range=(float(log_t1.min()), float(log_t1.max())),
        n_profile=n_profile,
    )
    raw = PhysicsInputs(**base, ratio_mean=(0.0, 0.0), ratio_std=(1.0, 1.0))
    scalars = torch.as_tensor(
        np.concatenate([train.scalars[:, :1].numpy(), raw.geometry_scalars(lengths, wells)], 1),
        dtype=torch.float32,
    )
    with torch.no_grad():
        ratios = (
            torch.cat(
                [
                    raw.channels(train.surface[i : i + 64], scalars[i : i + 64])[..., 2:]
                    for i in range(0, len(train), 64)
                ]
            )
            .reshape(-1, 2)
            .double()
        )
    mean, std = ratios.mean(0).tolist(), ratios.std(0).tolist()
    return PhysicsInputs(**base, ratio_mean=tuple(mean), ratio_std=tuple(std))


def build_module(name: str, cfg: TrainConfig, dm, sim_cfg: SimulateConfig):
    """The LightningModule of estimator `name`, handed its network, for the data module's data."""
    from drillpinn.models.cnn import CNNBaseline
    from drillpinn.models.configs import model_configs
    from drillpinn.models.dual import DualPINN
    from drillpinn.physics.profile import StringProfile
    from drillpinn.sim.well import resolve_well
    from drillpinn.survey_shape import shape_ranges
    from drillpinn.training.module import CNNModule, DualPINNModule

    seq_len = int(dm.train_set.surface.shape[1])
    params = sim_cfg.string_params()
    well = resolve_well(sim_cfg.well)  # the envelope's survey; each well's own is in dm
    lift = surface_lift(dm.norm, params, dm.duration, cfg.boundary_smoothing, cfg.state_lift)
    inputs = None
    if cfg.physics_inputs:
        inputs = physics_inputs(dm, params, cfg.boundary_smoothing, cfg.geometry_profile)
        for wells in (dm.train_set, dm.val_set):  # L̂ and log T₁
            wells.set_geometry(inputs.geometry_scalars(wells.length_m, wells.surveys))
    dual_cfg, cnn_cfg = model_configs(cfg, seq_len, lift, inputs)
    envelope = {
        "length_range": [sim_cfg.length_min, sim_cfg.length_max],
        "well": {"name": well.name, "md": [*well.md], "inclination_deg": [*well.inclination_deg]},
        "surveys": sim_cfg.survey.mode,  # drawn: `well` is only the default survey
        # the training wells' shapes, for the estimate's out-of-shape warning (survey_shape)
        "shape_ranges": shape_ranges(dm.train_set.surveys, dm.train_set.length_m),
    }
    if name == "cnn":
        rate = (seq_len - 1) / dm.duration
        return CNNModule(
            CNNBaseline(cnn_cfg), cfg, dm.norm, seq_len, record=envelope, surface_rate_hz=rate
        )
    module = DualPINNModule(
        DualPINN(dual_cfg),
        cfg,
        dm.norm,
        seq_len,
        dm.duration,
        dm.t_label.tolist(),
        **envelope,
    )
    man = dm.dataset.manifest
    # each well's own ω_c (the field scenario draws it per well) and its own survey (drawn
    # surveys, docs/surveys.md) in the friction residual
    module.attach_physics(
        StringProfile.from_params(
            params,
            man["length_m"].to_numpy(),
            dm.dataset.wells(),
            omega_c=man["omega_c"].to_numpy(),
        )
    )
    return module


@contextlib.contextmanager
def _active_run(params: dict[str, Any], tags: dict[str, str]) -> Iterator[Any]:
    """The caller's active run, given the params and tags a nested run would get."""
    import mlflow

    run = mlflow.active_run()
    if run is None:
        raise RuntimeError("fit(nested_run=False) needs an active MLflow run")
    tracking.log_params(params)
    mlflow.set_tags(tags)
    yield run


def fit(
    cfg: TrainConfig,
    sim_cfg: SimulateConfig,
    data_dir: Path,
    split_dir: Path,
    models_dir: Path,
    uri: str,
    resume: bool = True,
    progress: bool = True,
    budget: FitBudget | None = None,
    estimators: tuple[str, ...] = ESTIMATORS,
    extra_callbacks: list | None = None,
    nested_run: bool = True,
) -> dict[str, Trained]:
    """Train each estimator; returns what it trained, {name: Trained}.

    Must run inside an active MLflow run (the stage's); each estimator gets a nested run, or
    with `nested_run=False` (one estimator only: an Optuna trial's run) logs into the active run.
    Each estimator's final weights are in `models_dir/<name>.ckpt` when it is returned.

    With `train.parallel_estimators` (and the dual PINN, the CNN, one CPU device) the CNN trains
    in a second process while this one trains the dual PINN (`_Companion`): each process seeds,
    shuffles and sums as it would alone, so the weights are those of training one after the
    other, in the time of the longer.
    """
    import mlflow

    from drillpinn.data.datamodule import WellDataModule
    from drillpinn.distributed import is_rank_zero

    if not nested_run and len(estimators) != 1:
        raise ValueError(f"nested_run=False needs exactly one estimator, got {estimators}")
    for name in estimators:
        if name not in ESTIMATORS:
            raise ValueError(f"unknown estimator {name!r}; allowed: {', '.join(ESTIMATORS)}")
    budget = budget or FitBudget()
    dm = WellDataModule(
        data_dir, split_dir, cfg.batch_size, cfg.seed, cfg.num_workers, budget.max_wells
    )
    dm.setup()
    fp = run_fingerprint(cfg, data_dir, split_dir, budget)
    job = _Job(cfg, sim_cfg, models_dir, uri, fp, resume, budget)
    companion = None
    if runs_in_parallel(cfg, estimators, extra_callbacks, nested_run):
        companion = _Companion(job, data_dir, split_dir, mlflow.active_run())
        estimators = tuple(name for name in estimators if name != companion.name)
    results: dict[str, Trained] = {}
    try:
        for name in estimators:
            results[name] = _fit_one(
                job, name, dm, progress, extra_callbacks, nested_run, zero=is_rank_zero()
            )
        if companion is not None:
            results[companion.name] = companion.result(job, dm)
    finally:
        if companion is not None:
            companion.stop()
    return results


PARALLEL = "cnn"  # the estimator that `train.parallel_estimators` trains in a second process


def runs_in_parallel(
    cfg: TrainConfig,
    estimators: tuple[str, ...],
    extra_callbacks: list | None = None,
    nested_run: bool = True,
) -> bool:
    """Whether `fit` trains the CNN in a second process: asked for (`parallel_estimators`),
    both estimators to train, one CPU device (DDP and GPUs schedule their own processes), and
    nothing that must run in this process (a tuning trial's callbacks, its own run)."""
    one_cpu = cfg.accelerator == "cpu" and cfg.devices == 1 and cfg.num_nodes == 1
    return (
        cfg.parallel_estimators
        and one_cpu
        and PARALLEL in estimators
        and len(estimators) > 1
        and not extra_callbacks
        and nested_run
    )


@dataclass(frozen=True)
class _Job:
    """What every estimator of one `fit` call shares (picklable: the companion process gets it)."""

    cfg: TrainConfig
    sim_cfg: SimulateConfig
    models_dir: Path
    uri: str
    fingerprint: str
    resume: bool
    budget: FitBudget


class _Companion:
    """The CNN, trained in a spawned process beside the caller's dual PINN.

    The process sets this one's torch thread count (the stage's `train.num_threads`), builds
    its own data module from the same files and trains in its own MLflow run, a child of the
    caller's (the stage's) run. Its progress bar is off (two bars would interleave): its
    epochs are in models/cnn/history.csv as it goes. `result` waits for it and rebuilds its
    network from the final checkpoint; `stop` ends it if the caller stops first (an interrupt
    or a failure): SIGTERM, which it takes at its next batch end as a stage does, leaving its
    resume point.
    """

    name = PARALLEL

    def __init__(self, job: _Job, data_dir: Path, split_dir: Path, parent_run) -> None:
        import multiprocessing
        import os

        if parent_run is None:
            raise RuntimeError("fit() needs an active MLflow run")
        import torch

        ctx = multiprocessing.get_context("spawn")  # a fresh interpreter: no forked torch state
        self._queue = ctx.SimpleQueue()
        self._process = ctx.Process(
            target=_companion_main,
            args=(
                self._queue,
                job,
                self.name,
                data_dir,
                split_dir,
                parent_run.info.run_id,
                parent_run.info.experiment_id,
                os.getpid(),  # the parent it watches (`_stop_when_orphaned`)
                torch.get_num_threads(),  # this process's count (the stage set train.num_threads)
            ),
            name=f"drillpinn-train-{self.name}",
        )
        self._process.start()
        print(
            f"train: {self.name} trains in a second process (pid {self._process.pid}), its "
            f"epochs in {job.models_dir / self.name / 'history.csv'}",
            flush=True,
        )

    def result(self, job: _Job, dm) -> Trained:
        from drillpinn.argtypes import CommandFailed

        self._process.join()
        if self._process.exitcode != 0 or self._queue.empty():
            raise CommandFailed(
                f"training of {self.name} failed in its process (exit code "
                f"{self._process.exitcode}; its error is above); what finished is kept and the "
                "next run resumes it"
            )
        out = self._queue.get()
        import torch

        module = build_module(self.name, job.cfg, dm, job.sim_cfg)
        state = torch.load(out["checkpoint"], map_location="cpu", weights_only=False)
        module.load_state_dict(state["state_dict"])
        module.eval()
        return Trained(
            self.name, module.model, Path(out["checkpoint"]), out["run_id"], out["metrics"]
        )

    def stop(self, timeout_s: float = 120.0) -> None:
        if self._process.is_alive():
            self._process.terminate()  # SIGTERM: stops at its next batch end
            self._process.join(timeout_s)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()


def _companion_main(
    queue, job: _Job, name: str, data_dir, split_dir, parent_run_id, exp_id, parent_pid, threads
):
    """The companion process: train `name` in a child run of `parent_run_id` with the caller's
    torch thread count (sums are ordered by it), send the result. An interrupt or a failure is
    one line and the exit status (`argtypes.exit_status`), not a traceback; a bug still is."""
    import sys

    from drillpinn.argtypes import exit_status

    _stop_when_orphaned(parent_pid)

    def train() -> int:
        import mlflow
        import torch

        from drillpinn.data.datamodule import WellDataModule

        torch.set_num_threads(threads)
        tracking.bound_http_requests(job.uri)
        mlflow.set_tracking_uri(job.uri)
        mlflow.set_experiment(experiment_id=exp_id)
        cfg, budget = job.cfg, job.budget
        dm = WellDataModule(
            data_dir, split_dir, cfg.batch_size, cfg.seed, cfg.num_workers, budget.max_wells
        )
        dm.setup()
        t = _fit_one(job, name, dm, progress=False, parent_run_id=parent_run_id)
        queue.put({"checkpoint": str(t.checkpoint), "run_id": t.run_id, "metrics": t.metrics})
        return 0

    sys.exit(exit_status(f"train/{name}", train))


def _stop_when_orphaned(parent: int, every_s: float = 2.0) -> None:
    """SIGTERM to this process when its parent `parent` is gone (killed with SIGKILL, say, so
    it could not stop us; watched from the start, so a parent killed while we import is seen):
    the CNN stops at its next batch end, its resume point kept, instead of training on unseen
    beside the next run."""
    import os
    import signal
    import threading
    import time

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(every_s)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def _fit_one(
    job: _Job,
    name: str,
    dm,
    progress: bool = True,
    extra_callbacks: list | None = None,
    nested_run: bool = True,
    zero: bool = True,
    parent_run_id: str | None = None,
) -> Trained:
    """Train estimator `name` on `dm` in its MLflow run: nested in the active run, the active
    run itself (`nested_run=False`), or a child of `parent_run_id` (the companion process)."""
    import lightning.pytorch as pl
    import mlflow
    from lightning.pytorch.callbacks import LearningRateMonitor, ModelCheckpoint
    from lightning.pytorch.loggers import MLFlowLogger

    from drillpinn.training.history import LossHistory

    cfg, models_dir, budget, fp = job.cfg, job.models_dir, job.budget, job.fingerprint
    ckpt_dir = models_dir / name
    resume_from = _resume_path(ckpt_dir, fp, job.resume, write=zero)
    pl.seed_everything(cfg.seed, workers=True, verbose=False)
    module = build_module(name, cfg, dm, job.sim_cfg)
    run_args = (
        {"train": cfg.model_dump(mode="json")},  # MLflow params; the networks are built from cfg
        {"estimator": name, "resumed": str(bool(resume_from))},
    )
    if not zero:  # another DDP rank: no MLflow run (its logger logs nothing off rank 0)
        context = contextlib.nullcontext(None)
    elif parent_run_id is not None:
        from mlflow.utils.mlflow_tags import MLFLOW_PARENT_RUN_ID  # nests it under its parent

        params, tags = run_args
        tags = {**tags, MLFLOW_PARENT_RUN_ID: parent_run_id}
        context = tracking.tracked_run(f"train/{name}", params, tags)
    elif nested_run:
        context = tracking.tracked_run(f"train/{name}", *run_args, nested=True)
    else:
        context = _active_run(*run_args)
    with context as run:
        logger = MLFlowLogger(tracking_uri=job.uri, run_id=run.info.run_id if zero else None)
        # Two checkpoints: `latest` after every epoch (resume point and final weights) and
        # `best` by val/score (logged for inspection only: the final model is never picked
        # on the validation wells). ModelCheckpoint's own save_last only copies the
        # checkpoint when the monitored score improves, which would resume from the best
        # epoch instead of the latest.
        latest = ModelCheckpoint(
            dirpath=ckpt_dir,
            filename=LATEST,
            save_top_k=1,
            every_n_epochs=1,
            enable_version_counter=False,
        )
        ckpt = ModelCheckpoint(
            dirpath=ckpt_dir,
            filename="best",
            monitor="val/score",
            mode="min",
            save_top_k=1,
            enable_version_counter=False,
        )
        stop = _StopAtBatchEnd()
        trainer = pl.Trainer(
            max_epochs=budget.max_epochs or cfg.epochs,
            limit_train_batches=budget.limit_train_batches,
            limit_val_batches=budget.limit_val_batches,
            accelerator=cfg.accelerator,
            devices=cfg.devices,
            num_nodes=cfg.num_nodes,
            strategy=cfg.strategy,
            # DDP: the data module splits the wells among the ranks itself (datamodule.py),
            # and on GPUs the CNN's BatchNorm uses the global batch's statistics (torch's
            # SyncBatchNorm is GPU-only: on CPUs each rank normalises by its own wells)
            use_distributed_sampler=False,
            sync_batchnorm=cfg.accelerator == "gpu" and cfg.devices * cfg.num_nodes > 1,
            deterministic=True,
            logger=logger,
            callbacks=[
                stop.callback(),
                latest,
                ckpt,
                LearningRateMonitor(),
                LossHistory(ckpt_dir / "history.csv"),
                *(extra_callbacks or []),
            ],
            gradient_clip_val=cfg.grad_clip or None,
            log_every_n_steps=cfg.log_every_n_steps,
            enable_progress_bar=progress,
            enable_model_summary=False,
        )
        with _without_interrupt_notices(), _signals_recorded(stop.caught):
            try:
                trainer.fit(module, datamodule=dm, ckpt_path=resume_from)
            except SystemExit:
                # Lightning stopped on the signal itself (its SIGTERMException at a batch
                # end, or sys.exit(1) after our KeyboardInterrupt): raise it as the signal
                if not stop.caught:
                    raise
        stop.check()  # the signal, wherever training stopped (or after the last batch)
        if trainer.interrupted:
            raise KeyboardInterrupt(f"training of {name} was interrupted")
        metrics = {k: float(v) for k, v in trainer.callback_metrics.items() if k.startswith("val/")}
        final = models_dir / f"{name}.ckpt"
        run_id = run.info.run_id if zero else None
        if trainer.is_global_zero:
            with files.atomic_open(final) as fh:
                fh.write((ckpt_dir / f"{LATEST}.ckpt").read_bytes())
            files.write_json(ckpt_dir / "state.json", {"fingerprint": fp, "complete": True})
            if ckpt.best_model_path:
                mlflow.log_artifact(ckpt.best_model_path, artifact_path="checkpoints")
                mlflow.set_tag("best_checkpoint", Path(ckpt.best_model_path).name)
    module.eval()
    return Trained(name, module.model, final, run_id, metrics)
