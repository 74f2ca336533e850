"""Every config the package reads is bounded before it is parsed (prosthesis_env.config.load_yaml): the walk
and stand commands refuse a nesting bomb, an alias bomb and a FIFO in one line, exit 2."""

import os
import subprocess
import sys

import pytest


def _cli(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "prosthesis_env.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)


def _bombs(tmp_path):
    deep = tmp_path / "deep.yaml"
    deep.write_text("gait: " + "[" * 100_000 + "]" * 100_000 + "\n")
    alias = tmp_path / "alias.yaml"
    lines = ["a0: &a0 [1, 2, 3, 4, 5, 6, 7, 8, 9]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 10)]
    alias.write_text("\n".join(lines) + "\n")
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    return {"nesting": (deep, "nested deeper"), "aliases": (alias, "aliases"), "fifo": (fifo, "FIFO")}


@pytest.mark.parametrize("command", ["walk", "stand"])
def test_the_commands_refuse_an_unbounded_config_in_one_line(tmp_path, command):
    for name, (path, said) in _bombs(tmp_path).items():
        r = _cli(command, "--config", path)
        assert r.returncode == 2, (name, r.stderr[-300:])
        lines = [ln for ln in r.stderr.strip().splitlines() if "numba is compiling" not in ln]
        assert len(lines) == 1 and said in lines[0] and "Traceback" not in r.stderr, (name, r.stderr[-300:])


def test_a_set_value_is_bounded_too():
    r = _cli("walk", "--seconds", "1", "--set", "gait.v_target=" + "[" * 5000 + "]" * 5000)
    assert r.returncode == 2 and "nested deeper" in r.stderr and "Traceback" not in r.stderr
