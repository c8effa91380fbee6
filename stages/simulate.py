"""DVC stage `simulate`: params.yaml `simulate` section → the dataset in data/sim/."""

import sys

from drillpinn.pipeline import stage_script

if __name__ == "__main__":
    sys.exit(stage_script("simulate", sys.argv[1:]))
