"""DVC stage `tune` (dvc.yaml): one worker of the Optuna study described by the `tune` section
(docs/tuning.md); the work is drillpinn.pipeline.tune.

The study lives in `reports/tuning/study.journal` at the project root (through a `dvc exp run
--queue` copy too): persisted and git-ignored, not a DVC out, so rerunning the stage continues
the study; `--storage URL` puts it in a database instead, and any number of these scripts (or
`drillpinn tune`) started on one storage share the study. train reads best_params.yaml only
with `train.use_tuned`.
"""

import sys

from drillpinn.pipeline.tune import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
