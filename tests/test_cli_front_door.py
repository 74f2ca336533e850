"""The ``prosthesis`` command's front door (prosthesis_env/cli.py): ``--help`` lists every command
on a line of its own, every command's ``--help`` is whole, a cold numba cache is announced before
the first compile, and ``prosthesis quickstart`` finds its packaged run config from any folder."""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import pathlib
import re
import subprocess
import sys

import pytest

from prosthesis_env import cli
from prosthesis_env.resources import run_config_path

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = cli.build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices


def _help(argv: list[str]) -> str:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 0
    return buf.getvalue()


def test_help_lists_every_command_on_one_line(monkeypatch):
    monkeypatch.setenv("COLUMNS", "80")  # a narrow terminal: the lines run on rather than wrap
    text = _help(["--help"])
    commands = _subparsers()
    assert len(commands) == 9
    for name in commands:
        (line,) = [ln for ln in text.splitlines() if re.match(rf"\s+{name}\s", ln)]
        assert len(line.split()) > 2, f"{name}: its help is not on its line: {line!r}"
    assert "prosthesis quickstart" in text and "make run" in text




@pytest.mark.parametrize("name", ["stand", "bench", "drop", "walk", "train", "evaluate", "sweep",
                                  "quickstart", "personalize"])
def test_every_command_help_is_whole(name):
    """No description or epilog ends mid-sentence (on ':' or ','), and every option is described."""
    p = _subparsers()[name]
    for part in (p.description, p.epilog):
        if part:
            assert not part.rstrip().endswith((":", ",")), f"{name} --help ends in {part.rstrip()[-60:]!r}"
    for action in p._actions:
        assert action.help, f"{name}: {action.option_strings or action.dest} has no help"
    text = _help([name, "--help"])
    assert text.startswith(f"usage: prosthesis {name}")


def test_cold_kernel_cache_is_announced_once_before_the_command(monkeypatch, capsys):
    calls = []
    monkeypatch.setattr(cli, "kernel_cache_is_cold", lambda command: calls.append(command) or True)
    monkeypatch.setattr(cli, "_interactive", lambda: True)
    assert cli.main(["drop", "--json"]) == 0
    err = capsys.readouterr().err
    assert err.count(cli.COMPILE_NOTE) == 1 and calls == ["drop --method event"]
    monkeypatch.setattr(cli, "_interactive", lambda: False)  # a script's stderr: no note, an error is one line
    assert cli.main(["drop", "--json"]) == 0
    assert cli.COMPILE_NOTE not in capsys.readouterr().err


def test_kernel_cache_is_cold_reads_numba_s_index(tmp_path):
    assert not cli.kernel_cache_is_cold("drop --method event")  # scipy's drop compiles nothing
    assert not cli.kernel_cache_is_cold("no such command")
    code = "from prosthesis_env import cli; print(cli.kernel_cache_is_cold('walk'), cli.kernel_cache_is_cold('stand'))"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}  # an empty cache: nothing compiled yet
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "True"]


def test_quickstart_config_is_one_packaged_file(tmp_path, monkeypatch):
    """configs/envs/quickstart.yaml (and configs/ppo.yaml, whose entry it trains with) are links to
    the package's files; from a folder without them the packaged file is the default."""
    packaged = run_config_path("quickstart.yaml")
    assert packaged.is_file() and packaged.resolve().is_relative_to((ROOT / "prosthesis_env").resolve())
    assert (ROOT / "configs" / "envs" / "quickstart.yaml").samefile(packaged)
    assert (ROOT / "configs" / "ppo.yaml").samefile(run_config_path("ppo.yaml"))

    args = cli.build_parser().parse_args(["quickstart"])
    monkeypatch.chdir(ROOT)
    cli._packaged_defaults(args)
    assert args.config == "configs/envs/quickstart.yaml"  # the checkout's own path, as the README prints it
    monkeypatch.chdir(tmp_path)
    cli._packaged_defaults(args)
    assert pathlib.Path(args.config).samefile(packaged)
    given = cli.build_parser().parse_args(["quickstart", "--config", "mine.yaml"])
    cli._packaged_defaults(given)
    assert given.config == "mine.yaml"  # a path the user names is never replaced
