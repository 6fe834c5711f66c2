"""Running the command line inside the tests: `run` and the one `error:` line of an ordinary fault."""

from __future__ import annotations

from typer.testing import CliRunner

from mrvalve.cli import app


def run(*args):
    """`mrvalve ARGS…` in-process (each argument passed as text); the click result."""
    return CliRunner().invoke(app, [str(a) for a in args])


def one_error_line(result) -> str:
    """The single `error:` line of a run that failed as an ordinary fault (exit 2, no traceback)."""
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    return lines[0]
