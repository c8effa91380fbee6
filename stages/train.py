"""DVC stage `train`: data/sim + data/split → models/ (dual PINN and CNN checkpoints).

A killed run is resumed from models/<estimator>/latest.ckpt by the next `dvc repro` (the outs are
`persist: true`); `--no-resume` starts afresh."""

import sys

from drillpinn.pipeline import stage_script

if __name__ == "__main__":
    sys.exit(stage_script("train", sys.argv[1:]))
