"""`drillpinn tune`: one worker of the Optuna study. Its options and work are the `tune`
stage's (drillpinn.pipeline.tune), so that `stages/tune.py` accepts the same ones."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    from drillpinn.pipeline.tune import register as register_tune

    register_tune(subparsers)
