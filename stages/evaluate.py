"""DVC stage `evaluate` (dvc.yaml); the work is drillpinn.pipeline.evaluate."""

import sys

from drillpinn.pipeline.evaluate import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
