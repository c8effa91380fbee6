"""What answers a request to the served MLflow model (`serving` logs it; the input, params and
output are in its docstring): μ from the window, L and the request's survey, with the warnings
`drillpinn estimate` would give for that L and survey."""

from __future__ import annotations

from typing import Any

import mlflow.pyfunc
import numpy as np
import pandas as pd

from drillpinn.errors import InputError
from drillpinn.estimate import check_length
from drillpinn.estimator import Estimator
from drillpinn.plausibility import missing_survey_check, survey_check
from drillpinn.serving import ARTIFACT
from drillpinn.sim.well import WellProfile


class EstimatorModel(mlflow.pyfunc.PythonModel):
    """pyfunc wrapper of an `Estimator` read from the model's artifact."""

    def load_context(self, context: Any) -> None:
        self.estimator = Estimator.load(context.artifacts[ARTIFACT])

    # no type hints here: MLflow would try to build a schema from them; the signature is logged
    def predict(self, context, model_input, params=None):
        if isinstance(model_input, pd.DataFrame):
            model_input = {c: np.stack(model_input[c].to_numpy()) for c in model_input.columns}
        lengths = np.asarray(model_input["length_m"], dtype=np.float64)
        well = request_survey(params)
        notes = [survey_warnings(self.estimator, float(n), well) for n in lengths]
        wells = None if well is None else [well] * len(lengths)
        mu = self.estimator.mu(model_input["surface"], lengths, wells)
        return pd.DataFrame(
            {"mu_k": mu[:, 0], "mu_s": mu[:, 1], "warnings": ["; ".join(w) for w in notes]}
        )


def request_survey(params: dict[str, Any] | None) -> WellProfile | None:
    """The survey a request's params give (`serving` docstring), or None for the default one.

    Raises:
        InputError: one column without the other, or a survey `WellProfile` refuses.
    """
    md = list((params or {}).get("survey_md_m") or [])
    inc = list((params or {}).get("survey_inc_deg") or [])
    if not md and not inc:
        return None
    if len(md) != len(inc):
        raise InputError(
            f"params survey_md_m and survey_inc_deg must hold one value per station, got "
            f"{len(md)} depths and {len(inc)} inclinations"
        )
    return WellProfile("request", tuple(float(v) for v in md), tuple(float(v) for v in inc))


def survey_warnings(estimator: Estimator, length: float, well: WellProfile | None) -> list[str]:
    """What `drillpinn estimate` warns about L and the survey before reading the window: L
    outside the trained range, the survey outside the training wells' (or, without one, that
    the default was assumed). Raises `InputError` where `estimate` refuses."""
    envelope = estimator.envelope
    notes = check_length(length, envelope, well)
    if well is None:
        return notes + missing_survey_check(envelope, estimator.physics_inputs)
    return notes + survey_check(well, envelope, length, estimator.physics_inputs)[1]


class PairModel(mlflow.pyfunc.PythonModel):
    """pyfunc of the pair (`serving_pair`): the μ, interval and warnings `drillpinn estimate`
    gives on the estimator files, computed by the same functions in the same order, well by
    well; a window the command refuses (`plausibility.check_window`) is refused here too."""

    def load_context(self, context: Any) -> None:
        from pathlib import Path

        from drillpinn.estimate import LoadedModel, mu_source
        from drillpinn.intervals import PAIR
        from drillpinn.serving_pair import DUAL_FILE, PAIR_ARTIFACT

        path = Path(context.artifacts[PAIR_ARTIFACT]) / DUAL_FILE
        self.model = LoadedModel(Estimator.load(path), str(path), "file")
        self.source = mu_source(self.model, "pair")
        if self.source.name != PAIR:  # `log_pair` logs only a pair that resolves
            raise InputError(f"the pair model's files do not make a pair: {self.source.warnings}")

    def predict(self, context, model_input, params=None):
        from drillpinn import estimate as est
        from drillpinn.plausibility import check_window

        if isinstance(model_input, pd.DataFrame):
            model_input = {c: np.stack(model_input[c].to_numpy()) for c in model_input.columns}
        estimator = self.model.estimator
        envelope = estimator.envelope
        surface = np.asarray(model_input["surface"], dtype=np.float64)
        lengths = np.asarray(model_input["length_m"], dtype=np.float64)
        if surface.ndim != 3 or surface.shape[1:] != (estimator.seq_len, 2):
            raise InputError(
                f"surface must be (well, {estimator.seq_len}, 2) samples of ω_TD [rad/s] and "
                f"τ_m [N m], got {surface.shape}"
            )
        well = request_survey(params)
        t = np.linspace(0.0, estimator.duration, estimator.seq_len)
        rows = []
        for i, (samples, length) in enumerate(zip(surface, lengths, strict=True)):
            length = float(length)
            # as the command: L, the window, the survey, the window's plausibility, then μ
            notes = est.check_length(length, envelope, well)
            record = est.surface_record(t, samples[:, 0], samples[:, 1], source=f"well {i}")
            window = est.select_window(record, estimator.seq_len, estimator.duration)
            notes += window.warnings
            if well is None:
                notes += missing_survey_check(envelope, estimator.physics_inputs)
            else:
                notes += survey_check(well, envelope, length, estimator.physics_inputs)[1]
            notes += check_window(record, window, estimator, length, well)
            # the field at the bit on the training label times: what the interval's group reads
            e = est.estimate_window(estimator, window, length, n_depths=2, well=well)
            e = est.with_mu_source(self.source, e, window, length, well)
            flagged = bool(notes)
            interval, more = est.mu_interval(
                self.model, self.source, window, length, e, flagged, well=well
            )
            notes += [*self.source.warnings, *more, *est.result_warnings(e)]
            bounds = {}
            for c in ("mu_k", "mu_s"):
                lo, hi = (None, None) if interval is None else interval[c]
                bounds[f"{c}_lo"] = np.nan if lo is None else lo
                bounds[f"{c}_hi"] = np.nan if hi is None else hi
            rows.append(
                {
                    "mu_k": e.mu_k,
                    "mu_s": e.mu_s,
                    **bounds,
                    "group": "" if interval is None else interval["group"],
                    "mu_source": e.mu_source,
                    "warnings": "; ".join(notes),
                }
            )
        return pd.DataFrame(rows)
