"""The `drillpinn` command as a whole: its parser loads nothing heavy, and only the user's
problems become exit statuses with one line; anything else is a bug and raises."""

from __future__ import annotations

import subprocess
import sys

import pytest

from drillpinn import cli


def run_cli(argv: list[str]) -> int:
    """Exit status of `drillpinn argv`, whether the command returns it or argparse exits."""
    try:
        return cli.main(argv)
    except SystemExit as done:
        return int(done.code or 0)


def test_help_lists_options_and_needs_no_heavy_import(capsys):
    assert run_cli(["simulate", "--help"]) == 0
    text = capsys.readouterr().out
    for option in (
        "--length",
        "--mu-s",
        "--mu-k",
        "--rpm",
        "--duration",
        "--well",
        "--variant",
        "--out",
        "--plot",
    ):
        assert option in text
    probe = (
        "import sys; from drillpinn import cli; cli.build_parser(); "
        "print(','.join(m for m in ('numpy', 'numba', 'matplotlib', 'pandas', 'torch') "
        "if m in sys.modules))"
    )
    loaded = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True
    ).stdout.strip()
    assert loaded == ""


def test_no_command_is_a_usage_error(capsys):
    assert run_cli([]) == 2
    assert "COMMAND" in capsys.readouterr().err


def test_only_input_errors_become_exit_2(monkeypatch, capsys):
    """An InputError is the user's: one line, exit 2. Any other exception is a bug and is
    raised as such, not reported as invalid input."""
    import argparse

    from drillpinn.errors import InputError

    def run_with(exc):
        def raising(args):
            raise exc

        class Parser:
            def parse_args(self, argv=None):
                return argparse.Namespace(run=raising)

        monkeypatch.setattr(cli, "build_parser", Parser)
        return cli.main([])

    assert run_with(InputError("input file 'x.csv' does not exist")) == 2
    assert capsys.readouterr().err == "drillpinn: error: input file 'x.csv' does not exist\n"
    with pytest.raises(ValueError, match="an internal bug"):
        run_with(ValueError("an internal bug"))
