"""The `mrvalve` command line: parse the arguments, check the outputs can be written, call the API, print.

common.py holds `app`, the typer application, and what every command shares (errors as one line,
warnings, `--strict`, JSON); console.py the progress on stderr. Each command group registers its commands
on `app`: valve (solve, tables, femm-lua), studies (sweep, optimise), evaluate (evaluate, transient),
system (strut, ride) and reconcile.

>>> from mrvalve.cli import app
>>> [command.name or command.callback.__name__ for command in app.registered_commands][:3]
['solve', 'tables', 'femm-lua']
"""

from __future__ import annotations

from .common import app

# isort: off
# each registers its commands on `app`, in the order `mrvalve --help` lists them
from . import valve, studies, evaluate, system, reconcile  # noqa: F401
# isort: on

__all__ = ["app"]
