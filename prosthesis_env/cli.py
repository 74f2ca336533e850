"""The ``prosthesis`` command line: one sub-command per job, each documented by ``--help``.

Each sub-command lives in :mod:`prosthesis_env.commands` (``train`` and ``evaluate`` in
:mod:`prosthesis_agents.cli`, the top floor of the training code) and contributes itself through an
``add_cli(subparsers)`` function; this file only gathers them, so importing it stays light.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

# (module, ...) each exposing add_cli(subparsers) -> None, registering a parser whose
# ``func`` default is the callable run(args) -> int.
_COMMAND_MODULES = (
    "prosthesis_env.commands.stand",
    "prosthesis_env.commands.bench",
    "prosthesis_env.commands.drop",
    "prosthesis_env.commands.walk",
    "prosthesis_agents.cli",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="prosthesis",
        description="Variable-impedance prosthesis simulation: stand, drop, bench (see each --help).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # command not built in this checkout
                continue
            raise
        module.add_cli(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    from prosthesis_env.errors import UsageError
    from prosthesis_env.model.config import ConfigError

    try:
        return int(args.func(args) or 0)
    except UsageError as exc:  # one line naming the problem, no traceback
        kind = "configuration error" if isinstance(exc, ConfigError) else "error"
        print(f"prosthesis {args.command}: {kind}: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `prosthesis ... | head`: the reader left; no traceback (Python's own advice)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
