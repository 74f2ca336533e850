"""The ``prosthesis`` command line: one sub-command per job, each documented by ``--help``.

Each sub-command lives in :mod:`prosthesis_env.commands` (``train``, ``evaluate``, ``sweep`` and
``quickstart`` in :mod:`prosthesis_agents.cli`, the top floor of the training code) and contributes
itself through an ``add_cli(subparsers)`` function; this file only gathers them, so importing it
stays light.  Two things are done here for every command: the one-line note that numba is about to
compile (a cold cache: the first run after an install or a ``make clean-cache``), and the packaged
default of ``prosthesis quickstart --config`` when the checkout's file is not there (an installed
wheel run from another folder).
"""

from __future__ import annotations

import argparse
import importlib
import os
import shutil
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

_DESCRIPTION = """\
Gymnasium envs and tools for an MR-damper above-knee prosthesis on a walking biped.
Start with `prosthesis quickstart` (what `make run` runs); every command's --help is its manual."""

# the kernel whose compiled code each command needs first ("module:function"); its cache index
# missing or stale means numba compiles before the command does anything visible
_WALK_KERNEL = "prosthesis_env.gait.walk_kernel:walk_kernel"
_STEP_KERNEL = "prosthesis_env.physics.stepper:step_kernel"
_FIRST_KERNEL = {
    "walk": _WALK_KERNEL, "bench": _WALK_KERNEL, "quickstart": _WALK_KERNEL, "train": _WALK_KERNEL,
    "evaluate": _WALK_KERNEL, "sweep": _WALK_KERNEL, "stand": _STEP_KERNEL, "drop --method lcp": _STEP_KERNEL,
}
COMPILE_NOTE = ("prosthesis: numba is compiling the simulation kernels (first run after an install or "
                "`make clean-cache`: about 20-60 s; cached for later runs)")

# (command, option): (the default the command declares, the packaged run config that stands in for
# it when that path does not exist from the current folder)
_PACKAGED_DEFAULTS = {("quickstart", "config"): ("configs/envs/quickstart.yaml", "quickstart.yaml")}


class _CommandList(argparse.RawDescriptionHelpFormatter):
    """``prosthesis --help``: one line per command.  argparse sizes the name column without the
    commands' own indentation, so the longest name (quickstart) would push its help to a second
    line; the column here makes room for it, and the width for the longest help."""

    def __init__(self, prog: str) -> None:
        super().__init__(prog, max_help_position=24, width=shutil.get_terminal_size().columns)

    def add_argument(self, action: argparse.Action) -> None:
        super().add_argument(action)
        if isinstance(action, argparse._SubParsersAction) and action.choices:
            longest = max(map(len, action.choices)) + self._current_indent + 2 * self._indent_increment
            self._action_max_length = max(self._action_max_length, longest)
            helps = [len(a.help or "") for a in action._choices_actions]
            self._width = max(self._width, min(self._action_max_length, self._max_help_position) + 2 + max(helps))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="prosthesis", description=_DESCRIPTION, formatter_class=_CommandList)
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


def _interactive() -> bool:
    """Whether a person reads stderr (a terminal): a script's or a test's stderr gets no progress note,
    so an error stays one line."""
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def kernel_cache_is_cold(command: str) -> bool:
    """True when the compiled code that ``command`` (a key of ``_FIRST_KERNEL``) needs first is not
    in numba's on-disk cache (missing, or stale after an edit of its source): its first call will
    compile.  False when it is cached, when the command compiles nothing (the event-driven drop,
    ``--help``), or when the cache cannot be inspected."""
    target = _FIRST_KERNEL.get(command)
    if target is None:
        return False
    module, func = target.split(":")
    try:
        cache = getattr(importlib.import_module(module), func)._cache
        # numba's index: {} when the file is missing, of another numba version or older than the source
        return not cache._cache_file._load_index()
    except Exception:  # numba's private layout changed, a read-only or unusual cache: say nothing
        return False


def _packaged_defaults(args: argparse.Namespace) -> None:
    """The declared default path of an option, when it does not exist here, replaced by the
    package's own copy (``prosthesis_env/configs/training/``)."""
    from .resources import run_config_path

    for (command, option), (declared, packaged) in _PACKAGED_DEFAULTS.items():
        if args.command == command and getattr(args, option, None) == declared and not os.path.exists(declared):
            setattr(args, option, str(run_config_path(packaged)))


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    from prosthesis_env.config import ConfigError
    from prosthesis_env.errors import UsageError

    _packaged_defaults(args)
    command = args.command + (f" --method {args.method}" if args.command == "drop" else "")
    if _interactive() and kernel_cache_is_cold(command):  # a progress note is for a person at a terminal
        print(COMPILE_NOTE, file=sys.stderr, flush=True)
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
