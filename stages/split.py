"""DVC stage `split` (dvc.yaml); the work is drillpinn.pipeline.split."""

import sys

from drillpinn.pipeline.split import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
