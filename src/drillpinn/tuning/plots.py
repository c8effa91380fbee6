"""The sweep's figures: the optimisation history and the parameter importances.

Drawn by Optuna's visualisation module (matplotlib backend) and written as PNGs beside
trials.csv in reports/tuning/ and as artifacts (`plots/`) of the study's MLflow parent run. For
the live view of a running sweep, `optuna-dashboard <storage>` reads the same study
(docs/tuning.md). Importances are PED-ANOVA's (Optuna's; deterministic, no scikit-learn) over
the parameters that every completed trial drew, so the loss weights, which trials with adaptive
balancing do not draw, appear only while no such trial has completed.
"""

from __future__ import annotations

import io
from pathlib import Path

import optuna
from optuna.trial import TrialState

from drillpinn import files

HISTORY_FILE = "optimization_history.png"
IMPORTANCE_FILE = "param_importances.png"
ARTIFACT_DIR = "plots"
MIN_TRIALS_FOR_IMPORTANCE = 2  # Optuna compares completed trials; one has nothing to compare


def _png(ax) -> bytes:
    """The PNG of the figure of `ax` (closed afterwards: Optuna draws through pyplot)."""
    import matplotlib.pyplot as plt

    fig = ax.figure
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    return buf.getvalue()


def write_plots(study: optuna.Study, out_dir: Path) -> list[Path]:
    """The optimisation history (at least one completed trial) and the parameter importances
    (at least `MIN_TRIALS_FOR_IMPORTANCE`) of `study` as PNGs in `out_dir`; the files written.
    """
    import matplotlib

    matplotlib.use("Agg")  # no display on workers and CI; Optuna's functions use pyplot
    from optuna.visualization import matplotlib as vis

    done = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
    figures = {}
    if done:
        figures[HISTORY_FILE] = vis.plot_optimization_history(study, target_name="val/score")
    if len(done) >= MIN_TRIALS_FOR_IMPORTANCE:
        figures[IMPORTANCE_FILE] = vis.plot_param_importances(
            study,
            evaluator=optuna.importance.PedAnovaImportanceEvaluator(),
            target_name="val/score",
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, ax in figures.items():
        files.write_bytes(out_dir / name, _png(ax))
        written.append(out_dir / name)
    return written


def log_plots(uri: str, run_id: str, paths: list[Path]) -> None:
    """Attach `paths` to MLflow run `run_id` (the study's parent run) under `plots/`."""
    import mlflow

    client = mlflow.MlflowClient(uri)
    for path in paths:
        client.log_artifact(run_id, str(path), artifact_path=ARTIFACT_DIR)
