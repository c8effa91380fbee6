"""`python -m drillpinn.cli`: the `drillpinn` command."""

import sys

from drillpinn.cli import main

sys.exit(main())
