"""The `drillpinn` command.

One module per command group (`simulate`, `estimate`, `stages`: split/train/evaluate, `tune`,
`ablate`); each has a `register(subparsers)` that declares the arguments and sets
`run=<function(args) -> exit code>`. Adding a command means writing such a module and listing it
in `COMMANDS`. Only argparse and the standard library are imported at module level: numba,
matplotlib, pandas and torch load inside the command that needs them, so `--help` answers at
once.

Exit status (`drillpinn.argtypes.exit_status`): 0 success, 2 invalid input (nothing written),
1 the computation itself failed (e.g. the simulation diverged; nothing written), 130 / 143
interrupted by Ctrl-C / SIGTERM (nothing partial written). Any other exception is a bug and
shows its traceback.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence

from drillpinn import __version__
from drillpinn.argtypes import EXIT_FAILED, EXIT_INPUT, Parser, exit_status
from drillpinn.cli import ablate, estimate, simulate, stages, tune

__all__ = ["COMMANDS", "EXIT_FAILED", "EXIT_INPUT", "build_parser", "main"]

COMMANDS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (
    simulate.register,
    stages.register,
    estimate.register,
    tune.register,
    ablate.register,
)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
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
        parser_class=Parser,
    )
    for register in COMMANDS:
        register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    args = build_parser().parse_args(argv)
    return exit_status("drillpinn", lambda: args.run(args))
