"""DVC stage `simulate_suites` (dvc.yaml): the out-of-distribution test suites; the work is
drillpinn.pipeline.suites."""

import sys

from drillpinn.pipeline.suites import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
