"""The one model description: a planar tree of rigid bodies, each hung on one 1-DOF joint.

Both physics backends (the in-house LCP stepper and PyBullet) are built from a
:class:`MultibodyModel`; nothing downstream keeps a second copy of masses or lengths.

Conventions (every body, every backend):

* World frame: x forward (walking direction), y up, angles counter-clockwise positive.
* Body ``i`` is the child of joint ``i`` (so body index == joint index == generalized
  coordinate index).  ``parent[i] == -1`` hangs the joint on the world.  A floating planar base
  is three joints: prismatic x, prismatic y, revolute pitch (two massless bodies in between).
* Every body frame is aligned with the world when all coordinates are 0; a revolute joint turns
  its child about the joint origin, a prismatic joint slides it along ``axis`` (parent frame).
* ``origin``: the joint's position in the parent's frame (m); a body's frame origin is its joint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..config import ConfigError
from .terrain import Terrain

REVOLUTE = 0
PRISMATIC = 1
_KINDS = {"revolute": REVOLUTE, "prismatic": PRISMATIC}


@dataclass(frozen=True)
class Body:
    """A rigid body.  mass in kg, com in the body frame (m), inertia about the com (kg·m²).

    ``length`` and ``segment`` (two points in the body frame, m) only serve drawing.
    """

    name: str
    mass: float
    com: tuple[float, float]
    inertia: float
    segment: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))

    def __post_init__(self):
        for label, value in (("mass", self.mass), ("inertia", self.inertia)):
            if not math.isfinite(value) or value < 0:
                raise ConfigError(f"body {self.name!r}: {label} must be finite and >= 0, got {value!r}")
        if not all(math.isfinite(c) for c in self.com):
            raise ConfigError(f"body {self.name!r}: com must be finite, got {self.com!r}")


@dataclass(frozen=True)
class Joint:
    """A 1-DOF joint hanging body ``child`` (== its own index) on body ``parent``.

    kind: ``"revolute"`` (coordinate in rad) or ``"prismatic"`` (m, along ``axis``).
    lower/upper: joint limits (None = unlimited), enforced as unilateral constraints.
    """

    name: str
    kind: str
    parent: int
    origin: tuple[float, float] = (0.0, 0.0)
    axis: tuple[float, float] = (0.0, -1.0)
    lower: Optional[float] = None
    upper: Optional[float] = None

    def __post_init__(self):
        if self.kind not in _KINDS:
            raise ConfigError(f"joint {self.name!r}: kind must be one of {sorted(_KINDS)}, got {self.kind!r}")
        norm = math.hypot(*self.axis)
        if self.kind == "prismatic" and not (math.isfinite(norm) and norm > 0):
            raise ConfigError(f"joint {self.name!r}: axis must be a non-zero vector")
        if self.lower is not None and self.upper is not None and self.lower > self.upper:
            raise ConfigError(f"joint {self.name!r}: lower limit {self.lower} > upper limit {self.upper}")


@dataclass(frozen=True)
class ContactVertex:
    """A point of a body that may touch the flat ground y = 0 (position in the body frame, m).

    ``stiffness`` (N/m) and ``damping`` (N·s/m): the normal compliance of what lies under the
    point (heel pad and shoe sole), a Kelvin–Voigt element the stepper enforces as a soft
    constraint (docs/physics.md, "Compliant contact"); ``stiffness = 0`` is a rigid contact, which
    then takes the model's Newton restitution.
    """

    name: str
    body: int
    position: tuple[float, float]
    stiffness: float = 0.0
    damping: float = 0.0

    def __post_init__(self):
        for label in ("stiffness", "damping"):
            value = getattr(self, label)
            if not math.isfinite(value) or value < 0:
                raise ConfigError(f"vertex {self.name!r}: {label} must be finite and >= 0, got {value!r}")
        if self.damping > 0 and self.stiffness == 0:
            raise ConfigError(f"vertex {self.name!r}: damping needs a stiffness (a rigid contact has none)")


@dataclass(frozen=True)
class MultibodyModel:
    """A planar tree: bodies, joints (same indexing), contact vertices, gravity and friction.

    ``passive``: joint index -> (stiffness, damping, rest) of a passive spring–damper acting on
    that coordinate (the prosthesis element); the stepper treats it implicitly.
    """

    name: str
    bodies: tuple[Body, ...]
    joints: tuple[Joint, ...]
    vertices: tuple[ContactVertex, ...] = ()
    gravity: float = 9.81
    mu: float = 0.8
    restitution: float = 0.0
    passive: tuple[tuple[int, float, float, float], ...] = ()
    meta: dict = field(default_factory=dict, compare=False)
    #: the ground (model/terrain.py); None is the plane y = 0
    terrain: Optional[Terrain] = field(default=None, compare=False)

    def __post_init__(self):
        if len(self.bodies) != len(self.joints):
            raise ConfigError("a MultibodyModel needs one joint per body")
        for i, j in enumerate(self.joints):
            if not (-1 <= j.parent < i):
                raise ConfigError(f"joint {j.name!r}: parent {j.parent} must precede it (topological order)")
        for v in self.vertices:
            if not (0 <= v.body < len(self.bodies)):
                raise ConfigError(f"vertex {v.name!r}: body index {v.body} out of range")
        if not (math.isfinite(self.gravity) and self.gravity >= 0):
            raise ConfigError(f"gravity must be finite and >= 0, got {self.gravity!r}")
        if not (math.isfinite(self.mu) and self.mu >= 0):
            raise ConfigError(f"mu must be finite and >= 0, got {self.mu!r}")
        if not (0.0 <= self.restitution <= 1.0):
            raise ConfigError(f"restitution must be in [0, 1], got {self.restitution!r}")

    @property
    def ndof(self) -> int:
        return len(self.joints)

    @property
    def total_mass(self) -> float:
        return float(sum(b.mass for b in self.bodies))

    def joint_index(self, name: str) -> int:
        for i, j in enumerate(self.joints):
            if j.name == name:
                return i
        raise KeyError(f"no joint named {name!r}; joints: {[j.name for j in self.joints]}")

    def body_index(self, name: str) -> int:
        for i, b in enumerate(self.bodies):
            if b.name == name:
                return i
        raise KeyError(f"no body named {name!r}; bodies: {[b.name for b in self.bodies]}")

    def arrays(self) -> ModelArrays:
        return ModelArrays.from_model(self)


@dataclass(frozen=True)
class ModelArrays:
    """The model as flat float64/int64 arrays, the form the compiled kernels take.

    n = number of joints/bodies, nv = number of contact vertices.

    ==========  ===========  ====================================================
    parent      (n,) int64   parent body (-1 = world)
    jtype       (n,) int64   0 revolute, 1 prismatic
    origin      (n, 2)       joint origin in the parent frame, m
    axis        (n, 2)       unit prismatic axis in the parent frame
    mass        (n,)         kg
    com         (n, 2)       centre of mass in the body frame, m
    inertia     (n,)         about the com, kg·m²
    lower       (n,)         joint lower limit (-inf: none)
    upper       (n,)         joint upper limit (+inf: none)
    vbody       (nv,) int64  body of each contact vertex
    vpos        (nv, 2)      vertex position in its body frame, m
    vstiff      (nv,)        vertex normal stiffness, N/m (0: rigid)
    vdamp       (nv,)        vertex normal damping, N·s/m
    ground      (m, 2)       the ground profile's points, extended flat far beyond its ends
                             (model/terrain.py); no rows: the plane y = 0
    ==========  ===========  ====================================================
    """

    parent: np.ndarray
    jtype: np.ndarray
    origin: np.ndarray
    axis: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    vbody: np.ndarray
    vpos: np.ndarray
    vstiff: np.ndarray
    vdamp: np.ndarray
    gravity: float
    mu: float
    restitution: float
    ground: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    @classmethod
    def from_model(cls, model: MultibodyModel) -> ModelArrays:
        n = model.ndof
        axis = np.zeros((n, 2))
        for i, j in enumerate(model.joints):
            a = np.asarray(j.axis, float)
            axis[i] = a / np.linalg.norm(a) if np.linalg.norm(a) > 0 else a
        vb = np.array([v.body for v in model.vertices], dtype=np.int64)
        vp = np.array([v.position for v in model.vertices], dtype=float).reshape(-1, 2)
        return cls(
            parent=np.array([j.parent for j in model.joints], dtype=np.int64),
            jtype=np.array([_KINDS[j.kind] for j in model.joints], dtype=np.int64),
            origin=np.array([j.origin for j in model.joints], dtype=float).reshape(n, 2),
            axis=axis,
            mass=np.array([b.mass for b in model.bodies], dtype=float),
            com=np.array([b.com for b in model.bodies], dtype=float).reshape(n, 2),
            inertia=np.array([b.inertia for b in model.bodies], dtype=float),
            lower=np.array([-np.inf if j.lower is None else j.lower for j in model.joints], dtype=float),
            upper=np.array([np.inf if j.upper is None else j.upper for j in model.joints], dtype=float),
            vbody=vb,
            vpos=np.ascontiguousarray(vp),
            vstiff=np.array([v.stiffness for v in model.vertices], dtype=float),
            vdamp=np.array([v.damping for v in model.vertices], dtype=float),
            gravity=float(model.gravity),
            mu=float(model.mu),
            restitution=float(model.restitution),
            ground=_ground_points(model.terrain),
        )

    def kin_args(self):
        """The tuple the kinematics/dynamics kernels take (in this order)."""
        return (self.parent, self.jtype, self.origin, self.axis, self.mass, self.com, self.inertia)


#: how far beyond a profile's ends (m) its flat continuation is drawn for the kernels
_FAR_M = 1e4


def _ground_points(terrain) -> np.ndarray:
    """A terrain's points for the kernels: the profile with a flat run of ``_FAR_M`` at each end."""
    if terrain is None or terrain.is_flat:
        return np.zeros((0, 2))
    p = terrain.points
    return np.ascontiguousarray(np.vstack([[p[0, 0] - _FAR_M, p[0, 1]], p, [p[-1, 0] + _FAR_M, p[-1, 1]]]))
