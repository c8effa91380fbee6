"""DVC stage `calibrate` (dvc.yaml); the work is drillpinn.pipeline.calibrate."""

import sys

from drillpinn.pipeline.calibrate import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
