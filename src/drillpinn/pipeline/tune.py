"""Stage `tune` and `drillpinn tune`: one worker of the Optuna study (docs/tuning.md).

Trials train on the train wells and are scored on the validation wells (data/sim + data/split);
the test wells (data/test) are never read here.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drillpinn.argtypes import CommandFailed, Parser, exit_status, finite_positive, positive_int


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "tune",
        help="run one worker of the Optuna sweep over loss weights and architecture",
        description=(
            "Run trials of the Optuna study that the `tune` section of params.yaml describes, "
            "on data/sim and data/split of the current directory, each trial a nested MLflow "
            "run; then write reports/tuning/best_params.yaml and trials.csv for the whole "
            "study. Workers started on one storage share the study and a rerun continues it. "
            "See docs/tuning.md."
        ),
    )
    p.add_argument(
        "--n-trials",
        type=positive_int,
        metavar="N",
        help="trials this worker runs (default: tune.n_trials)",
    )
    p.add_argument(
        "--storage",
        metavar="FILE|URL",
        help="journal file, or a database URL such as sqlite:///optuna.db or "
        "postgresql://user:pw@host/db (default: reports/tuning/study.journal at the project root)",
    )
    p.add_argument("--study-name", metavar="NAME", help="default: tune.study_name")
    p.add_argument(
        "--timeout", type=finite_positive, metavar="S", help="start no trial after S seconds"
    )
    p.add_argument(
        "--heartbeat",
        type=positive_int,
        default=60,
        metavar="S",
        help="seconds between a running trial's heartbeats; a trial silent for 3 x S is "
        "failed as its worker's (default: %(default)s)",
    )
    p.add_argument("--params", type=Path, default=Path("params.yaml"), help="default: %(default)s")
    p.set_defaults(run=run_tune)


def run_tune(args: argparse.Namespace) -> int:
    """Load and validate params.yaml, run the worker, write the results."""
    import os

    from drillpinn.config import load_params
    from drillpinn.tuning.study import NoCompletedTrial, summary, tune_project

    params = load_params(args.params)
    try:
        result, written = tune_project(
            Path.cwd(),
            params,
            os.environ.get("MLFLOW_TRACKING_URI"),
            args.storage,
            args.study_name,
            args.n_trials,
            args.timeout,
            args.heartbeat,
        )
    except NoCompletedTrial as err:
        raise CommandFailed(str(err)) from err
    for key, value in summary(result.study).items():
        print(f"  {key}: {value:.6g}")
    for path in written:
        print(f"wrote {path}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    """`stages/tune.py`: the same options and behaviour as `drillpinn tune`."""
    parser = Parser(prog="stages/tune.py")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    register(sub)
    args = parser.parse_args(["tune", *(sys.argv[1:] if argv is None else argv)])
    return exit_status("tune", lambda: args.run(args))
