"""User-facing errors: one clear sentence naming the file, key and line."""

from __future__ import annotations


class MrvalveError(Exception):
    """A mistake in the user's input; the CLI prints it without a traceback."""


class ConfigError(MrvalveError):
    """A config value that is missing, malformed or physically impossible.

    `key` is the dotted key path (e.g. ``coils[1].wire.diameter_mm``); `where`
    is ``file:line`` when the key's position in the YAML file is known.
    """

    def __init__(self, key: str, message: str, where: str | None = None):
        self.key = key
        self.message = message
        self.where = where
        prefix = f"{where}: " if where else ""
        super().__init__(f"{prefix}{key}: {message}")


class MrvalveWarning(UserWarning):
    """A result that is computed but physically doubtful (an absurd current, a repaired B–H curve).

    Raise with ``warnings.warn(message, MrvalveWarning, stacklevel=2)``; the CLI
    prints each one as a single ``warning: …`` line on stderr.
    """
