"""argparse pieces shared by the `drillpinn` command and the stage scripts: one-line errors,
number types, and `exit_status`, the one place that turns what went wrong into an exit code.

Exit codes: 0 success, 2 invalid input (an `InputError`, `ConfigError` included), 1 the
computation itself failed (`CommandFailed`), 128 + N stopped by signal N (130 Ctrl-C, 143
SIGTERM). Any other exception is a bug and propagates with its traceback.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
from collections.abc import Callable

from drillpinn.errors import InputError

EXIT_INPUT = 2
EXIT_FAILED = 1


class CommandFailed(Exception):
    """The inputs were valid but the computation failed; the message is shown to the user."""


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error (the usage block is what `--help` is for)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def finite_positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed; must be a finite number > 0")
    return value


def whole_number(low: int, high: int | None = None) -> Callable[[str], int]:
    """argparse type: an integer in [low, high] (no upper bound when high is None)."""
    allowed = f">= {low}" if high is None else f"in {low} … {high}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed; must be {allowed}")
        return value

    return parse


positive_int = whole_number(1)
depth_count = whole_number(2, 10_000)


def _raise_interrupt(signum: int, frame: object) -> None:
    # The same exception `tracking.tracked_run` raises for SIGTERM, so every `with` block
    # unwinds alike: temporary files removed, the MLflow run ended FAILED.
    raise KeyboardInterrupt(f"signal {signum}")


def _interrupting_signal(err: BaseException) -> int | None:
    """The signal behind `err`: a KeyboardInterrupt, or the SystemExit(1) that Lightning raises
    in its place (the interrupt is then its context); None when no signal caused it."""
    seen: BaseException | None = err
    while seen is not None:
        if isinstance(seen, KeyboardInterrupt):
            if seen.args == (f"signal {signal.SIGTERM}",):
                return signal.SIGTERM
            return signal.SIGINT
        seen = seen.__context__
    return None


def exit_status(prog: str, call: Callable[[], int]) -> int:
    """Run one command's `call` and return its exit status, with the user's problems reported in
    one line on stderr: `<prog>: error: …` for invalid input and failed computations,
    `<prog>: interrupted (SIGINT)` for Ctrl-C and SIGTERM. Anything else is a bug: raised.
    """
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_interrupt) if main_thread else None
    try:
        return call()
    except InputError as err:  # ConfigError is one
        print(f"{prog}: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    except CommandFailed as err:
        print(f"{prog}: error: {err}", file=sys.stderr)
        return EXIT_FAILED
    except (KeyboardInterrupt, SystemExit) as err:
        signum = _interrupting_signal(err)
        if signum is None:
            raise
        print(f"{prog}: interrupted ({signal.Signals(signum).name})", file=sys.stderr)
        return 128 + signum
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)
