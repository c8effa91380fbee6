"""DVC stage `validate` (dvc.yaml): refuse bad params before any stage removes its outputs;
the work is drillpinn.pipeline.validate."""

import sys

from drillpinn.pipeline.validate import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
