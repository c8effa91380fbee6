"""DVC stage `simulate_calibration` (dvc.yaml): the μ intervals' calibration wells; the work
is drillpinn.pipeline.simulate."""

import sys

from drillpinn.pipeline.simulate import main_calibration

if __name__ == "__main__":
    sys.exit(main_calibration(sys.argv[1:]))
