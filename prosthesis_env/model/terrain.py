"""The ground as a profile: a piecewise-linear polyline y = g(x) (issue 28; docs/model.md, "Terrain").

A :class:`Terrain` is a polyline of points (x, y) with x non-decreasing: a repeated x is a vertical
riser (a stair's).  Before its first point and after its last the ground goes on flat at that
point's height.  :meth:`Terrain.flat` (no points) is the plane y = 0, which every kernel treats by
its own fast path, so a model without a terrain steps bit for bit as before.

Courses are built from sections (:func:`flat`, :func:`ramp`, :func:`rough`, :func:`stairs`), each
starting where the last ended, or from a spec string (:func:`parse`), the form the commands take:

* ``flat``;
* ``ramp:+5`` / ``ramp:-5``: 3 m of flat, then a 5 % grade up / down to the end (20 m);
* ``rough:0.02``: 3 m of flat, then height steps of up to ±2 cm every 0.3 m (seeded);
* ``stairs:up`` / ``stairs:down``: 3 m of flat, then a flight of 17 cm by 28 cm steps;
* ``course:SEED``: a mixed course, its sections and their difficulty drawn from the seed.

The geometry the kernels use (the height at x, the signed distance to the polyline and its normal) is
:func:`~prosthesis_env.physics.dynamics.ground_height` and :func:`~prosthesis_env.physics.dynamics.ground_contact`,
on the points of :attr:`~prosthesis_env.model.multibody.ModelArrays.ground`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import ConfigError

#: the flat run before a spec's section (m): a walk starts and settles on the flat
LEAD_IN_M = 3.0
#: a spec's section length (m) where it has one
SECTION_M = 20.0
#: stairs of the issue: 17 cm rise, 28 cm tread (a building code's common step)
STAIR_RISE_M, STAIR_TREAD_M, STAIR_COUNT = 0.17, 0.28, 6
ROUGH_STEP_M = 0.3


@dataclass(frozen=True)
class Terrain:
    """The ground profile: ``points`` (m, 2), x non-decreasing; no points is the plane y = 0."""

    points: np.ndarray
    name: str = "flat"

    def __post_init__(self):
        pts = np.asarray(self.points, dtype=float).reshape(-1, 2)
        if not np.all(np.isfinite(pts)):
            raise ConfigError(f"terrain {self.name!r}: its points must be finite")
        if pts.shape[0] == 1:
            raise ConfigError(f"terrain {self.name!r}: a profile needs at least two points (none: flat)")
        if pts.shape[0] and np.any(np.diff(pts[:, 0]) < 0):
            raise ConfigError(f"terrain {self.name!r}: x must be non-decreasing along the profile")
        object.__setattr__(self, "points", np.ascontiguousarray(pts))

    @classmethod
    def flat(cls) -> Terrain:
        return cls(np.zeros((0, 2)), "flat")

    @property
    def is_flat(self) -> bool:
        return self.points.shape[0] == 0


def _join(sections, x0: float = 0.0, name: str = "course") -> Terrain:
    """Sections (each a list of (dx, dy) moves from where the last ended) as one profile from x0 (the
    walk starts near x = 0; before x0 the ground is flat at 0)."""
    pts = [(x0, 0.0)]
    for moves in sections:
        for dx, dy in moves:
            x, y = pts[-1]
            pts.append((x + dx, y + dy))
    return Terrain(np.array(pts), name)


def flat(length: float) -> list:
    """A flat section of ``length`` m."""
    _positive("flat length", length)
    return [(float(length), 0.0)]


def ramp(grade_pct: float, length: float = SECTION_M) -> list:
    """A grade of ``grade_pct`` % (up > 0) over ``length`` m of horizontal run."""
    _positive("ramp length", length)
    if not (np.isfinite(grade_pct) and abs(grade_pct) <= 30.0):
        raise ConfigError(f"ramp grade: must be within ±30 %, got {grade_pct!r}")
    return [(float(length), float(length) * grade_pct / 100.0)]


def rough(amplitude: float, length: float = SECTION_M, step: float = ROUGH_STEP_M, seed: int = 0) -> list:
    """Height steps to a uniform level in ±``amplitude`` m every ``step`` m (seeded), each a 1-cm
    incline: uneven ground, not a ramp (its mean height stays near the start's)."""
    _positive("rough length", length)
    _positive("rough step", step)
    if not (np.isfinite(amplitude) and 0.0 <= amplitude <= 0.1):
        raise ConfigError(f"rough amplitude: must be in [0, 0.1] m, got {amplitude!r}")
    rng = np.random.default_rng(seed)
    moves, y = [], 0.0
    for _ in range(max(1, int(round(length / step)))):
        level = float(rng.uniform(-amplitude, amplitude))
        moves += [(0.01, level - y), (step - 0.01, 0.0)]
        y = level
    return moves + [(0.01, -y)]


def stairs(direction: str = "up", rise: float = STAIR_RISE_M, tread: float = STAIR_TREAD_M,
           count: int = STAIR_COUNT) -> list:
    """A flight of ``count`` steps (vertical risers of ``rise`` m, treads of ``tread`` m), ``up`` or ``down``,
    with a landing of 1 m at its end."""
    if direction not in ("up", "down"):
        raise ConfigError(f"stairs: direction must be 'up' or 'down', got {direction!r}")
    _positive("stair rise", rise)
    _positive("stair tread", tread)
    if int(count) != count or count < 1:
        raise ConfigError(f"stairs: count must be a positive integer, got {count!r}")
    dy = rise if direction == "up" else -rise
    moves = []
    for _ in range(int(count)):
        moves += [(0.0, dy), (tread, 0.0)]
    return moves + [(1.0, 0.0)]


def course(seed: int) -> Terrain:
    """The mixed course of ``ProsthesisTerrain-v0``: flat, then in a seeded order a ramp up and one
    down of 5–10 %, rough ground of ±2 cm and a short flight of stairs (up or down), flat between."""
    rng = np.random.default_rng(seed)
    parts = [lambda: ramp(float(rng.uniform(5, 10)), 6.0), lambda: ramp(-float(rng.uniform(5, 10)), 6.0),
             lambda: rough(0.02, 6.0, seed=int(rng.integers(2 ** 31))),
             lambda: stairs(str(rng.choice(["up", "down"])), count=4)]
    sections = [flat(LEAD_IN_M)]
    for k in rng.permutation(len(parts)):
        sections += [parts[k](), flat(2.0)]
    return _join(sections + [flat(SECTION_M)], name=f"course:{seed}")


def parse(spec) -> Terrain:
    """A terrain from a spec string (module docstring), a :class:`Terrain`, or None (flat)."""
    if spec is None or isinstance(spec, Terrain):
        return spec if spec is not None else Terrain.flat()
    if not isinstance(spec, str):
        raise ConfigError(f"terrain: expected a spec string such as 'ramp:+5', got {type(spec).__name__}")
    kind, _, arg = spec.strip().partition(":")
    if kind == "flat" and not arg:
        return Terrain.flat()
    if kind == "stairs":
        return _join([flat(LEAD_IN_M), stairs(arg), flat(SECTION_M)], name=spec)
    if kind in ("ramp", "rough", "course"):
        try:
            value = int(arg) if kind == "course" else float(arg)
        except ValueError:
            raise ConfigError(f"terrain {spec!r}: {kind}'s argument {arg!r} is not a number") from None
        if kind == "course":
            return course(value)
        return _join([flat(LEAD_IN_M), ramp(value) if kind == "ramp" else rough(value)], name=spec)
    raise ConfigError(f"terrain {spec!r}: expected flat, ramp:GRADE_PCT, rough:AMPLITUDE_M, stairs:up|down "
                      "or course:SEED")


def _positive(label: str, value: float) -> None:
    if not (np.isfinite(value) and value > 0):
        raise ConfigError(f"{label}: must be > 0, got {value!r}")
