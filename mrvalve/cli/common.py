"""The `mrvalve` command line: parse the arguments, check the outputs can be written, call the API, print.

Every number comes from the library; this module only moves it to the screen
and to files. Ordinary faults (bad input, an unwritable destination) end in
one ``error: …`` line and exit code 2; Ctrl-C ends in one line and code 130.
"""

from __future__ import annotations

import json
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer
from typer.core import TyperCommand

from ..base.errors import MrvalveError, MrvalveWarning
from ..base.version import __version__
from ..io.outputs import figure_path, writable_file
from .console import progress

_HELP = ("Design tools for the magnetics of magneto-rheological valves: solve a valve, tabulate it over its coil "
         "currents, evaluate pressure drop and response, sweep, optimise, reconcile with rig data.")
app = typer.Typer(add_completion=False, no_args_is_help=True, help=_HELP, rich_markup_mode=None,
                  pretty_exceptions_enable=False)  # plain help and errors: no rich import at start-up


class Command(TyperCommand):
    """A command whose usage line reads `CONFIG`, not typer's `{CONFIG}`, for a required argument."""

    def collect_usage_pieces(self, ctx) -> list[str]:
        return [p[1:-1] if p.startswith("{") and p.endswith("}") else p for p in super().collect_usage_pieces(ctx)]


CONFIG = typer.Argument(metavar="CONFIG", help="valve config (YAML, lengths in mm)", show_default=False)


CURRENT = typer.Option("--current", "-c", metavar="COIL=AMPS", help="a coil current, overrides the config; repeatable")


JSON = typer.Option("--json", help="print one JSON object instead of text (file notes go to stderr)")


JOBS = typer.Option(metavar="N", help="local worker processes (-1: every core)")


CLUSTER = typer.Option(metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")


STRICT = typer.Option("--strict", help="end in exit code 2 when any warning was printed (results still printed)")


def load_design(path: Path):
    """The validated design of a config file (the parser, and numpy/shapely with it, load on first use)."""
    from ..design.parser import load_design as load

    return load(path)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"mrvalve {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="print the version and exit")] = False,
) -> None:
    warnings.showwarning = show_warning


def show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Print the toolkit's own warnings as one `warning: …` line on stderr; others as Python would."""
    if issubclass(category, MrvalveWarning):
        typer.echo(f"warning: {message}", err=True)
    else:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


def fail(exc: MrvalveError) -> None:
    typer.echo(f"error: {exc}", err=True)
    raise typer.Exit(code=2)


@contextmanager
def guarded(interrupted: str = "interrupted") -> Iterator[None]:
    """Ordinary faults as one `error:` line (exit 2); Ctrl-C as one line naming what is kept (exit 130)."""
    try:
        yield
    except MrvalveError as exc:
        fail(exc)
    except KeyboardInterrupt:
        typer.echo(interrupted, err=True)
        raise typer.Exit(code=130) from None


@contextmanager
def warnings_seen() -> Iterator[list[str]]:
    """The toolkit's warnings printed as they come (one line each), and listed for `--strict`."""
    seen: list[str] = []

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        if issubclass(category, MrvalveWarning):
            seen.append(str(message))
        show_warning(message, category, filename, lineno, file, line)

    with warnings.catch_warnings():
        warnings.simplefilter("default", MrvalveWarning)  # each distinct warning once; a fresh registry per run
        warnings.showwarning = show
        yield seen


def warn(lines: list[str]) -> None:
    for line in lines:
        warnings.warn(line, MrvalveWarning, stacklevel=2)


def strict_exit(strict: bool, seen: list[str]) -> None:
    """Under `--strict`, a run that warned ends in exit 2 (after its results, which are kept)."""
    if strict and seen:
        n = len(seen)
        typer.echo(f"error: --strict: {n} warning{'' if n == 1 else 's'} above; the results are printed but "
                   "not to be trusted", err=True)
        raise typer.Exit(code=2)


def note(message: str, as_json: bool) -> None:
    """A line about written files: on stdout, or on stderr when stdout carries JSON."""
    typer.echo(message, err=as_json)


def figure(path: Path | None, option: str) -> Path | None:
    """The figure file `path` names (``.png`` added when it has no extension), checked writable now."""
    return None if path is None else writable_file(figure_path(path, option), option)


def print_json(data: Any, **options: Any) -> None:
    json.dump(data, sys.stdout, **options)
    sys.stdout.write("\n")


def parse_pairs(items: list[str], option: str, hint: str) -> dict[str, float]:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            if not sep or not name:
                raise ValueError
            out[name.strip()] = float(value)
        except ValueError:
            raise MrvalveError(f"{option} {item!r}: expected {hint}") from None
    return out


def parse_currents(items: list[str]) -> dict[str, float]:
    return parse_pairs(items, "--current", "COIL=AMPS, e.g. --current small=0.6")


def table_for(design, folder: Path | None, foreign: bool):
    """The design's lookup table: the given folder, else results/<name> when current, else built now."""
    from ..design.solve import point_solver
    from ..tables.build import build_table
    from ..tables.store import is_own_table, load_table, matching_table, table_folder

    if folder is not None:
        return matching_table(load_table(folder), design, folder, foreign_ok=foreign)
    default = table_folder(design, None)
    if (default / "table.json").exists():
        table = load_table(default)
        if is_own_table(table, design):
            return table
    with progress("building the lookup table") as advance:
        return build_table(design, point_solver(design), progress=advance)
