"""``python -m mrvalve``: the command line."""

from .cli import app

app(prog_name="mrvalve")
