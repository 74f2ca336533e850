"""The paper's two-body drop (§3) as a :class:`~prosthesis_env.model.multibody.MultibodyModel`.

The same classes as the biped (:mod:`prosthesis_env.model.biped`), so the drop runs on any backend
built from a model description (the in-house LCP stepper first of all).

=====  ======  =========================================================  ====
index  name    coordinate                                                 unit
=====  ======  =========================================================  ====
0      base_y  prismatic along world y: height ``q0`` of the base's com   m
1      pylon   prismatic along y, relative to the base: ``q1 - q0``       m
=====  ======  =========================================================  ====

* Body 0, ``base`` (the prosthesis base/foot, mass ``m0``): its frame origin is its centre of
  mass, at height ``q0``.
* Body 1, ``stump`` (socket + stump + half the patient, mass ``m1``): its frame origin is its
  centre of mass, at height ``q0 + (q1 - q0) = q1``.
* The paper's spring–damper is the model's ``passive`` element on coordinate 1: stiffness
  ``k_value``, damping ``beta_value``, rest ``d_m = d2 + d4 + l0`` (the spring at its rest length).
  The generalized force on coordinate 1 is then ``-k (q1 - q0 - d_m) - β (q1' - q0')`` = ``-T`` of
  :mod:`prosthesis_env.drop`, and it does no work on coordinate 0 (an internal force).
* One contact vertex, ``sole``, on the base at ``(0, -d1)``: with the ground at y = 0 the contact
  condition is ``q0 = d1``, as in the paper.  Restitution is ``eps``.
* Both joints are prismatic, so the bodies need no rotational inertia (0): the mass matrix
  ``A = [[m0 + m1, m1], [m1, m1]]`` has determinant ``m0 m1 > 0`` and is SPD for any positive
  masses.  There is no horizontal coordinate, so friction never acts (``mu`` is kept at the
  project's default only to keep the contact problem of the stepper the usual one; its tangent
  rows are identically zero).
"""

from __future__ import annotations

import numpy as np

from .drop_model import DropParams
from .multibody import Body, ContactVertex, Joint, MultibodyModel

__all__ = ["drop_multibody", "drop_initial_state", "BASE", "PYLON", "COORDINATES"]

#: Coordinate (= joint = body) indices.
BASE = 0
PYLON = 1
COORDINATES = ("base_y", "pylon")


def drop_multibody(params: DropParams | None = None) -> MultibodyModel:
    """The two-body drop of ``params`` (default: the paper's §3.5) as a MultibodyModel."""
    p = params if params is not None else DropParams()
    base = Body("base", p.m0, (0.0, 0.0), 0.0, segment=((0.0, -p.d1), (0.0, p.d2)))
    stump = Body("stump", p.m1, (0.0, 0.0), 0.0, segment=((0.0, -p.d4), (0.0, p.d3)))
    joints = (
        Joint("base_y", "prismatic", -1, (0.0, 0.0), (0.0, 1.0)),
        Joint("pylon", "prismatic", BASE, (0.0, 0.0), (0.0, 1.0)),
    )
    vertices = (ContactVertex("sole", BASE, (0.0, -p.d1)),)
    return MultibodyModel(
        name="paper_drop",
        bodies=(base, stump),
        joints=joints,
        vertices=vertices,
        gravity=p.g,
        restitution=p.eps,
        passive=((PYLON, p.k_value, p.beta_value, p.d_m),),
        meta={"source": "Bravo & Rengifo 2014, section 3", "coordinates": COORDINATES},
    )


def drop_initial_state(params: DropParams | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Generalized coordinates and velocities (each shape (2,)) of the drop's release state:
    ``[q0, q1 - q0]`` and zeros (both bodies at rest)."""
    p = params if params is not None else DropParams()
    return np.array([p.q0, p.q1 - p.q0]), np.zeros(2)
