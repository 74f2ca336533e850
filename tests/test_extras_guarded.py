"""The suite skips, and never fails, where the optional extras are not installed.

CI installs every extra (``make setup``: ``.[all]``), so an unguarded import of one passes there
and fails only on a user's lighter install.  This scan reads every test module (no import) and
checks that each import of an extra's module — or of a training module of ``prosthesis_agents``
that imports stable-baselines3 or torch when it is imported — comes after a
``pytest.importorskip`` of that extra: at module level, or earlier in the same function.
"""

from __future__ import annotations

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
TESTS = ROOT / "tests"

#: top-level module -> the extra that installs it (pyproject.toml [project.optional-dependencies])
EXTRA_MODULES = {
    "stable_baselines3": "train", "torch": "train", "tensorboard": "train",
    "pybullet": "pybullet", "mujoco": "bench",
    "torchrl": "interop", "rl_zoo3": "interop",
    "ray": "sweep", "moviepy": "dev", "cma": "tune", "optuna": "tune",
}


def _top_level_imports(tree: ast.Module) -> set[str]:
    """Modules a module imports when it is imported (its module-level statements, ``if`` and
    ``try`` bodies included; not function bodies)."""
    out: set[str] = set()
    todo = list(tree.body)
    while todo:
        node = todo.pop()
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            out.add(("." * node.level) + (node.module or ""))
        elif isinstance(node, (ast.If, ast.Try)):
            todo += node.body + node.orelse + getattr(node, "finalbody", [])
            for h in getattr(node, "handlers", []):
                todo += h.body
    return out


def _agents_needing(extras=("stable_baselines3", "torch")) -> set[str]:
    """``prosthesis_agents.<name>`` modules whose import imports stable-baselines3 or torch (directly
    or through another module of agents/)."""
    deps = {}
    for p in (ROOT / "agents").glob("*.py"):
        mods = set()
        for m in _top_level_imports(ast.parse(p.read_text(encoding="utf-8"))):
            if m.startswith(".") and m.strip("."):
                mods.add("prosthesis_agents." + m.strip("."))
            elif m.startswith("prosthesis_agents."):
                mods.add(m)
            else:
                mods.add(m.split(".")[0])
        deps["prosthesis_agents." + p.stem] = mods
    heavy = {n for n, mods in deps.items() if mods & set(extras)}
    grew = True
    while grew:
        new = {n for n, mods in deps.items() if mods & heavy} - heavy
        grew, heavy = bool(new), heavy | new
    return heavy


def _importorskips(body) -> set[str]:
    """Top-level names of the modules a list of statements ``pytest.importorskip``-s (anywhere in
    those statements, nested function bodies excluded)."""
    out = set()
    for stmt in body:
        for node in ast.walk(stmt):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr == "importorskip" and node.args
                    and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
                out.add(node.args[0].value.split(".")[0])
    return out


def unguarded_imports(path: pathlib.Path, heavy_agents: set[str]) -> list[str]:
    """``"file:line: module (extra)"`` for each import of an extra not guarded by an importorskip."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    rel = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path.name
    found = []

    def need(name: str) -> str | None:
        top = name.split(".")[0]
        if top in EXTRA_MODULES:
            return top
        if any(name == h or name.startswith(h + ".") for h in heavy_agents):
            return "stable_baselines3"
        return None

    def visit(body, guarded: set[str]) -> None:
        seen = set(guarded)
        for stmt in body:
            seen |= _importorskips([stmt]) if not isinstance(stmt, (ast.FunctionDef, ast.ClassDef)) else set()
            for node in ast.walk(stmt) if not isinstance(stmt, (ast.FunctionDef, ast.ClassDef)) else [stmt]:
                names = []
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
                for n in names:
                    mod = need(n)
                    if mod and mod not in seen and not ({"torch"} & {mod} and "torchrl" in seen):
                        found.append(f"{rel}:{node.lineno}: {n} ({EXTRA_MODULES.get(mod, 'train')})")
                        break
            if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef)):
                visit(stmt.body, seen)
            elif isinstance(stmt, ast.ClassDef):
                visit(stmt.body, seen)

    visit(tree.body, set())
    return found


def test_the_scan_sees_the_training_modules():
    heavy = _agents_needing()
    assert {"prosthesis_agents.vec", "prosthesis_agents.callbacks"} <= heavy
    assert "prosthesis_agents.baselines" not in heavy and "prosthesis_agents.cli" not in heavy


def test_the_scan_flags_an_unguarded_import(tmp_path):
    bad = tmp_path / "test_example.py"
    bad.write_text("import pytest\n\ndef test_a():\n    from stable_baselines3 import PPO\n\n"
                   "def test_b():\n    pytest.importorskip('stable_baselines3')\n    import stable_baselines3\n\n"
                   "def test_c():\n    from prosthesis_agents.vec import X\n",
                   encoding="utf-8")
    assert unguarded_imports(bad, {"prosthesis_agents.vec"}) == [
        "test_example.py:4: stable_baselines3 (train)", "test_example.py:11: prosthesis_agents.vec (train)"]


@pytest.mark.parametrize("path", sorted(TESTS.glob("test_*.py")), ids=lambda p: p.name)
def test_every_import_of_an_extra_is_guarded(path):
    assert not unguarded_imports(path, _agents_needing()), unguarded_imports(path, _agents_needing())
