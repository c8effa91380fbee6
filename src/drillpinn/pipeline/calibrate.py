"""Stage `calibrate`: models/{dual_pinn,cnn}.estimator + the calibration wells → the μ intervals.

Split conformal calibration of the dual PINN's (μk, μs), and of the pair's (the geometric mean
of the dual PINN's and the CNN's μ, what `drillpinn estimate` returns; docs/ensemble.md), on
every well of data/calibration (`drillpinn.intervals`; the `calibration` section of params.yaml,
simulated by the `simulate_calibration` stage): models/dual_pinn.intervals.json beside the
model, and the same file beside the estimator that ships (src/drillpinn/shipped/), with the CNN
copied there first (src/drillpinn/shipped/cnn.estimator: the calibration names its bytes), so
`drillpinn estimate` reports the pair's μ and its intervals on a fresh clone. No training, model
selection, tuning or promotion has seen those wells (the validation wells have: a model picked
for its validation score has optimistic validation errors, and intervals calibrated there
under-cover); the test wells, which the evaluate stage scores the intervals on, have been seen by
nothing either. Last, the stage logs the pair with its calibration as an MLflow model in its run
and registers it as `drillpinn-pair` (`drillpinn.serving_pair`).
"""

from __future__ import annotations

import hashlib
import time
from pathlib import Path
from typing import Any

from drillpinn.config import Params
from drillpinn.paths import CALIBRATION_DIR, MODELS_DIR
from drillpinn.pipeline.stage import set_threads, stage_main
from drillpinn.shipped import PROJECT_PATH as SHIPPED_FILE


def predict_pair(
    dual: Any, cnn: Any | None, surface: Any, length: Any, wells: list, chunk: int = 16
) -> tuple[Any, Any | None, Any]:
    """(the dual PINN's μ (well, 2), the CNN's μ or None, the dual PINN's ω at the top drive and
    the bit on the label times (well, time, 2)) of windows `surface` (well, time, 2), lengths
    (well,) and surveys, `chunk` wells at a time."""
    import numpy as np

    mu, mu_cnn, omega = [], [], []
    for i in range(0, len(length), chunk):
        sl = slice(i, i + chunk)
        part = dual.field(surface[sl], length[sl], None, 2, wells[sl])
        mu.append(part.mu)
        omega.append(part.omega)
        if cnn is not None:
            mu_cnn.append(cnn.mu(surface[sl], length[sl], wells[sl]))
    return (
        np.concatenate(mu),
        np.concatenate(mu_cnn) if cnn is not None else None,
        np.concatenate(omega),
    )


def run_calibrate(
    data_dir: Path,
    model_file: Path,
    companion_file: Path | None = None,
    shipped_file: Path | None = None,
) -> dict[str, float]:
    """Calibrate `model_file` on every well of the dataset `data_dir`, and with
    `companion_file` (the CNN, `intervals.COMPANION` beside the model) the pair's μ as well;
    write its sidecar (and, when the shipped estimator is the same model, the companion's
    bytes beside it, then its sidecar). Returns the stage's figures."""
    import numpy as np

    from drillpinn import files
    from drillpinn import intervals as iv
    from drillpinn.data.dataset import read_dataset
    from drillpinn.errors import InputError
    from drillpinn.estimator import Estimator

    t0 = time.perf_counter()
    for path in (model_file, companion_file):
        if path is not None and not path.is_file():
            raise InputError(f"model file {str(path)!r} does not exist; run `dvc repro train`")
    estimator = Estimator.load(model_file)
    companion, companion_bytes = None, b""
    if companion_file is not None:
        if companion_file.resolve() != model_file.resolve().with_name(iv.COMPANION):
            raise InputError(
                f"the pair's CNN {str(companion_file)!r} must be {iv.COMPANION!r} beside "
                f"{str(model_file)!r}, where `drillpinn estimate` looks for it"
            )
        companion_bytes = companion_file.read_bytes()
        companion = Estimator.from_bytes(companion_bytes, str(companion_file))
        if companion.has_field:
            raise InputError(f"{str(companion_file)!r} has a state field: it is no CNN baseline")
        if companion.seq_len != estimator.seq_len:
            raise InputError(
                f"{str(companion_file)!r} reads {companion.seq_len}-sample windows, the dual "
                f"PINN {estimator.seq_len}-sample ones"
            )
    ds = read_dataset(data_dir)
    ids = list(range(len(ds.manifest)))
    surface, length = np.asarray(ds.surface[ids]), ds.manifest["length_m"].to_numpy()[ids]
    # μ, and ω at the top drive and the bit on the label times (each well on its own survey)
    mu, mu_cnn, omega = predict_pair(estimator, companion, surface, length, ds.wells(ids))
    # the groups: does the estimated bit stick, and does the window start from rest
    groups = iv.groups_of(omega, np.asarray(ds.t_label), surface[:, :, 0], iv.RULE).names
    sha = iv.sha256_of(model_file)
    mu_true = ds.manifest[["mu_k", "mu_s"]].to_numpy()[ids]
    cal = iv.Calibration.fit(
        mu,
        mu_true,
        groups,
        sha,
        source=f"{len(ids)} calibration wells of {data_dir.name}/ (seen by no training or choice)",
        rule=iv.RULE,
    )
    if mu_cnn is not None:
        companion_sha = hashlib.sha256(companion_bytes).hexdigest()
        cal = cal.with_pair(iv.combine([mu, mu_cnn]), mu_true, groups, iv.COMPANION, companion_sha)
    doc = cal.to_json()
    files.write_json(iv.sidecar(model_file), doc)
    if shipped_file is not None and shipped_file.is_file() and iv.sha256_of(shipped_file) == sha:
        if companion is not None:  # the bytes the calibration names, before it
            files.write_bytes(shipped_file.with_name(iv.COMPANION), companion_bytes)
        files.write_json(iv.sidecar(shipped_file), doc)
    out = {f"n_wells_{name}": float(n) for name, n in cal.n_wells.items()}
    own = {"": cal} | ({} if cal.pair is None else {f"{iv.PAIR}/": cal.pair.calibration})
    for label, c_cal in own.items():
        for name in cal.groups:
            for c, coef in enumerate(iv.COEFFICIENTS):
                lo, hi = c_cal.bounds[name][f"{iv.LEVEL:g}"][c]
                out[f"{label}{name}/{coef}_width_log_{iv.LEVEL:g}"] = hi - lo
    out["calibrate_s"] = round(time.perf_counter() - t0, 3)
    return out


def run(params: Params, work: Path, uri: str, resume: bool = True) -> dict[str, float]:
    from drillpinn.estimator import Estimator
    from drillpinn.serving_pair import log_pair

    set_threads(params.train.num_threads)
    model_file = work / MODELS_DIR / "dual_pinn.estimator"
    out = run_calibrate(
        work / CALIBRATION_DIR, model_file, work / MODELS_DIR / "cnn.estimator", work / SHIPPED_FILE
    )
    # the product, calibrated, as one registered MLflow model (`serving_pair`), in this run
    log_pair(model_file, Estimator.load(model_file).seq_len)
    return out


def main(argv: list[str] | None = None) -> int:
    return stage_main("calibrate", run, argv, section="calibration", data_dir=CALIBRATION_DIR)
