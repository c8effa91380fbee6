"""DVC stage `tune`: data/sim + data/split → reports/tuning/best_params.yaml and trials.csv.

One worker of the Optuna study described by the `tune` section (docs/tuning.md). The study lives
in `reports/tuning/study.journal` at the project root (through a `dvc exp run --queue` copy
too): persisted and git-ignored, not a DVC out, so rerunning the stage (`dvc repro -f tune`, or
after a params change) continues the study; `--storage URL` puts it in a database instead, and
any number of these scripts (or `drillpinn tune`) started on one storage share the study.
The outputs describe the whole study; train reads best_params.yaml only with `train.use_tuned`.
"""

import sys

from drillpinn import cli


def main(argv: list[str] | None = None) -> int:
    """Same options and behaviour as `drillpinn tune` (--n-trials, --storage, --study-name, …)."""
    return cli.main(["tune", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
