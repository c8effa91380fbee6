"""Which process of a distributed (DDP) training run this is.

Lightning's `ddp` strategy starts the other ranks by running the same command again with
`LOCAL_RANK` (and, across machines, `NODE_RANK`) set; `torchrun` sets `RANK` for every process.
So every rank runs the whole stage, and only rank 0 may write outputs or MLflow runs. This is
known from the environment before any Trainer exists, which is when the stage opens its run.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

RANK_VARIABLES = ("RANK", "LOCAL_RANK", "NODE_RANK")


def is_rank_zero(environ: Mapping[str, str] | None = None) -> bool:
    """True unless a rank variable of `environ` (default `os.environ`) names another rank than 0.

    Raises ValueError for a rank variable that is not a non-negative integer.
    """
    env = os.environ if environ is None else environ
    for key in RANK_VARIABLES:
        value = env.get(key)
        if value is None:
            continue
        if not value.strip().isdigit():
            raise ValueError(f"{key}={value!r} is not a process rank (a non-negative integer)")
        if int(value) != 0:
            return False
    return True
