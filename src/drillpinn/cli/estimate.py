"""`drillpinn estimate`: friction (μk, μs) and the downhole state from a surface CSV, with the
trained dual PINN (the work is drillpinn.estimate). Every input is checked before any work."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drillpinn.argtypes import depth_count, finite_positive, whole_number
from drillpinn.errors import InputError

DEFAULT_MODEL = "models/dual_pinn.estimator"
# restated from drillpinn.estimate_filter (not imported here: `--help` loads no numpy);
# a test keeps them equal
METHODS = ("network", "assimilation", "hybrid")
MU_FROM = ("pair", "dual_pinn")
FILTER_METHODS = ("assimilation", "hybrid")
PRIOR_REL_STD = (0.03, 0.11)
DEFAULT_MEMBERS = 32

ESTIMATE_EPILOG = """\
input CSV (one row per sample, header names case-insensitive, no other columns):
  time    t_s or time_s                  [s], strictly increasing
  speed   omega_td_rad_per_s or rpm      top-drive (surface) speed
  torque  tau_m_Nm or tau_m_kNm          motor torque
Any sampling rate of at least 1 Hz. The last window of the model's duration (100 s by default)
is resampled by linear interpolation onto the grid the model was trained on (2001 samples,
20 Hz); a shorter record is refused. See docs/estimate.md.

--model takes a weights-only .estimator file (models/dual_pinn.estimator, written by the train
stage) or an MLflow model URI: models:/drillpinn-pair@latest (the registered pair: the dual
PINN, the CNN and their calibration, as the files give them), models:/drillpinn-dual-pinn@latest
(the dual PINN alone: its own μ, no interval) or runs:/<run id>/estimator, resolved against
MLFLOW_TRACKING_URI or the project's sqlite:///<root>/mlflow.db. Pickles and checkpoints
(.ckpt) are refused unread.

μ (--method network): by default the pair's, the geometric mean of the dual PINN's and the
CNN's (the cnn.estimator beside --model, named by its calibration; docs/ensemble.md), with its
calibrated 90 % interval; each network's own μ is in the JSON's members, and mu_source says
whose μ it is (the dual PINN's alone, with a warning, when the CNN or its calibration is
missing; --mu-from dual_pinn asks for it).

outputs: --out JSON with mu_k, mu_s, what a driller reads (driller: bit RPM, stuck fraction,
severity index, peak torque), the window, resampling and model used (also printed on stdout);
--state-out .npz with t [s], x [m], omega (t, x) [rad/s], tau (t, x) [N m], omega_last (x,),
tau_last (x,); --plot the surface signals, the bit speed against the surface speed and the
profiles at the last time.
Every output is checked before any work and written atomically.

--method (docs/estimate.md): network (default) the dual PINN, milliseconds; assimilation the
ensemble Kalman filter of drillpinn.assimilation on the same window (the simulator kept in step
with the measured signals; 6-13 s per 100-s window with 32 members, measured, a progress
bar on stderr); hybrid the same filter started from the dual PINN's own μ with a relative 1σ spread
of --prior-rel-std (default 0.03 0.11: the dual PINN's validation mean relative errors 2.3 %
and 8.8 % taken as its spread). The filter simulates the simulate defaults (reference variant,
1000 cells, ω_c 1.5 rad/s) on --well's survey, else the estimator's. Every method writes the
same JSON keys: method, and for the filter methods mu_spread (the ensemble std of μ: a spread,
not an interval), cost_s and filter (seed, settings, string, prior); null for the network.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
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
        type=finite_positive,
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
    p.add_argument(
        "--well",
        type=Path,
        metavar="SURVEY.csv",
        help="the well's inclination survey (columns md_m, inc_deg, as `drillpinn simulate "
        "--well` reads): given to networks that take the geometry (train.physics_inputs), "
        "with a warning when its friction torque per unit μ at L lies outside the training "
        "wells'; for a network without geometry inputs, compared with the one survey it was "
        "trained on; default: the model's default survey is assumed, the JSON says which, "
        "and a warning says so when the answer depends on it",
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
        type=depth_count,
        default=100,
        metavar="N",
        help="depths of the state grid, 0 … L (default: %(default)s)",
    )
    p.add_argument(
        "--mu-from",
        choices=MU_FROM,
        metavar="{pair,dual_pinn}",
        help="network: the μ returned; pair (default): the geometric mean of the dual PINN's "
        "and the CNN's, the CNN being the cnn.estimator beside --model that its calibration "
        "names (both networks' own μ are in the JSON's members); dual_pinn: the dual PINN's "
        "own; the field is the dual PINN's either way",
    )
    p.add_argument(
        "--method",
        choices=METHODS,
        default="network",
        help="network: the dual PINN (milliseconds); assimilation: the ensemble Kalman filter "
        "on the simulator (seconds: 6-13 s per 100-s window); hybrid: the filter started from the "
        "network's μ (default: %(default)s)",
    )
    p.add_argument(
        "--prior-rel-std",
        type=float,
        nargs=2,
        metavar=("MUK", "MUS"),
        help=f"hybrid: the prior's std relative to the network's μk, μs, each in (0, 1] "
        f"(default: {PRIOR_REL_STD[0]:g} {PRIOR_REL_STD[1]:g}, the dual PINN's validation "
        "mean relative errors 2.3 %% and 8.8 %% taken as a 1σ spread)",
    )
    p.add_argument(
        "--seed",
        type=whole_number(0),
        metavar="N",
        help="assimilation, hybrid: seed of the filter's draws; the same seed gives the same "
        "numbers (default: 0)",
    )
    p.add_argument(
        "--members",
        type=whole_number(2, 4096),
        metavar="N",
        help=f"assimilation, hybrid: ensemble size (default: {DEFAULT_MEMBERS}, chosen on "
        "validation wells; the cost is proportional to it)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Validate every input, estimate, then write the JSON, the npz and the plot."""
    import json

    from drillpinn import estimate as est
    from drillpinn import files

    # --- validation, all of it before any work ----------------------------------------------
    _check_method_flags(args)
    given = _check_outputs(args)
    record = est.read_surface_csv(args.input)
    well = _read_well(args.well)
    uri = _model_source(args)
    early = est.model_window(args.model)
    if early is not None:  # a record too short is refused before the model loads (seconds)
        est.select_window(record, *early)
    model = est.load_model(args.model, tracking_uri=uri)
    estimator = model.estimator
    envelope = estimator.envelope
    warnings = est.check_length(args.length, envelope, well)
    window = est.select_window(record, estimator.seq_len, estimator.duration)
    warnings += window.warnings
    # refuses garbage before any network runs
    from drillpinn.plausibility import check_window, missing_survey_check, survey_check

    survey = None
    if well is not None:
        survey, notes = survey_check(well, envelope, args.length, estimator.physics_inputs)
        survey["file"] = str(args.well)
        warnings += notes
    else:
        warnings += missing_survey_check(envelope, estimator.physics_inputs)
    warnings += check_window(record, window, estimator, args.length, well)

    # --- work -------------------------------------------------------------------------------
    spread = cost_s = info = interval = None
    if args.method == "network":
        source = est.mu_source(model, args.mu_from or "pair")
        result = est.estimate_window(estimator, window, args.length, args.n_depths, well=well)
        result = est.with_mu_source(source, result, window, args.length, well)
        # the window is doubtful after the warnings about it, not after the μ source's
        flagged = bool(warnings)
        warnings += source.warnings
        interval, notes = est.mu_interval(
            model, source, window, args.length, result, flagged, well=well
        )
        warnings += notes
    else:
        fe = _run_filter(args, estimator, window, well)
        result, spread, cost_s, info = fe.estimate, fe.spread(), fe.cost_s, fe.info
        from drillpinn.estimate_filter import filter_warnings

        warnings += filter_warnings(fe, window, info["string"]["omega_c_rad_per_s"])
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
        method=args.method,
        mu_spread=spread,
        cost_s=cost_s,
        filter_info=info,
        interval=interval,
        survey=survey,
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
                model=_figure_label(args, model, result),
            ),
            args.plot,
        )
    if args.out is not None:
        files.write_json(args.out, doc)
    if args.state_out is not None:
        files.save_npz(args.state_out, result.arrays())
    if args.plot is not None:
        files.write_bytes(args.plot, image)
    for path, _ in given:
        print(f"wrote {path}", file=sys.stderr)
    print(json.dumps(doc, indent=2, sort_keys=True))
    return 0


def _read_well(path: Path | None):
    """The user's survey (`--well`), or None; a malformed one is refused in one line."""
    if path is None:
        return None
    from drillpinn.sim.well import read_survey

    if not path.is_file():
        raise InputError(f"--well {str(path)!r} is not a file")
    return read_survey(path)


def _check_method_flags(args: argparse.Namespace) -> None:
    """The filter's options only with a filter method, --mu-from only with the network; the
    hybrid's prior spread in (0, 1]."""
    if args.mu_from is not None and args.method != "network":
        raise InputError(f"--mu-from applies to --method network, not {args.method}")
    if args.method not in FILTER_METHODS:
        for flag, value in (("--seed", args.seed), ("--members", args.members)):
            if value is not None:
                raise InputError(
                    f"{flag} applies to --method assimilation or hybrid, not {args.method}"
                )
    if args.prior_rel_std is not None:
        if args.method != "hybrid":
            raise InputError(f"--prior-rel-std applies to --method hybrid, not {args.method}")
        for name, value in zip(("MUK", "MUS"), args.prior_rel_std, strict=True):
            if not 0 < value <= 1:  # NaN fails too
                raise InputError(
                    f"--prior-rel-std {name} = {value:g} is not allowed; must be in (0, 1]"
                )


def _run_filter(args: argparse.Namespace, estimator, window, well=None):
    """The filter methods, with a progress bar on stderr: the filter from its own prior, or
    (hybrid) from the network's μ; the simulated string lies in `well` (`--well`), else in the
    estimator's survey."""
    from tqdm import tqdm

    from drillpinn import estimate as est
    from drillpinn import estimate_filter as ef

    prior = None
    if args.method == "hybrid":
        net = est.estimate_window(estimator, window, args.length, n_depths=None, well=well)
        rel = ef.PRIOR_REL_STD if args.prior_rel_std is None else tuple(args.prior_rel_std)
        prior = ef.hybrid_prior(net.mu_k, net.mu_s, rel)
    duration = window.t_end - window.t_start
    with tqdm(
        total=round(duration, 3),
        desc=f"{args.method}: assimilating",
        unit="s",
        file=sys.stderr,
        bar_format="{desc} {percentage:3.0f}%|{bar}| {n:.1f}/{total:g} s [{elapsed}<{remaining}]",
    ) as bar:
        fe = ef.assimilate_window(
            window,
            args.length,
            ef.FilterString(estimator.envelope.well if well is None else well),
            est.field_times(estimator),
            args.n_depths,
            seed=0 if args.seed is None else args.seed,
            settings=ef.filter_settings(args.members),
            prior=prior,
            on_progress=lambda fraction: bar.update(round(fraction * duration, 3) - bar.n),
        )
    return fe


def _figure_label(args: argparse.Namespace, model, result) -> str:
    name = Path(args.model).name if model.kind == "file" else args.model
    if args.method == "network":
        cnn = (result.members or {}).get("cnn")
        return name if cnn is None else f"{name}, μ with {Path(cnn['file']).name}"
    if args.method == "hybrid":
        return f"EnKF from {name}'s μ (hybrid)"
    return "EnKF on the simulator (assimilation)"


def _check_outputs(args: argparse.Namespace) -> list[tuple[Path, str]]:
    """The outputs asked for, as (path, flag): each with its suffix, writable, and none of them
    the input or another output."""
    from drillpinn import files

    outputs = [(args.out, ".json", "--out"), (args.state_out, ".npz", "--state-out")]
    for path, suffix, flag in outputs:
        if path is not None and path.suffix.lower() != suffix:
            raise InputError(f"{flag} {str(path)!r} must end in {suffix}")
    given = [(p, f) for p, _, f in outputs if p is not None]
    if args.plot is not None:
        from drillpinn.plotting import check_format

        check_format(args.plot)
        given.append((args.plot, "--plot"))
    seen = {args.input.resolve(): "--input"}
    for path, flag in given:
        key = path.resolve()
        if key in seen:
            raise InputError(f"{flag} {str(path)!r} is the same file as {seen[key]}")
        seen[key] = flag
        files.check_writable(path)
    return given


def _model_source(args: argparse.Namespace) -> str | None:
    """The tracking URI for an MLflow model URI in `--model`, else None once `args.model` names
    an existing file (the shipped default when the project has no model of its own)."""
    from drillpinn import estimate as est

    if est.is_model_uri(args.model):  # the tracking modules only for a URI
        import os

        from drillpinn import tracking
        from drillpinn.tracking_check import check_model_store

        root = tracking.project_root(Path.cwd())
        uri = tracking.tracking_uri(root, os.environ.get("MLFLOW_TRACKING_URI"))
        check_model_store(uri, args.model)
        return uri
    if args.model == DEFAULT_MODEL and not Path(args.model).is_file():
        from drillpinn.shipped import ESTIMATOR

        if ESTIMATOR.is_file():  # no model of this project: the trained default that ships
            args.model = str(ESTIMATOR)
            print(
                f"no {DEFAULT_MODEL} here: using the trained default shipped with drillpinn "
                f"({ESTIMATOR})",
                file=sys.stderr,
            )
    if Path(args.model).is_dir():
        raise InputError(
            f"model {args.model!r} is a directory; pass its .estimator file (e.g. "
            "models/dual_pinn.estimator)"
        )
    if not Path(args.model).is_file():
        raise InputError(
            f"model file {args.model!r} does not exist; train one with `dvc repro train` or "
            "pass --model PATH or an MLflow URI such as models:/drillpinn-pair@latest"
        )
    return None
