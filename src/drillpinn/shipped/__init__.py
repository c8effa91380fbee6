"""The trained default that ships with the package (design.md decision 18).

`dual_pinn.estimator` is the dual PINN of the default pipeline in the weights-only estimator
format (a few hundred kB): the train stage writes it as a DVC output (`cache: false`, so git
tracks it and a fresh clone has it), and `drillpinn estimate` falls back to it when the
working directory has no `models/dual_pinn.estimator` of its own. A user's `dvc repro` on
other params replaces it with their model; `git checkout -- src/drillpinn/shipped` restores
the default.
"""

from pathlib import Path

ESTIMATOR = Path(__file__).resolve().parent / "dual_pinn.estimator"  # as installed
PROJECT_PATH = Path("src/drillpinn/shipped/dual_pinn.estimator")  # the train stage's output
