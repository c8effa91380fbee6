"""DVC stage `split`: data/sim/ → data/split/ (indices and train-only normalisation stats)."""

import sys

from drillpinn.pipeline import stage_script

if __name__ == "__main__":
    sys.exit(stage_script("split", sys.argv[1:]))
