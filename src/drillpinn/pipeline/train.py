"""Stage `train`: data/sim + data/split → models/ (dual PINN and CNN checkpoints).

A killed run is resumed from models/<estimator>/latest.ckpt by the next run when its
fingerprint (data, split, train params, training source) matches.
"""

from __future__ import annotations

from pathlib import Path

from drillpinn.config import Params
from drillpinn.paths import DATA_DIR, MODELS_DIR, SPLIT_DIR, TUNED_FILE
from drillpinn.pipeline.stage import set_threads, stage_main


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
) -> dict[str, float]:
    """Train both estimators (inside the stage's MLflow run); flat `estimator/split/key` dict."""
    from drillpinn.training.fit import fit

    cfg = params.train
    if cfg.use_tuned:
        from drillpinn.config import apply_tuned

        cfg = apply_tuned(cfg, tuned_file)
    set_threads(cfg.num_threads)
    models_dir.mkdir(parents=True, exist_ok=True)
    results = fit(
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
    return {f"{name}/{key}": value for name, m in results.items() for key, value in m.items()}


def run(params: Params, work: Path, uri: str, resume: bool = True) -> dict[str, float]:
    return run_train(
        params,
        work / DATA_DIR,
        work / SPLIT_DIR,
        work / MODELS_DIR,
        uri,
        resume=resume,
        tuned_file=work / TUNED_FILE,
    )


def main(argv: list[str] | None = None) -> int:
    return stage_main("train", run, argv, data_dir=DATA_DIR)
