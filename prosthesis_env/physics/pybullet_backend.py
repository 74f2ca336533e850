"""The PyBullet backend: the same :class:`MultibodyModel`, simulated by Bullet's Featherstone
multibody and its sequential-impulse contact solver, to cross-check the in-house LCP stepper.

Nothing here keeps a copy of the patient: :func:`model_to_urdf` writes the model description to a
URDF string at run time, which is loaded from a private temporary file (written under a temporary
name, renamed, loaded, deleted).

How the planar model becomes a Bullet multibody
-----------------------------------------------

* **Frames.** Model x (forward) is Bullet X, model y (up) is Bullet Z.  For a right-handed map the
  model's out-of-plane z axis is Bullet −Y (X × Z = −Y), so a counter-clockwise model angle is a
  positive rotation about Bullet's −Y axis: every revolute joint gets ``axis="0 -1 0"`` and the
  joint coordinate equals the model's coordinate, sign included (tested:
  ``test_pitch_sign_and_frames``).  A prismatic axis (ax, ay) becomes (ax, 0, ay).
* **Planar root.** Bullet has no planar joint.  The model's floating base already is the chain
  world → prismatic x → prismatic y (Bullet z) → revolute pitch, so the URDF is that chain on a
  fixed world link (``useFixedBase``): Bullet joint index == model coordinate index, and Bullet's
  mass matrix is the model's n × n one.  The two slider bodies are massless in the model; Bullet
  gets ``slider_mass`` (default 1e-6 kg, inertia 1e-6 kg·m²) so that no link is degenerate.  That
  adds 2e-6 kg to A[0, 0] and 1e-6 kg to A[1, 1] (relative 3e-8 of the 71.5 kg patient), nothing
  else; :func:`bullet_model` returns the model with exactly the masses Bullet simulates, so a
  comparison can be exact.  Out-of-plane inertias (ixx, izz) equal the in-plane one: every joint
  axis is parallel to Bullet Y, so they never enter the planar dynamics.
* **Damping and sleeping off.** Bullet's default body damping (0.04) and the joint damping are
  set to 0 and sleeping is disabled, so the dynamics are the model's and nothing else; the joint
  velocity cap is raised to ``max_joint_velocity`` (1000) so no velocity is clipped in practice.
  (pybullet silently drops a whole ``changeDynamics`` call on a link that names a body-wide
  setting such as ``linearDamping``; those go on the base, and the constructor checks that the
  per-link settings took.)
* **Joint inputs.** Every default velocity motor is disabled (VELOCITY_CONTROL, force 0) and
  each sub-step sends TORQUE_CONTROL forces τ + τ_imp, computed in Python from Bullet's state.
  The impedance τ_imp = K (q_ref − q) − B (v − v_ref) (with the prosthesis spring–damper of
  ``model.passive`` added as in :meth:`combine_passive`) is applied either

  - ``impedance="implicit"`` (default), like the in-house stepper: evaluated at the predicted
    end-of-step state, τ_imp = K (q_ref − q − h v⁺) − B (v⁺ − v_ref), where v⁺ solves
    (A + h² K + h B) v⁺ = A v + h (τ − H + K (q_ref − q) + B v_ref) + Jᵀ λ, J v⁺ = 0, with A and
    H from Bullet and J the normal and tangential rows of the vertices that carried load in the
    previous sub-step (held sticking) and of the joint limits the prediction would cross.  This
    is the in-house step's equation with its active contacts assumed to stick (a "stable PD",
    Tan, Liu & Turk 2011, made contact-aware); Bullet then solves its own contact problem under
    that torque.  In flight it reproduces the in-house step to rounding (1e-14 over 200 steps,
    ``test_flight_matches_in_house_step_by_step``); on the ground it differs only while contacts
    change mode, and not at all at rest.  Without the contact rows the prediction lets the light
    foot swing freely and the ankle PD acts several times softer than commanded: the
    standing patient tips backwards.  Any k and β the agent commands stay stable at h = 1 ms.
  - ``impedance="explicit"``: evaluated at the start of the sub-step (cheaper; stable only while
    h·B/I and h²·K/I are small: with the standing controller's ankle gains a 0.7 kg foot in the
    air diverges within 10 ms, measured; on the ground the contacts hold it).

  Bullet's POSITION_CONTROL motor is not used: it is a velocity constraint whose gains are not a
  stiffness and a damping in N/m and N·s/m, so it could not reproduce the model's k and β.
* **Joint limits.** The URDF carries no limits ("continuous" revolute joints, prismatic limits
  lower > upper); each finite limit of the model is added with ``changeDynamics(jointLowerLimit,
  jointUpperLimit)``, which installs Bullet's ``btMultiBodyJointLimitConstraint``: a unilateral
  row solved with the contacts (not a penalty spring), enforced under torque control too.  Unlike
  the in-house row it is not speculative: it acts once the limit is crossed, so a joint reaching
  its limit at speed v overshoots it by up to v·h (6 mrad for a knee at 6 rad/s) and is brought
  back by the non-contact ERP ``limit_erp`` (0.2 a step, without rebound;
  ``test_joint_limits_hold_under_torque_control``).
* **Contacts.** Each contact vertex is a sphere of radius ``vertex_radius`` (1 mm) centred at the
  vertex, and the ground plane lies at z = −``vertex_radius``: the sphere–plane gap then equals the
  vertex height exactly, at any foot angle, so heel and toe touch where the in-house ones do (the
  contact point, and so the friction's lever, is 1 mm below the vertex).  Bullet combines friction
  as the product of the two bodies' coefficients: plane μ = ``model.mu``, spheres 1; restitution
  likewise (plane ε = ``model.restitution``, spheres 1).  Two friction directions per contact
  (``enableConeFriction=0``): with every velocity in the X–Z plane one of them is X, so the planar
  Coulomb law |ft| ≤ μ fn is exact, as in the in-house LCP (a sliding block sits on the cone,
  ``test_sliding_block_friction``).  No friction anchor (friction acts on velocities, as in the
  in-house LCP).  Contacts within Bullet's contact breaking threshold (2 cm) enter the solver with
  the speculative bias gap/h, the in-house Signorini row's φ/h.
* **Solver.** Fixed step h, one ``stepSimulation`` per sub-step (numSubSteps 0), Bullet's
  sequential impulse (projected Gauss–Seidel) solver with ``solver_iterations`` (50) iterations,
  all of them run (``solver_residual`` 0): Bullet's early exit on a small residual stopped the
  solver before the stiff heel-toe problem of a 70 kg body on 0.7 kg feet had converged, leaving
  1.1 mm of steady penetration and vertex forces up to 12 N off the converged ones.
  Contact ERP ``contact_erp`` (0.2: a penetration is corrected over about 5 steps), friction ERP
  0, no contact slop, no split impulse, deterministic pair order.
* **Contact forces.** After each sub-step ``getContactPoints`` gives each manifold point's normal
  force and its two lateral friction forces (impulse / h); each is assigned to the nearest vertex
  of its link, the friction projected on X.  ``StepInfo.normal_force`` and ``tangential_force``
  are the mean force of each vertex over the sub-steps, as in the in-house backend;
  :attr:`last_impulses` are the last sub-step's impulses (force × h).

Every named quantity (poses, vertex Jacobians, A and H, centre of mass, energy) comes from Bullet
(``getLinkStates``, ``calculateJacobian``, ``calculateMassMatrix``, ``calculateInverseDynamics``),
so comparing them with the in-house ones checks the in-house dynamics.  Two pybullet details:
poses are taken from the links' centre-of-mass pose (exact in double precision), not from the
"URDF link frame" items, which pybullet composes in single precision (3e-8 m errors measured);
``calculateJacobian`` takes its point in the link (URDF) frame, not about the centre of mass as
its guide says (measured against the in-house Jacobians to 1e-16).  A query at an explicit ``q``
sets Bullet's joints to it and restores them bit for bit afterwards; Bullet's next solves may still
differ by about 1e-7 from a run without the query (as after any ``resetJointState``), so query
before :meth:`reset` or with ``q=None`` where bit-identical trajectories matter.

Bullet reports no solver status: a step is "solved" unless the inputs or the state turn
non-finite or a joint speed reaches Bullet's cap ``max_joint_velocity`` (both "nonfinite":
:class:`PhysicsError`, or only the status with ``raise_on_failure=False``).

This backend is far slower than the in-house one (several Python calls into Bullet per sub-step;
see :func:`prosthesis_env.commands.bench.bench_pybullet_stand`): it is for cross-checking, not for training.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
from xml.sax.saxutils import quoteattr

import numpy as np
import pybullet as p
from scipy.linalg.lapack import dposv as _dposv

from .backend import PhysicsError, StepInfo, checked_state, joint_vector, step_failure_message

IMPEDANCE_MODES = ("implicit", "explicit")
SLIDER_MASS = 1e-6  # kg (and kg·m²): what a massless model body weighs in Bullet
VERTEX_RADIUS = 1e-3  # m


def bullet_model(model, slider_mass: float = SLIDER_MASS):
    """``model`` with the masses Bullet simulates: each massless body gets ``slider_mass`` kg (its
    centre of mass at its frame origin) and any body without inertia ``slider_mass`` kg·m².  For
    the biped that is the two base sliders only.  Use it for exact comparisons."""
    bodies = []
    for b in model.bodies:
        if b.mass <= 0.0:
            b = dataclasses.replace(b, mass=slider_mass, com=(0.0, 0.0))
        if b.inertia <= 0.0:
            b = dataclasses.replace(b, inertia=slider_mass)
        bodies.append(b)
    return dataclasses.replace(model, bodies=tuple(bodies))


def _f(x: float) -> str:
    return repr(float(x))


def model_to_urdf(model, slider_mass: float = SLIDER_MASS, vertex_radius: float = VERTEX_RADIUS) -> str:
    """The URDF text of ``model`` (frames and conventions: see the module docstring)."""
    bm = bullet_model(model, slider_mass)
    names = [f"b{i}_{b.name}" for i, b in enumerate(bm.bodies)]
    out = ['<?xml version="1.0"?>', f"<robot name={quoteattr(model.name)}>", '  <link name="world"/>']
    for i, b in enumerate(bm.bodies):
        inertia = b.inertia
        out.append(f"  <link name={quoteattr(names[i])}>")
        out.append(f'    <inertial><origin xyz="{_f(b.com[0])} 0 {_f(b.com[1])}" rpy="0 0 0"/>'
                   f'<mass value="{_f(b.mass)}"/>'
                   f'<inertia ixx="{_f(inertia)}" iyy="{_f(inertia)}" izz="{_f(inertia)}" '
                   'ixy="0" ixz="0" iyz="0"/></inertial>')
        for v in model.vertices:
            if v.body == i:
                out.append(f'    <collision name={quoteattr(v.name)}><origin xyz="{_f(v.position[0])} 0 '
                           f'{_f(v.position[1])}" rpy="0 0 0"/><geometry><sphere radius="{_f(vertex_radius)}"/>'
                           '</geometry></collision>')
        out.append("  </link>")
    for i, j in enumerate(model.joints):
        parent = "world" if j.parent < 0 else names[j.parent]
        if j.kind == "revolute":
            kind, axis = "continuous", "0 -1 0"
        else:
            a = np.asarray(j.axis, float) / math.hypot(*j.axis)
            kind, axis = "prismatic", f"{_f(a[0])} 0 {_f(a[1])}"
        out.append(f"  <joint name={quoteattr(j.name)} type=\"{kind}\"><parent link={quoteattr(parent)}/>"
                   f"<child link={quoteattr(names[i])}/><origin xyz=\"{_f(j.origin[0])} 0 {_f(j.origin[1])}\" "
                   f"rpy=\"0 0 0\"/><axis xyz=\"{axis}\"/>"
                   # lower > upper: no limit here; the model's limits are added by changeDynamics
                   + ('<limit lower="1" upper="-1" effort="0" velocity="0"/>' if kind == "prismatic" else "")
                   + '<dynamics damping="0" friction="0"/></joint>')
    out.append("</robot>")
    return "\n".join(out) + "\n"


def _load_urdf_text(text: str, client: int, flags: int) -> int:
    """Load URDF ``text``: written to a private temporary directory under a temporary name,
    renamed into place (atomic), loaded, and deleted with the directory."""
    with tempfile.TemporaryDirectory(prefix="prosthesis_urdf_") as tmp:
        final = os.path.join(tmp, "model.urdf")
        part = final + ".part"
        with open(part, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(part, final)
        body = p.loadURDF(final, useFixedBase=True, flags=flags, physicsClientId=client)
    if body < 0:
        raise RuntimeError("pybullet could not load the generated URDF")
    return body


def _spd_solve(M, b):
    """Solve M x = b for a symmetric positive definite M (LAPACK dposv: small, low overhead)."""
    _, x, info = _dposv(M, b)
    if info != 0:
        raise np.linalg.LinAlgError(f"matrix not positive definite (dposv info {info})")
    return x


def _angle_of(quat) -> float:
    """Planar angle (CCW about the model's z = Bullet −Y) of a Bullet quaternion (x, y, z, w)."""
    return 2.0 * math.atan2(-quat[1], quat[3])


class PyBulletBackend:
    """A :class:`MultibodyModel` simulated by PyBullet, behind the in-house backend's interface.

    Arguments: ``h`` step (s, default 1 ms); ``impedance`` "implicit" (default) or "explicit"
    (how K, B act, see the module docstring); ``solver_iterations`` (50), ``contact_erp`` (0.2),
    ``limit_erp`` (0.2), ``solver_residual`` (0: run every iteration): Bullet's constraint solver;
    ``vertex_radius`` (m) of the contact spheres; ``slider_mass`` (kg) of the model's massless
    bodies; ``max_joint_velocity`` (rad/s or m/s, Bullet's cap); ``raise_on_failure``: raise
    :class:`PhysicsError` on a diverged state (non-finite, or a speed at the cap; else only report
    it in :class:`StepInfo`).  One DIRECT PyBullet client per instance; :meth:`close` (or the
    end of a ``with`` block, or garbage collection) disconnects it.
    """

    name = "pybullet"

    def __init__(self, model, h: float = 1e-3, impedance: str = "implicit", solver_iterations: int = 50,
                 contact_erp: float = 0.2, limit_erp: float = 0.2, solver_residual: float = 0.0,
                 vertex_radius: float = VERTEX_RADIUS, slider_mass: float = SLIDER_MASS,
                 max_joint_velocity: float = 1000.0, raise_on_failure: bool = True):
        if not (np.isfinite(h) and h > 0):
            raise ValueError(f"h: time step must be finite and > 0, got {h!r}")
        if impedance not in IMPEDANCE_MODES:
            raise ValueError(f"impedance: choose one of {IMPEDANCE_MODES}, got {impedance!r}")
        if not (vertex_radius > 0 and slider_mass > 0 and solver_iterations >= 1):
            raise ValueError("vertex_radius, slider_mass and solver_iterations must be > 0")
        self.model = model
        self.n, self.nv = model.ndof, len(model.vertices)
        self.h = float(h)
        self.implicit = impedance == "implicit"
        self.vertex_radius = float(vertex_radius)
        self.slider_mass = float(slider_mass)
        self.raise_on_failure = raise_on_failure
        self._client = None
        self._client = p.connect(p.DIRECT)
        try:
            self._build(model, solver_iterations, contact_erp, limit_erp, solver_residual, max_joint_velocity)
        except BaseException:
            self.close()
            raise
        self.q = np.zeros(self.n)
        self.v = np.zeros(self.n)
        self.time = 0.0
        self.reset(self.q, self.v)

    def _build(self, model, solver_iterations, contact_erp, limit_erp, solver_residual, max_joint_velocity):
        c = self._cid = {"physicsClientId": self._client}
        p.setGravity(0.0, 0.0, -model.gravity, **c)
        p.setPhysicsEngineParameter(
            fixedTimeStep=self.h, numSubSteps=0, numSolverIterations=int(solver_iterations),
            solverResidualThreshold=float(solver_residual), contactERP=float(contact_erp),
            erp=float(limit_erp), frictionERP=0.0,
            enableConeFriction=0, contactSlop=0.0, useSplitImpulse=0, deterministicOverlappingPairs=1,
            restitutionVelocityThreshold=1e-3, enableFileCaching=0, **c)
        self.urdf = model_to_urdf(model, self.slider_mass, self.vertex_radius)
        self.body = _load_urdf_text(self.urdf, self._client, p.URDF_USE_INERTIA_FROM_FILE)
        if p.getNumJoints(self.body, **c) != self.n:
            raise RuntimeError("the Bullet multibody does not have one joint per model coordinate")
        ground = model.arrays().ground
        self._terrain = ground.shape[0] > 0
        self.ground = self._build_ground(ground)
        p.changeDynamics(self.ground, -1, lateralFriction=model.mu, restitution=model.restitution,
                         rollingFriction=0.0, spinningFriction=0.0, **c)
        self.joints = list(range(self.n))
        self._vcap = 0.999 * float(max_joint_velocity)
        # body-wide settings (pybullet ignores a whole changeDynamics call on a link that names
        # one of these, silently: keep them on the base, -1)
        p.changeDynamics(self.body, -1, linearDamping=0.0, angularDamping=0.0,
                         maxJointVelocity=float(max_joint_velocity),
                         activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING, **c)
        for i, j in enumerate(model.joints):
            p.changeDynamics(self.body, i, jointDamping=0.0, lateralFriction=1.0, restitution=1.0,
                             rollingFriction=0.0, spinningFriction=0.0, frictionAnchor=0, **c)
            if j.lower is not None or j.upper is not None:
                p.changeDynamics(self.body, i, jointLowerLimit=-1e30 if j.lower is None else float(j.lower),
                                 jointUpperLimit=1e30 if j.upper is None else float(j.upper), **c)
        # compliant vertices (heel pad and shoe): Bullet's per-link contact stiffness and damping,
        # which it turns into the same soft row as the in-house stepper (ERP = h k / (h k + c),
        # CFM = 1 / (h k + c)); every vertex of a link must then share them
        soft = {}
        for vtx in model.vertices:
            kd = (float(vtx.stiffness), float(vtx.damping))
            if soft.setdefault(vtx.body, kd) != kd:
                raise ValueError(f"pybullet backend: the vertices of body {vtx.body} differ in compliance")
        for b, (kc, cc) in soft.items():
            if kc > 0.0:
                p.changeDynamics(self.body, b, contactStiffness=kc, contactDamping=cc, **c)
        for i in range(self.n):  # pybullet reports no error from changeDynamics: check what took
            info = p.getDynamicsInfo(self.body, i, **c)
            if info[1] != 1.0 or info[5] != 1.0:
                raise RuntimeError(f"pybullet did not take the contact settings of link {i}")
            if i in soft and soft[i][0] > 0.0 and (info[9] != soft[i][0] or info[8] != soft[i][1]):
                raise RuntimeError(f"pybullet did not take the contact stiffness of link {i}")
        p.setJointMotorControlArray(self.body, self.joints, p.VELOCITY_CONTROL,
                                    targetVelocities=[0.0] * self.n, forces=[0.0] * self.n, **c)
        self.link_mass = np.array([p.getDynamicsInfo(self.body, i, **c)[0] for i in range(self.n)])
        # vertices per link, in the link (URDF, = model body) frame
        self._vbody = np.array([v.body for v in model.vertices], dtype=np.int64)
        self._vpos = np.array([v.position for v in model.vertices], dtype=float).reshape(-1, 2)
        self._link_vertices = {int(b): [k for k in range(self.nv) if self._vbody[k] == b]
                               for b in set(self._vbody.tolist())}
        self._multi_links = sorted(b for b, ks in self._link_vertices.items() if len(ks) > 1)
        self._contact_links = sorted(self._link_vertices)
        self._com = {i: tuple(b.com) for i, b in enumerate(bullet_model(model, self.slider_mass).bodies)}
        self._lower = np.array([-np.inf if j.lower is None else j.lower for j in model.joints])
        self._upper = np.array([np.inf if j.upper is None else j.upper for j in model.joints])
        self._limited = np.flatnonzero(np.isfinite(self._lower) | np.isfinite(self._upper))
        self._lower_l, self._upper_l = self._lower[self._limited], self._upper[self._limited]
        self._vbody_list = [int(b) for b in self._vbody]
        self._vpos_list = [tuple(map(float, xy)) for xy in self._vpos]
        # the passive elements (prosthesis spring–damper) as a base impedance
        self.passive_K = np.zeros(self.n)
        self.passive_B = np.zeros(self.n)
        self.passive_ref = np.zeros(self.n)
        for j, k, beta, rest in model.passive:
            self.passive_K[j], self.passive_B[j], self.passive_ref[j] = k, beta, rest
        self._zeros = np.zeros(self.n)
        self._diag = np.diag_indices(self.n)
        self._frames = None  # contact links' frames at the current state (None: not computed)
        self._zero_list = [0.0] * self.n
        self._pn = np.zeros(self.nv)
        self._pt = np.zeros(self.nv)
        self._vn = np.tile([0.0, 1.0], (self.nv, 1))  # each vertex's last contact normal (model x, y)

    def _build_ground(self, ground):
        """The ground: a plane at z = −``vertex_radius``, or for a terrain profile (model/terrain.py)
        one static box per segment whose face lies ``vertex_radius`` below it, a riser's too (so a
        sphere's gap is the in-house stepper's signed distance wherever a face is nearest)."""
        c, r = self._cid, self.vertex_radius
        if ground.shape[0] == 0:
            plane = p.createCollisionShape(p.GEOM_PLANE, planeNormal=[0, 0, 1], **c)
            return p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=plane, basePosition=[0.0, 0.0, -r], **c)
        g = ground.copy()
        g[0, 0], g[-1, 0] = g[1, 0] - 100.0, g[-2, 0] + 100.0  # Bullet's boxes need no 10-km run
        half_t = 0.1  # the boxes' half thickness (m)
        ext, pos, orn = [], [], []
        for (ax, ay), (bx, by) in zip(g[:-1], g[1:]):
            length = math.hypot(bx - ax, by - ay)
            if length == 0.0:
                continue
            th = math.atan2(by - ay, bx - ax)
            nx, ny = -math.sin(th), math.cos(th)
            d = half_t + r
            ext.append([0.5 * length, 0.5, half_t])
            pos.append([0.5 * (ax + bx) - d * nx, 0.0, 0.5 * (ay + by) - d * ny])
            # a model angle θ (counter-clockwise in x–y) is a turn of −θ about Bullet's Y
            orn.append([0.0, math.sin(-0.5 * th), 0.0, math.cos(-0.5 * th)])
        shape = p.createCollisionShapeArray([p.GEOM_BOX] * len(ext), halfExtents=ext, collisionFramePositions=pos,
                                            collisionFrameOrientations=orn, **c)
        return p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape, basePosition=[0.0, 0.0, 0.0], **c)

    # ---- lifetime ------------------------------------------------------------------------
    def close(self):
        """Disconnect this backend's PyBullet client (idempotent)."""
        cid, self._client = getattr(self, "_client", None), None
        if cid is not None:
            try:
                p.disconnect(physicsClientId=cid)
            except Exception:  # noqa: BLE001 - already gone (interpreter shutdown)
                pass

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` disconnected the client."""
        return getattr(self, "_client", None) is None

    def __del__(self):
        self.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---- state ---------------------------------------------------------------------------
    def _read(self):
        states = p.getJointStates(self.body, self.joints, **self._cid)
        for i, s in enumerate(states):
            self.q[i] = s[0]
            self.v[i] = s[1]

    def _write(self, q, v):
        self._frames = None
        for i in range(self.n):
            p.resetJointState(self.body, i, float(q[i]), float(v[i]), **self._cid)

    def reset(self, q, v=None, time: float = 0.0):
        q, v = checked_state(q, v, self.n)
        self._write(q, v)
        self._read()
        self.time = float(time)
        self._pn[:] = 0.0
        self._pt[:] = 0.0

    def get_state(self):
        return self.q.copy(), self.v.copy()

    def snapshot(self) -> dict:
        """What a run continues from, as plain data (picklable; a Bullet client is not): the joint
        state, the time, the last sub-step's per-vertex impulses (they choose the next implicit
        prediction's contact rows) and the contact links' frames cached with them."""
        return {"q": self.q.copy(), "v": self.v.copy(), "time": float(self.time), "pn": self._pn.copy(),
                "pt": self._pt.copy(), "frames": None if self._frames is None else dict(self._frames)}

    def restore(self, snap: dict) -> None:
        """Continue from :meth:`snapshot` ``snap`` (of a backend of the same model and options, e.g.
        in another process).  The joints are set with ``resetJointState``; Bullet keeps no other
        state that the next steps depend on here: a fresh backend restored from a snapshot steps
        bit for bit like the original (measured over 5 s of walking from several start times,
        ``tests/test_walk_backends.py``)."""
        self.reset(snap["q"], snap["v"], snap["time"])
        self._pn[:] = snap["pn"]
        self._pt[:] = snap["pt"]
        self._frames = None if snap["frames"] is None else dict(snap["frames"])

    class _At:
        """Context: Bullet's state temporarily set to (q, v), restored on exit."""

        def __init__(self, sim, q, v):
            self.sim, self.q, self.v = sim, q, v

        def __enter__(self):
            s = self.sim
            self.saved = None
            if self.q is not None or self.v is not None:
                self.saved = (s.q.copy(), s.v.copy())
                q = s.q if self.q is None else np.asarray(self.q, float)
                v = s.v if self.v is None else np.asarray(self.v, float)
                s._write(q, v)
            return s

        def __exit__(self, *exc):
            if self.saved is not None:
                self.sim._write(*self.saved)

    # ---- stepping ------------------------------------------------------------------------
    def combine_passive(self, K, B, qr):
        """Add the passive elements to an impedance (K, B, q_ref), keeping the combined equilibrium."""
        Kp, Bp, rp = self.passive_K, self.passive_B, self.passive_ref
        Kt = K + Kp
        with np.errstate(invalid="ignore", divide="ignore"):
            ref = np.where(Kt > 0, (K * qr + Kp * rp) / np.where(Kt > 0, Kt, 1.0), qr)
        return Kt, B + Bp, ref

    def _link_frames(self, links, compute_fk: int = 0):
        """World origin (x, y) and angle of the given links' frames.  From the centre-of-mass pose
        (``getLinkStates`` items 0, 1, exact in double), not the URDF-frame items 4, 5, which
        pybullet composes in single precision (errors of 3e-8 m were measured)."""
        out = {}
        for b, st in zip(links, p.getLinkStates(self.body, links, computeForwardKinematics=compute_fk,
                                                **self._cid)):
            th = _angle_of(st[1])
            c, s = math.cos(th), math.sin(th)
            cx, cy = self._com[b]
            out[b] = (st[0][0] - (c * cx - s * cy), st[0][2] - (s * cx + c * cy), th)
        return out

    def _contact_rows(self):
        """Rows [Jn; Jt] (2m, n) of the m vertices that carried load in the last sub-step: Bullet's
        ``calculateJacobian`` of their link's frame, shifted to the vertex (None if m = 0)."""
        pn = self._pn
        active = [k for k in range(self.nv) if pn[k] > 0.0]
        if not active:
            return None
        if self._frames is None:
            self._frames = self._link_frames(self._contact_links)
        ql = self.q.tolist()
        m = len(active)
        J = np.empty((2 * m, self.n))
        jac = {}
        for r, k in enumerate(active):
            b = self._vbody_list[k]
            if b not in jac:
                lin, ang = p.calculateJacobian(self.body, b, [0.0, 0.0, 0.0], ql, self._zero_list,
                                               self._zero_list, **self._cid)
                lin = np.array(lin)
                jac[b] = (lin[0], lin[2], -np.array(ang[1]))
            jx, jy, jw = jac[b]
            th = self._frames[b][2]
            c, s = math.cos(th), math.sin(th)
            lx, ly = self._vpos_list[k]
            # the vertex's offset from the link origin, in the world: d(x, y) = J_o + ω × offset
            J[r] = jy + (c * lx - s * ly) * jw
            J[m + r] = jx - (s * lx + c * ly) * jw
            if self._terrain:  # to the contact's normal and tangent (ny, -nx)
                nx, ny = self._vn[k]
                J[r], J[m + r] = nx * J[m + r] + ny * J[r], ny * J[m + r] - nx * J[r]
        return J

    def _impedance_torque(self, c0, K, B, d):
        """Joint forces τ + τ_imp for this sub-step (module docstring, "Joint inputs").

        c0 = τ + K q_ref + B v_ref and d = h² K + h B, fixed over a call to :meth:`step`.
        """
        q, v, h = self.q, self.v, self.h
        if not self.implicit:
            return c0 - K * q - B * v
        A, H = self.mass_matrix_and_bias()
        r = A @ v + h * (c0 - H - K * q)
        Ahat = A  # in place: A is not needed below
        Ahat[self._diag] += d
        vplus = _spd_solve(Ahat, r)
        J = self._contact_rows()
        if self._limited.size:
            # joint limits the contact-free prediction would cross are held too (at zero velocity)
            qn = q[self._limited] + h * vplus[self._limited]
            lim = self._limited[(qn < self._lower_l) | (qn > self._upper_l)]
            if lim.size:
                E = np.zeros((lim.size, self.n))
                E[np.arange(lim.size), lim] = 1.0
                J = E if J is None else np.vstack([J, E])
        if J is not None:
            X = _spd_solve(Ahat, J.T)
            S = J @ X
            # heel and toe of a flat foot have equal friction rows, so S is singular: a relative
            # regularisation of 1e-10 picks one of the equivalent answers
            S.flat[:: S.shape[0] + 1] += 1e-10 * max(float(S.diagonal().max()), 1e-30)
            vplus = vplus - X @ _spd_solve(S, J @ vplus)
        return c0 - K * (q + h * vplus) - B * vplus

    def _collect_contacts(self, pn, pt):
        """Per-vertex normal and tangential impulse (N·s) of the last sub-step."""
        pts = p.getContactPoints(bodyA=self.body, bodyB=self.ground, **self._cid)
        pn[:] = 0.0
        pt[:] = 0.0
        self._frames = None
        if not pts:
            return
        self._frames = frames = self._link_frames(self._contact_links)
        h, r = self.h, self.vertex_radius
        vpos = self._vpos
        for cp in pts:
            ks = self._link_vertices.get(cp[3])
            if not ks:
                continue
            k = ks[0]
            if len(ks) > 1:  # the nearest vertex, in the link frame, to the sphere centre (point + r n)
                x0, y0, th = frames[cp[3]]
                c, s = math.cos(th), math.sin(th)
                cx = cp[5][0] + r * cp[7][0] - x0
                cy = cp[5][2] + r * cp[7][2] - y0
                lx, ly = c * cx + s * cy, -s * cx + c * cy
                best = np.inf
                for kk in ks:
                    d = (vpos[kk, 0] - lx) ** 2 + (vpos[kk, 1] - ly) ** 2
                    if d < best:
                        best, k = d, kk
            pn[k] += cp[9] * h
            if self._terrain:
                # along the ground's tangent (ny, -nx) at the contact (Bullet's normal on the ground, B)
                nx, ny = cp[7][0], cp[7][2]
                self._vn[k] = (nx, ny)
                pt[k] += (cp[10] * (cp[11][0] * ny - cp[11][2] * nx) + cp[12] * (cp[13][0] * ny - cp[13][2] * nx)) * h
            else:
                pt[k] += (cp[10] * cp[11][0] + cp[12] * cp[13][0]) * h

    def step(self, tau=None, stiffness=None, damping=None, q_ref=None, v_ref=None, nsteps: int = 1,
             include_passive: bool = True) -> StepInfo:
        """Advance ``nsteps`` sub-steps of h under these inputs (each (n,) or None for zeros).

        ``include_passive`` adds the model's passive elements (the prosthesis spring–damper) to
        the given impedance; pass False when the caller sets that coordinate's K, B, q_ref itself.
        """
        z, n = self._zeros, self.n
        tau = z if tau is None else joint_vector(tau, n, "tau")
        K = z if stiffness is None else joint_vector(stiffness, n, "stiffness")
        B = z if damping is None else joint_vector(damping, n, "damping")
        qr = z if q_ref is None else joint_vector(q_ref, n, "q_ref")
        vr = z if v_ref is None else joint_vector(v_ref, n, "v_ref")
        if include_passive:
            K, B, qr = self.combine_passive(K, B, qr)
        stiff = bool(np.any(K != 0.0) or np.any(B != 0.0))
        c0 = tau + K * qr + B * vr
        d = self.h * self.h * K + self.h * B
        pn_sum, pt_sum = np.zeros(self.nv), np.zeros(self.nv)
        done, status = 0, "solved"
        c = self._cid
        for _ in range(int(nsteps)):
            try:
                u = self._impedance_torque(c0, K, B, d) if stiff else tau
            except np.linalg.LinAlgError:  # A + h²K + hB not positive definite (a negative gain)
                status = "not_spd"
                break
            if not np.all(np.isfinite(u)):
                status = "nonfinite"
                break
            p.setJointMotorControlArray(self.body, self.joints, p.TORQUE_CONTROL, forces=u.tolist(), **c)
            p.stepSimulation(**c)
            self._read()
            done += 1
            self._collect_contacts(self._pn, self._pt)
            pn_sum += self._pn
            pt_sum += self._pt
            # Bullet clips joint speeds at its cap: reaching it means the run diverged
            if not (np.all(np.isfinite(self.q)) and np.all(np.abs(self.v) < self._vcap)):
                status = "nonfinite"
                break
        self.time += done * self.h
        denom = max(done, 1) * self.h
        info = StepInfo(status, done, 0, 0, 0, pn_sum / denom, pt_sum / denom)
        if not info.ok and self.raise_on_failure:
            raise PhysicsError(step_failure_message(status, self.time), status, self.time)
        return info

    # ---- named quantities (all from Bullet) -----------------------------------------------
    def _link_states(self):
        return p.getLinkStates(self.body, self.joints, computeForwardKinematics=1, **self._cid)

    def body_poses(self, q=None):
        """(n, 3): x, y (m) of each body frame origin and its angle (rad)."""
        with self._At(self, q, None):
            fr = self._link_frames(self.joints, 1)
        return np.array([fr[i] for i in self.joints])

    def vertex_positions(self, q=None):
        poses = self.body_poses(q)
        out = np.zeros((self.nv, 2))
        for k in range(self.nv):
            x, y, th = poses[self._vbody[k]]
            c, s = math.cos(th), math.sin(th)
            lx, ly = self._vpos[k]
            out[k] = (x + c * lx - s * ly, y + s * lx + c * ly)
        return out

    def vertex_jacobians(self, q=None):
        """Vertex positions (nv, 2), Jn (nv, n) = d height/dq, Jt (nv, n) = d x/dq (Bullet's
        ``calculateJacobian``)."""
        qq = self.q if q is None else np.asarray(q, float)
        vxy = self.vertex_positions(q)
        Jn, Jt = np.zeros((self.nv, self.n)), np.zeros((self.nv, self.n))
        ql = qq.tolist()
        for k in range(self.nv):
            lin, _ = p.calculateJacobian(self.body, int(self._vbody[k]),
                                         [float(self._vpos[k, 0]), 0.0, float(self._vpos[k, 1])],
                                         ql, self._zero_list, self._zero_list, **self._cid)
            Jt[k] = lin[0]
            Jn[k] = lin[2]
        return vxy, Jn, Jt

    def mass_matrix_and_bias(self, q=None, v=None):
        """A(q) (n, n) from ``calculateMassMatrix`` and H(q, v) (n,) from
        ``calculateInverseDynamics`` at zero acceleration, so that A v̇ + H = τ + Jᵀ f."""
        q = self.q if q is None else np.asarray(q, float)
        v = self.v if v is None else np.asarray(v, float)
        ql = q.tolist()
        A = np.array(p.calculateMassMatrix(self.body, ql, **self._cid))
        H = np.array(p.calculateInverseDynamics(self.body, ql, v.tolist(), self._zero_list, **self._cid))
        return A, H

    def gravity_vector(self, q=None):
        q = self.q if q is None else np.asarray(q, float)
        return np.array(p.calculateInverseDynamics(self.body, q.tolist(), self._zero_list, self._zero_list,
                                                   **self._cid))

    def center_of_mass(self, q=None):
        with self._At(self, q, None):
            st = self._link_states()
        com = np.array([[s[0][0], s[0][2]] for s in st])
        return (self.link_mass[:, None] * com).sum(0) / self.link_mass.sum()

    def energy(self, q=None, v=None):
        """(kinetic, potential) mechanical energy in J (passive springs not included)."""
        qq = self.q if q is None else np.asarray(q, float)
        vv = self.v if v is None else np.asarray(v, float)
        A, _ = self.mass_matrix_and_bias(qq, vv)
        with self._At(self, q, None):
            st = self._link_states()
        zc = np.array([s[0][2] for s in st])
        return 0.5 * float(vv @ A @ vv), float(self.model.gravity * (self.link_mass * zc).sum())

    @property
    def last_impulses(self):
        """Normal and tangential impulse (N·s) of each vertex in the last sub-step."""
        return self._pn.copy(), self._pt.copy()
