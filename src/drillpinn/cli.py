"""The `drillpinn` command.

Each subcommand is one `_register_<name>(subparsers)` function that declares its arguments and
sets `run=<function(args) -> exit code>`; adding a command means writing that function and
listing it in `COMMANDS`. Only argparse and the standard library are imported at module level:
numba, matplotlib, pandas and torch load inside the command that needs them, so `--help`
answers at once.

Exit status: 0 success, 2 invalid input (nothing written), 1 the computation itself failed
(e.g. the simulation diverged; nothing written).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from drillpinn import __version__
from drillpinn.argtypes import (
    EXIT_FAILED,
    EXIT_INPUT,
    CommandFailed,
)
from drillpinn.argtypes import Parser as _Parser
from drillpinn.argtypes import depth_count as _depth_count
from drillpinn.argtypes import finite_positive as _finite_positive
from drillpinn.argtypes import positive_int as _positive_int
from drillpinn.errors import InputError
from drillpinn.sim.params import VARIANTS  # pure Python, cheap

DEFAULT_MODEL = "models/dual_pinn.estimator"
MAX_FIELD_BYTES = 4e9  # fields this large are a typo in --duration or --field-dt, not a plan


def _register_tune(subparsers: argparse._SubParsersAction) -> None:
    from drillpinn.pipeline.tune import register

    register(subparsers)


# ---------------------------------------------------------------------------------------------
# simulate


def _register_simulate(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="simulate one well and write its surface signals and state fields (.npz)",
        description=(
            "Simulate one well of the Aarsnes-Shor torsional drill-string model from rest, "
            "with the PI top drive following the RPM target, and write an .npz holding the "
            "100-Hz surface signals (t, omega_td [rad/s], tau_m [N m]) and the fields "
            "omega, tau (t_field, x) at every cell node. See docs/simulator.md."
        ),
    )
    p.add_argument(
        "--length",
        "-L",
        type=_finite_positive,
        required=True,
        metavar="M",
        help="measured depth of the string L [m], longer than the 230-m BHA",
    )
    p.add_argument(
        "--mu-s",
        type=_finite_positive,
        required=True,
        metavar="MU",
        help="static friction coefficient μs (> 0)",
    )
    p.add_argument(
        "--mu-k",
        type=_finite_positive,
        required=True,
        metavar="MU",
        help="kinetic friction coefficient μk (> 0, at most μs)",
    )
    p.add_argument(
        "--rpm",
        type=_finite_positive,
        default=60.0,
        help="top-drive speed target [RPM] (default: %(default)g)",
    )
    p.add_argument(
        "--duration",
        type=_finite_positive,
        default=100.0,
        metavar="S",
        help="simulated time [s], a multiple of 0.01 s (default: %(default)g)",
    )
    p.add_argument(
        "--well",
        default="wellB",
        metavar="NAME|CSV",
        help="inclination profile: 'wellB' (default) or a survey CSV with columns md_m, inc_deg",
    )
    p.add_argument(
        "--variant",
        choices=VARIANTS,
        default="reference",
        help="'reference' reproduces the public Matlab code, quirks included; "
        "'corrected' fixes every quirk (default: %(default)s)",
    )
    p.add_argument(
        "--field-dt",
        type=_finite_positive,
        default=0.1,
        metavar="S",
        help="time between stored ω, τ fields [s], a multiple of 0.01 s (default: %(default)g)",
    )
    p.add_argument(
        "--out",
        "-o",
        type=Path,
        required=True,
        metavar="RUN.npz",
        help="output archive (.npz), replaced atomically",
    )
    p.add_argument(
        "--plot", type=Path, metavar="RUN.png", help="also draw the run (.png, .pdf or .svg)"
    )
    p.set_defaults(run=run_simulate)


def run_simulate(args: argparse.Namespace) -> int:
    """Validate every input, simulate, then write the .npz (and the plot)."""
    import dataclasses
    import json

    import numpy as np

    from drillpinn import io
    from drillpinn.sim.grid import build_grid
    from drillpinn.sim.params import StringParams
    from drillpinn.sim.simulate import SimulationDiverged, simulate, steps_for, validate_wells
    from drillpinn.sim.well import resolve_well

    # --- validation, all of it before any work ----------------------------------------------
    if args.mu_k > args.mu_s:
        raise InputError(
            f"--mu-k {args.mu_k:g} exceeds --mu-s {args.mu_s:g}; kinetic friction must not "
            "exceed static friction"
        )
    if args.out.suffix.lower() != ".npz":
        raise InputError(f"--out {str(args.out)!r} must end in .npz")
    io.check_writable(args.out)
    if args.plot is not None:
        from drillpinn.plotting import check_format

        check_format(args.plot)  # a .png/.pdf/.svg suffix also keeps it apart from --out
        io.check_writable(args.plot)
    params = StringParams.for_variant(args.variant)
    well = resolve_well(args.well)
    dt_out = params.numerics.dt_out
    n_steps = steps_for(args.duration, dt_out)
    field_stride = round(args.field_dt / dt_out)
    if field_stride < 1 or not math.isclose(field_stride * dt_out, args.field_dt, rel_tol=1e-9):
        raise InputError(f"--field-dt {args.field_dt:g} must be a multiple of {dt_out:g} s")
    t_field = np.arange(0, n_steps, field_stride) * dt_out
    field_bytes = 2 * t_field.size * params.numerics.n_cells * 4  # ω and τ, float32
    if field_bytes > MAX_FIELD_BYTES:
        raise InputError(
            f"--duration {args.duration:g} with --field-dt {args.field_dt:g} would store "
            f"{field_bytes / 1e9:.1f} GB of fields (limit {MAX_FIELD_BYTES / 1e9:g} GB); "
            "raise --field-dt"
        )
    grid = build_grid(params, args.length, well)
    validate_wells(
        *(np.array([v]) for v in (args.length, args.mu_s, args.mu_k, args.rpm, args.duration))
    )

    # --- work -------------------------------------------------------------------------------
    try:
        result = simulate(
            params,
            well,
            args.length,
            args.mu_s,
            args.mu_k,
            args.rpm,
            args.duration,
            t_field=t_field,
        )
    except SimulationDiverged as err:
        raise CommandFailed(str(err)) from err
    run = {
        "t": result.t,
        "omega_td": result.omega_td[0],
        "tau_m": result.tau_m[0],
        "omega_sp": result.omega_sp[0],
        "x": result.x[0],
        "t_field": result.t_field,
        "omega": result.omega[0],
        "tau": result.tau[0],
        "theta": grid.theta,
        "fs": args.mu_s * grid.fs_unit,
        "n_sub": np.int64(grid.n_sub),
        "L": np.float64(args.length),
        "mu_s": np.float64(args.mu_s),
        "mu_k": np.float64(args.mu_k),
        "rpm": np.float64(args.rpm),
        "duration": np.float64(args.duration),
        "omega_c": np.float64(params.omega_c),
        "variant": np.str_(args.variant),
        "well": np.str_(well.name),
        "well_md": np.asarray(well.md, dtype=float),
        "well_inclination_deg": np.asarray(well.inclination_deg, dtype=float),
        "params_json": np.str_(json.dumps(dataclasses.asdict(params), sort_keys=True)),
        "drillpinn_version": np.str_(__version__),
    }
    if args.plot is not None:
        # Render in memory first: a plotting failure must not leave the .npz without its plot.
        from drillpinn.plotting import figure_bytes, figure_run

        fig = figure_run(
            t=run["t"],
            omega_td=run["omega_td"],
            tau_m=run["tau_m"],
            t_field=run["t_field"],
            x=run["x"],
            omega=run["omega"],
            length=args.length,
            mu_s=args.mu_s,
            mu_k=args.mu_k,
            rpm=args.rpm,
            variant=args.variant,
            well=well.name,
            omega_sp=run["omega_sp"],
            bha_top=grid.lp,
        )
        image = figure_bytes(fig, args.plot)
    io.save_npz(args.out, run)
    print(f"wrote {args.out}", file=sys.stderr)
    if args.plot is not None:
        io.write_bytes(args.plot, image)
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0


# ---------------------------------------------------------------------------------------------
# estimate

ESTIMATE_EPILOG = """\
input CSV (one row per sample, header names case-insensitive, no other columns):
  time    t_s or time_s                  [s], strictly increasing
  speed   omega_td_rad_per_s or rpm      top-drive (surface) speed
  torque  tau_m_Nm or tau_m_kNm          motor torque
Any sampling rate of at least 1 Hz. The last window of the model's duration (100 s by default)
is resampled by linear interpolation onto the grid the model was trained on (2001 samples,
20 Hz); a shorter record is refused. See docs/estimate.md.

--model takes a weights-only .estimator file (models/dual_pinn.estimator, written by the train
stage) or an MLflow model URI: models:/drillpinn-dual-pinn@latest (the newest registered
version) or runs:/<run id>/estimator, resolved against MLFLOW_TRACKING_URI or the project's
sqlite:///<root>/mlflow.db. Pickles and checkpoints (.ckpt) are refused unread.

outputs: --out JSON with mu_k, mu_s, what a driller reads (driller: bit RPM, stuck fraction,
severity index, peak torque), the window, resampling and model used (also printed on stdout);
--state-out .npz with t [s], x [m], omega (t, x) [rad/s], tau (t, x) [N m], omega_last (x,),
tau_last (x,); --plot the surface signals, the bit speed against the surface speed and the
profiles at the last time.
Every output is checked before any work and written atomically.
"""


def _register_estimate(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "estimate",
        help="estimate friction (μk, μs) and the downhole state ω, τ from a surface CSV",
        description=(
            "Estimate the kinetic and static friction coefficients (μk, μs) and the distributed\n"
            "state ω(t, x), τ(t, x) along the string from measured top-drive speed and motor\n"
            "torque, with the trained dual PINN."
        ),
        epilog=ESTIMATE_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--input", "-i", type=Path, required=True, metavar="SURFACE.csv", help="surface signals"
    )
    p.add_argument(
        "--length",
        "-L",
        type=_finite_positive,
        required=True,
        metavar="M",
        help="measured depth of the string L [m], longer than the 230-m BHA and within the survey",
    )
    p.add_argument(
        "--model",
        "-m",
        default=DEFAULT_MODEL,
        metavar="FILE|URI",
        help="dual PINN estimator file or MLflow model URI (default: %(default)s, from "
        "`dvc repro`, else the trained default shipped with the package); pickles and "
        "checkpoints are refused",
    )
    p.add_argument("--out", "-o", type=Path, metavar="EST.json", help="write the estimate (JSON)")
    p.add_argument(
        "--state-out", type=Path, metavar="STATE.npz", help="write ω, τ along the string (.npz)"
    )
    p.add_argument(
        "--plot", type=Path, metavar="EST.png", help="draw the estimate (.png, .pdf or .svg)"
    )
    p.add_argument(
        "--n-depths",
        type=_depth_count,
        default=100,
        metavar="N",
        help="depths of the state grid, 0 … L (default: %(default)s)",
    )
    p.set_defaults(run=run_estimate)


def run_estimate(args: argparse.Namespace) -> int:
    """Validate every input, estimate, then write the JSON, the npz and the plot."""
    return _estimate(args)


def _estimate(args: argparse.Namespace) -> int:
    import json
    import os

    from drillpinn import estimate as est
    from drillpinn import io, tracking

    # --- validation, all of it before any work ----------------------------------------------
    outputs = [(args.out, ".json", "--out"), (args.state_out, ".npz", "--state-out")]
    for path, suffix, flag in outputs:
        if path is not None and path.suffix.lower() != suffix:
            raise InputError(f"{flag} {str(path)!r} must end in {suffix}")
    if args.plot is not None:
        from drillpinn.plotting import check_format

        check_format(args.plot)
    given = [(p, f) for p, _, f in outputs if p is not None]
    if args.plot is not None:
        given.append((args.plot, "--plot"))
    seen = {args.input.resolve(): "--input"}
    for path, flag in given:
        key = path.resolve()
        if key in seen:
            raise InputError(f"{flag} {str(path)!r} is the same file as {seen[key]}")
        seen[key] = flag
        io.check_writable(path)
    record = est.read_surface_csv(args.input)
    uri = None
    if est.is_model_uri(args.model):
        uri = tracking.tracking_uri(
            tracking.project_root(Path.cwd()), os.environ.get("MLFLOW_TRACKING_URI")
        )
    elif args.model == DEFAULT_MODEL and not Path(args.model).is_file():
        from drillpinn.shipped import ESTIMATOR

        if ESTIMATOR.is_file():  # no model of this project: the trained default that ships
            args.model = str(ESTIMATOR)
            print(
                f"no {DEFAULT_MODEL} here: using the trained default shipped with drillpinn "
                f"({ESTIMATOR})",
                file=sys.stderr,
            )
    if uri is None and Path(args.model).is_dir():
        raise InputError(
            f"model {args.model!r} is a directory; pass its .estimator file (e.g. "
            "models/dual_pinn.estimator)"
        )
    if uri is None and not Path(args.model).is_file():
        raise InputError(
            f"model file {args.model!r} does not exist; train one with `dvc repro train` or "
            "pass --model PATH or an MLflow URI such as models:/drillpinn-dual-pinn@latest"
        )
    model = est.load_model(args.model, tracking_uri=uri)
    estimator = model.estimator
    envelope = estimator.envelope
    warnings = est.check_length(args.length, envelope)
    window = est.select_window(record, estimator.seq_len, estimator.duration)
    warnings += window.warnings
    from drillpinn.plausibility import check_window  # refuses garbage before any network runs

    warnings += check_window(record, window, estimator, args.length)

    # --- work -------------------------------------------------------------------------------
    result = est.estimate_window(estimator, window, args.length, args.n_depths)
    warnings += est.result_warnings(result)
    for message in warnings:
        print(f"drillpinn: warning: {message}", file=sys.stderr)
    doc = est.summary(
        result,
        input_file=str(args.input),
        record=record,
        window=window,
        model=model,
        length=args.length,
        envelope=envelope,
        warnings=warnings,
        state_out=None if args.state_out is None else str(args.state_out),
    )
    if args.plot is not None:
        # Render in memory first: a plotting failure must not leave outputs without the plot.
        from drillpinn.plotting import figure_bytes, figure_estimate

        image = figure_bytes(
            figure_estimate(
                record=record,
                window=window,
                estimate=result,
                length=args.length,
                bha_length=envelope.bha_length,
                model=Path(args.model).name if model.kind == "file" else args.model,
            ),
            args.plot,
        )
    if args.out is not None:
        io.write_json(args.out, doc)
    if args.state_out is not None:
        io.save_npz(args.state_out, result.arrays())
    if args.plot is not None:
        io.write_bytes(args.plot, image)
    for path, _ in given:
        print(f"wrote {path}", file=sys.stderr)
    print(json.dumps(doc, indent=2, sort_keys=True))
    return 0


# ---------------------------------------------------------------------------------------------
# pipeline stages outside DVC: split, train, evaluate (same code as stages/*.py)


def _register_stages(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "split", help="split data/sim into train/validation wells (the `split` stage, no DVC)"
    )
    p.set_defaults(run=lambda args: _run_stage("split"))
    p = subparsers.add_parser(
        "train",
        help="train the dual PINN and the CNN (the `train` stage, no DVC)",
        description="Train both estimators on data/sim + data/split of the current directory "
        "with params.yaml. An interrupted run continues from models/<estimator>/latest.ckpt.",
    )
    p.add_argument(
        "--resume",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="continue an interrupted run from its last checkpoint (default: yes)",
    )
    p.set_defaults(run=lambda args: _run_stage("train", resume=args.resume))
    p = subparsers.add_parser(
        "evaluate",
        help="compare the estimators on the validation wells (the `evaluate` stage, no DVC)",
        description="Without --seeds: evaluate models/ into reports/. With --seeds N: train "
        "both estimators N times (seeds train.seed … train.seed+N−1; a seed already trained "
        "with the same config and data is only re-evaluated) and report the headline metrics "
        "as mean ± std in reports/seeds/ (seeds.json, seeds.md, seeds.png).",
    )
    p.add_argument(
        "--seeds", type=_positive_int, metavar="N", help="train and evaluate N times and aggregate"
    )
    p.set_defaults(run=run_evaluate_cmd)


def _run_stage(stage: str, resume: bool = True) -> int:
    import os

    from drillpinn.pipeline.run import run_stage

    metrics = run_stage(stage, Path.cwd(), os.environ.get("MLFLOW_TRACKING_URI"), resume=resume)
    for key, value in sorted(metrics.items()):
        print(f"  {key}: {value}")
    return 0


def run_evaluate_cmd(args: argparse.Namespace) -> int:
    if args.seeds is None:
        return _run_stage("evaluate")
    import os

    from drillpinn import tracking
    from drillpinn.config import load_params
    from drillpinn.paths import DATA_DIR, REPORTS_DIR, SPLIT_DIR, TEST_DIR
    from drillpinn.pipeline.seeds import evaluate_seeds, format_summary

    work = Path.cwd()
    params = load_params(work / "params.yaml")
    root = tracking.project_root(work)
    uri = tracking.tracking_uri(root, os.environ.get("MLFLOW_TRACKING_URI"))
    tracking.configure(uri, root)
    with tracking.tracked_run("evaluate/seeds", params={"seeds": args.seeds}):
        summary = evaluate_seeds(
            params,
            args.seeds,
            work / DATA_DIR,
            work / TEST_DIR,
            work / SPLIT_DIR,
            work / REPORTS_DIR / "seeds",
            uri,
        )
    print(format_summary(summary))
    return 0


def _register_ablate(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "ablate",
        help="the physics ablation: default vs no physics vs detached vs parameter net alone",
        description="Train the dual PINN in each ablation variant (src/drillpinn/pipeline/"
        "ablation.py) on the train wells of data/sim + data/split, for --epochs epochs and "
        "--seeds training seeds, score each on the validation wells (never the test wells) and "
        "write reports/ablation/ablation.json, ablation.md and ablation.png. Finished runs "
        "with the same fingerprint are reused.",
    )
    p.add_argument("--epochs", type=_positive_int, default=20, help="default: %(default)s")
    p.add_argument("--seeds", type=_positive_int, default=2, help="default: %(default)s")
    p.add_argument(
        "--variants",
        nargs="+",
        metavar="NAME",
        help="default: all (default, no_physics, coupled, detached, param_net_only)",
    )
    p.set_defaults(run=run_ablate)


def run_ablate(args: argparse.Namespace) -> int:
    import os

    from drillpinn import tracking
    from drillpinn.config import load_params
    from drillpinn.paths import ABLATION_DIR, DATA_DIR, PARAMS_FILE, SPLIT_DIR
    from drillpinn.pipeline.ablation import VARIANTS, ablate

    variants = tuple(args.variants or VARIANTS)
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        raise InputError(f"unknown variant {unknown[0]!r}; allowed: {', '.join(VARIANTS)}")
    work = Path.cwd()
    params = load_params(work / PARAMS_FILE)
    root = tracking.project_root(work)
    uri = tracking.tracking_uri(root, os.environ.get("MLFLOW_TRACKING_URI"))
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


# ---------------------------------------------------------------------------------------------

COMMANDS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (
    _register_simulate,
    _register_stages,
    _register_estimate,
    _register_tune,
    _register_ablate,
)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="drillpinn",
        description="Aarsnes-Shor torsional drill-string simulator and physics-informed "
        "estimators of friction and downhole state.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(
        title="commands",
        dest="command",
        required=True,
        metavar="COMMAND",
        parser_class=_Parser,
    )
    for register in COMMANDS:
        register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except InputError as err:  # ConfigError is one; any other exception is a bug: traceback
        print(f"drillpinn: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    except CommandFailed as err:
        print(f"drillpinn: error: {err}", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
