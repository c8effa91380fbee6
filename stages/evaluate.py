"""DVC stage `evaluate`: data + models → reports/ (metrics.json, figures, report.md)."""

import sys

from drillpinn.pipeline import stage_script

if __name__ == "__main__":
    sys.exit(stage_script("evaluate", sys.argv[1:]))
