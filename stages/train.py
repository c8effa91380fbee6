"""DVC stage `train` (dvc.yaml); the work is drillpinn.pipeline.train."""

import sys

from drillpinn.pipeline.train import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
