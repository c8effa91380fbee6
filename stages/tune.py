"""DVC stage `tune`: data/sim + data/split → reports/tuning/best_params.yaml and trials.csv.

One worker of the Optuna study described by the `tune` section (docs/tuning.md). The study lives
in `reports/tuning/study.journal` at the project root (through a `dvc exp run --queue` copy
too): persisted and git-ignored, not a DVC out, so rerunning the stage (`dvc repro -f tune`, or
after a params change) continues the study; `--storage URL` puts it in a database instead, and
any number of these scripts (or `drillpinn tune`) started on one storage share the study.
The outputs describe the whole study; train reads best_params.yaml only with `train.use_tuned`.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from drillpinn.config import ConfigError, load_params


def _positive(kind):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not value > 0:
            raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
        return value

    return parse


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--storage", help="journal file or database URL (default: reports/tuning/study.journal)"
    )
    parser.add_argument("--study-name", help="default: tune.study_name")
    parser.add_argument(
        "--n-trials", type=_positive(int), help="trials this worker runs (tune.n_trials)"
    )
    parser.add_argument("--timeout", type=_positive(float), help="start no trial after S seconds")
    parser.add_argument(
        "--heartbeat",
        type=_positive(int),
        default=60,
        help="seconds between a trial's heartbeats; a "
        "trial silent for 3x this long is failed (its worker died) (default: %(default)s)",
    )
    args = parser.parse_args(argv)
    work = Path.cwd()
    try:
        params = load_params(work / "params.yaml")
    except ConfigError as err:
        print(f"tune: {err}", file=sys.stderr)
        return 2
    from drillpinn.tuning.study import NoCompletedTrial, summary, tune_project

    try:
        result, written = tune_project(
            work,
            params,
            os.environ.get("MLFLOW_TRACKING_URI"),
            args.storage,
            args.study_name,
            args.n_trials,
            args.timeout,
            args.heartbeat,
        )
    except (ValueError, FileNotFoundError) as err:
        print(f"tune: error: {err}", file=sys.stderr)
        return 2
    except NoCompletedTrial as err:  # every trial so far was pruned or failed
        print(f"tune: error: {err}", file=sys.stderr)
        return 1
    for key, value in summary(result.study).items():
        print(f"  {key}: {value:.6g}")
    print("wrote " + ", ".join(str(p.relative_to(work)) for p in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
