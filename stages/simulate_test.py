"""DVC stage `simulate_test` (dvc.yaml): the held-out test wells; the work is
drillpinn.pipeline.simulate."""

import sys

from drillpinn.pipeline.simulate import main_test

if __name__ == "__main__":
    sys.exit(main_test(sys.argv[1:]))
