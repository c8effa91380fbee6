"""Stage `calibrate`: models/dual_pinn.estimator + the calibration wells → the μ intervals.

Split conformal calibration of the dual PINN's (μk, μs) on every well of data/calibration
(`drillpinn.intervals`; the `calibration` section of params.yaml, simulated by the
`simulate_calibration` stage): models/dual_pinn.intervals.json beside the model, and the same
file beside the estimator that ships (src/drillpinn/shipped/), so `drillpinn estimate` reports
intervals on a fresh clone. No training, model selection, tuning or promotion has seen those
wells (the validation wells have: a model picked for its validation score has optimistic
validation errors, and intervals calibrated there under-cover); the test wells, which the
evaluate stage scores the intervals on, have been seen by nothing either.
"""

from __future__ import annotations

import time
from pathlib import Path

from drillpinn.config import Params
from drillpinn.paths import CALIBRATION_DIR, MODELS_DIR
from drillpinn.pipeline.stage import set_threads, stage_main
from drillpinn.shipped import PROJECT_PATH as SHIPPED_FILE


def run_calibrate(
    data_dir: Path, model_file: Path, shipped_file: Path | None = None
) -> dict[str, float]:
    """Calibrate `model_file` on every well of the dataset `data_dir`; write its sidecar (and
    the shipped estimator's, when that file is the same model). Returns the stage's figures."""
    import numpy as np

    from drillpinn import files
    from drillpinn import intervals as iv
    from drillpinn.data.dataset import read_dataset
    from drillpinn.errors import InputError
    from drillpinn.estimator import Estimator

    t0 = time.perf_counter()
    if not model_file.is_file():
        raise InputError(f"model file {str(model_file)!r} does not exist; run `dvc repro train`")
    estimator = Estimator.load(model_file)
    ds = read_dataset(data_dir)
    ids = list(range(len(ds.manifest)))
    surface, length = np.asarray(ds.surface[ids]), ds.manifest["length_m"].to_numpy()[ids]
    # μ, and ω at the top drive and the bit on the label times, 16 wells at a time
    wells = ds.wells(ids)  # each well's own survey
    parts = [
        estimator.field(
            surface[i : i + 16],
            length[i : i + 16],
            None,
            2,
            wells[i : i + 16],
        )
        for i in range(0, len(ids), 16)
    ]
    mu = np.concatenate([p.mu for p in parts])
    omega = np.concatenate([p.omega for p in parts])
    regimes, _ = iv.regimes_of(omega, np.asarray(ds.t_label))
    sha = iv.sha256_of(model_file)
    cal = iv.Calibration.fit(
        mu,
        ds.manifest[["mu_k", "mu_s"]].to_numpy()[ids],
        regimes,
        sha,
        source=f"{len(ids)} calibration wells of {data_dir.name}/ (seen by no training or choice)",
    )
    doc = cal.to_json()
    files.write_json(iv.sidecar(model_file), doc)
    if shipped_file is not None and shipped_file.is_file() and iv.sha256_of(shipped_file) == sha:
        files.write_json(iv.sidecar(shipped_file), doc)
    out = {f"n_wells_{name}": float(n) for name, n in cal.n_wells.items()}
    for name in iv.REGIMES:
        for c, coef in enumerate(iv.COEFFICIENTS):
            lo, hi = cal.bounds[name][f"{iv.LEVEL:g}"][c]
            out[f"{name}/{coef}_width_log_{iv.LEVEL:g}"] = hi - lo
    out["calibrate_s"] = round(time.perf_counter() - t0, 3)
    return out


def run(params: Params, work: Path, uri: str, resume: bool = True) -> dict[str, float]:
    set_threads(params.train.num_threads)
    return run_calibrate(
        work / CALIBRATION_DIR,
        work / MODELS_DIR / "dual_pinn.estimator",
        work / SHIPPED_FILE,
    )


def main(argv: list[str] | None = None) -> int:
    return stage_main("calibrate", run, argv, section="calibration", data_dir=CALIBRATION_DIR)
