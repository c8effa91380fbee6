"""DVC stage `simulate` (dvc.yaml); the work is drillpinn.pipeline.simulate."""

import sys

from drillpinn.pipeline.simulate import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
