"""The errors a user can fix, shared by every floor of the package.

``prosthesis`` (:mod:`prosthesis_env.cli`) turns a :class:`UsageError` into one line on stderr that
names the problem, and exit status 2 — no traceback.  Raise it (or a subclass) for bad arguments,
out-of-range values, unreadable or corrupt files and run folders that cannot be used.
"""

from __future__ import annotations

__all__ = ["UsageError", "ConfigError"]


class UsageError(ValueError):
    """An input the user can fix: the message names the argument, field or file and what is wrong."""


class ConfigError(UsageError):
    """A configuration file or override is invalid; the message names the offending field."""
