"""`drillpinn ablate`: the physics ablation of the dual PINN (drillpinn.pipeline.ablation),
scored on the validation wells into reports/ablation/."""

from __future__ import annotations

import argparse
from pathlib import Path

from drillpinn.argtypes import positive_int
from drillpinn.errors import InputError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "ablate",
        help="the physics ablation: default vs no physics vs detached vs parameter net alone",
        description="Train the dual PINN in each ablation variant (src/drillpinn/pipeline/"
        "ablation.py) on the train wells of data/sim + data/split, for --epochs epochs and "
        "--seeds training seeds, score each on the validation wells (never the test wells) and "
        "write reports/ablation/ablation.json, ablation.md and ablation.png. Finished runs "
        "with the same fingerprint are reused.",
    )
    p.add_argument("--epochs", type=positive_int, default=20, help="default: %(default)s")
    p.add_argument("--seeds", type=positive_int, default=2, help="default: %(default)s")
    p.add_argument(
        "--variants",
        nargs="+",
        metavar="NAME",
        help="default: all (default, no_physics, coupled, detached, param_net_only)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Check the variants and params.yaml, run the ablation, print its table."""
    import os

    from drillpinn import tracking
    from drillpinn.config import load_params
    from drillpinn.paths import ABLATION_DIR, DATA_DIR, PARAMS_FILE, SPLIT_DIR
    from drillpinn.pipeline.ablation import VARIANTS, ablate
    from drillpinn.tracking_check import check_tracking_uri

    variants = tuple(args.variants or VARIANTS)
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        raise InputError(f"unknown variant {unknown[0]!r}; allowed: {', '.join(VARIANTS)}")
    work = Path.cwd()
    params = load_params(work / PARAMS_FILE)
    root = tracking.project_root(work)
    uri = tracking.tracking_uri(root, os.environ.get("MLFLOW_TRACKING_URI"))
    check_tracking_uri(uri)
    tracking.configure(uri, root)
    with tracking.tracked_run("ablation", params={"epochs": args.epochs, "seeds": args.seeds}):
        ablate(
            params,
            work / DATA_DIR,
            work / SPLIT_DIR,
            work / ABLATION_DIR,
            uri,
            args.epochs,
            args.seeds,
            variants,
        )
    print((work / ABLATION_DIR / "ablation.md").read_text())
    return 0
