"""The house's layout, read from the source: the CLI in one place, benchmarks in one room, and
nothing below the commands importing them."""

from __future__ import annotations

import ast
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
PKG = ROOT / "prosthesis_env"
COMMANDS = ("stand", "bench", "drop", "walk", "train", "evaluate", "sweep", "quickstart", "personalize")


def _module_name(path: pathlib.Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[0] == "agents":
        parts[0] = "prosthesis_agents"
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: pathlib.Path) -> set[str]:
    """Absolute names of every module ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = _module_name(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            mod = ".".join([*base, node.module] if node.module else base)
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)
    return out


def test_nothing_below_the_commands_imports_them():
    """commands/ (and cli.py, which gathers them) is the top floor: envs, gait, physics, ... never
    import it, nor the scripts."""
    offenders = []
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG)
        if rel.parts[0] == "commands" or rel.name == "cli.py":
            continue
        for name in _imports(path):
            if name.startswith(("prosthesis_env.commands", "prosthesis_env.cli", "scripts", "prosthesis_agents")):
                offenders.append(f"{rel}: {name}")
    assert not offenders, offenders


def test_every_cli_command_lives_in_commands():
    """Every module of the package that registers a sub-command (``add_cli``) is in commands/."""
    outside = [str(p.relative_to(PKG)) for p in PKG.rglob("*.py")
               if p.relative_to(PKG).parts[0] != "commands" and "def add_cli(" in p.read_text(encoding="utf-8")]
    assert not outside, outside


def test_benchmarks_live_in_one_room():
    from prosthesis_env.commands import bench

    for name in ("bench_walk_env", "bench_mujoco_walker2d", "bench_pybullet_stand", "bench_lcp_stand"):
        assert callable(getattr(bench, name))
    elsewhere = [str(p.relative_to(PKG)) for p in PKG.rglob("*.py")
                 if p.name != "bench.py" and "def bench_" in p.read_text(encoding="utf-8")]
    assert not elsewhere, elsewhere


def test_prosthesis_help_lists_every_command():
    code = ("import argparse; from prosthesis_env.cli import build_parser; "
            "sub = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)][0]; "
            "print(' '.join(sub.choices))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == list(COMMANDS)


#: The floors of the house, lowest first (README, "What is inside"): a module imports only from its
#: own room or a lower floor.  core: the one-file rooms every floor uses (errors, atomic writes,
#: strict JSON, the stump-signal filter, the packaged configs).
FLOORS = (
    ("errors", "atomic", "strict_json", "signals", "resources"),  # core
    ("config",),  # the dataclass configs' loading, overrides and checks, over errors
    ("devices",),
    ("model",),
    ("physics",),
    ("controllers", "gait", "drop", "lcp"),  # lcp: the LCP solver's public face over physics/
    ("envs", "plots"),  # plots: the figures of the gait and the drop
    ("prosthesis_agents",),
    ("commands", "cli"),
)


def _floor_of(room: str) -> int:
    for i, rooms in enumerate(FLOORS):
        if room in rooms:
            return i
    raise AssertionError(f"{room!r} has no floor in tests/test_layout.py FLOORS: give it one")


def _room(module: str) -> str:
    parts = module.split(".")
    return parts[0] if parts[0] == "prosthesis_agents" else parts[1]


def test_floors_import_one_way():
    """core <- devices <- model <- physics <- {controllers, gait, drop, plots} <- envs <- agents
    <- commands: no module imports a room of its own floor or above, except its own room."""
    offenders = []
    files = sorted(PKG.rglob("*.py")) + sorted((ROOT / "agents").rglob("*.py"))
    for path in files:
        mod = _module_name(path)
        if mod == "prosthesis_env":  # the package's __init__: registration only (entry-point strings)
            continue
        room = _room(mod)
        floor = _floor_of(room)
        for name in _imports(path):
            if not name.startswith(("prosthesis_env.", "prosthesis_agents")) or name == "prosthesis_env":
                continue
            if name in ("prosthesis_env.__version__", "prosthesis_env.WALK_TASK", "prosthesis_env.ENV_IDS"):
                continue
            other = _room(name)
            if other != room and _floor_of(other) >= floor:
                offenders.append(f"{mod} imports {name} (floor {_floor_of(other)} >= {floor})")
    assert not offenders, "\n".join(offenders)
