"""The walking patient on the PyBullet backend: the same gait controller, stepped by Bullet.

:class:`PyBulletWalker` is a :class:`~prosthesis_env.gait.walker.Walker` whose control period is
a Python loop of physics sub-steps.  Each sub-step calls the compiled gait logic of
:mod:`prosthesis_env.gait.walk_kernel` exactly as the in-house loop does, around Bullet's step:

1. :func:`~prosthesis_env.gait.walk_kernel.pre_step` — gait controller and prosthesis device →
   joint inputs (τ, K, B, q_ref; the pylon's spring–damper is already in K, B, q_ref);
2. the joint-torque limits (below), then one :meth:`PyBulletBackend.step` of h (no passive
   elements added: they are in the inputs);
3. Bullet's (q, v) copied into the in-house backend ``self.sim``, which stays the kinematic model:
   :meth:`observation`, :meth:`initial_state`, the frames a plot draws and the forward kinematics
   of pre/post_step all read it;
4. :func:`~prosthesis_env.gait.walk_kernel.post_step` with Bullet's per-vertex normal impulses of
   the sub-step (accelerometer, gait events, the stance swap, the signals row, the fall).

Torque limits
-------------
The in-house loop runs a step, computes each implicit PD joint's *realised* torque
τ + K (q_ref − q⁺) − B v⁺ at the end-of-step state the LCP solved (impacts included) and, where it
breaks the joint's limit, redoes the step once with that joint's torque saturated explicitly.

Bullet cannot redo a step cheaply (a ``resetJointState`` perturbs its next solves), but it does not
need to: the PyBullet backend turns an implicit impedance into an explicit joint torque *before*
the step, from its predicted end-of-step state (its "stable PD", the module docstring of
:mod:`prosthesis_env.physics.pybullet_backend`), and that torque is held over the step.  So here the
prediction is made first (the backend's ``_impedance_torque``, the very computation its ``step``
makes); any actuated implicit joint whose predicted torque breaks its limit is switched to the
saturated torque explicitly and the prediction is redone for the others, until none breaks (at
most one pass per joint; one redo in the in-house loop).  The resulting torques, the pylon's
spring–damper force included, are then handed to Bullet as explicit forces (K = B = 0), so Bullet
steps with exactly the torques that were checked.  What differs from the in-house loop:

* the limit is checked on the *predicted* torque (active contacts held sticking, joint limits
  the prediction would cross held), not on the torque at the state Bullet's contact solver then
  reaches; the applied torque respects the limit exactly, but it is the prediction's
  τ + K (q_ref − q − h v̂⁺) − B v̂⁺, which differs from the in-house realised torque while contacts
  change mode (a heel strike) — the same difference as the backend's implicit impedance itself;
* the in-house loop redoes at most once (a joint that breaks its limit only after another joint's
  switch keeps its implicit PD); here the switching is repeated until every joint is within limits;
* the recorded joint torques (``tau_*`` signals) are the torques Bullet applied (in-house: the
  realised implicit torques), so the two are the same quantity.

``counts``: the sub-steps (``C_STEPS``) and the limit switches (``C_SATURATED``); Bullet reports
no fallbacks, regularised solves or pivots.

A Bullet failure (a non-finite state, a joint speed at Bullet's cap) ends the period where it
happens and is raised by :meth:`Walker.step` as on the in-house backend: a
:class:`~prosthesis_env.physics.backend.PhysicsError` after the sub-steps done are booked
(``time``, ``last_signals``).

Pickling
--------
A Bullet client cannot be pickled, but the run can: a pickled :class:`PyBulletWalker` holds the
walker's state arrays (as :class:`Walker` does) and the backend's
:meth:`~prosthesis_env.physics.pybullet_backend.PyBulletBackend.snapshot`; loading builds a new
Bullet world from the same model description and restores that state into it, and the copy walks
on bit for bit like the original (``tests/test_walk_backends.py``).  So ``pickle``, ``copy.deepcopy``
and ``ProsthesisWalk-v0(backend="pybullet")`` mid-episode work; each copy has its own client.

Agreement and the one known difference
--------------------------------------
With the default gait config both backends walk 20 s at the same speed, cadence, step length,
socket force and stump deceleration to within 1 % (``tests/test_walk_backends.py``).  They differ
in the first step, a heel strike with the knee still flexed, where Bullet bounces and scuffs
(docs/walking.md, "On PyBullet").
"""

from __future__ import annotations

import numpy as np

from ..physics.backend import PhysicsError, available_backends
from ..physics.stepper import C_SATURATED, C_STEPS, FAILED, STATUS_NAMES, model_views
from .walk_kernel import ACT, post_step, pre_step, torque_limits
from .walker import WalkConfig, Walker

_EXTRA_HINT = "pip install 'prosthesis_env[pybullet]'"
_STATUS_CODE = {name: code for code, name in STATUS_NAMES.items()}


def _import_pybullet_backend():
    try:
        from ..physics import pybullet_backend
    except ModuleNotFoundError as exc:
        if exc.name == "pybullet":
            raise ImportError(f"the pybullet walking backend needs the optional extra: {_EXTRA_HINT}") from exc
        raise
    return pybullet_backend


class PyBulletWalker(Walker):
    """The walking patient on Bullet (see the module docstring); the interface of :class:`Walker`.

    ``bullet_options``: keyword arguments for :class:`PyBulletBackend` (solver iterations, ERPs,
    impedance mode...; ``h`` is the walk's).  :attr:`bullet` is the backend; :meth:`close` (or
    a ``with`` block) disconnects it.  It pickles (module docstring, "Pickling").
    """

    backend = "pybullet"
    _REBUILT = Walker._REBUILT | {"bullet", "bullet_options"}

    def __init__(self, config: WalkConfig | None = None, record: bool = True, max_seconds: float = 600.0,
                 bullet_options: dict | None = None):
        pbb = _import_pybullet_backend()
        super().__init__(config, record, max_seconds)
        opts = dict(bullet_options or {})
        opts.pop("h", None)
        self.bullet_options = opts
        self.bullet = pbb.PyBulletBackend(self.model, h=self.h, **opts)
        n = self.model.ndof
        mf, mi, _, _ = self.sim.kernel_arrays()
        self._mv = model_views(mf, mi)
        self._pos = np.zeros((n, 2))
        self._ang = np.zeros(n)
        self._Jx = np.zeros(n)
        self._Jy = np.zeros(n)
        self._limits = np.empty(6)
        torque_limits(self.gp, self._limits)
        self._act = np.array(ACT)
        self._zn = np.zeros(n)

    def close(self):
        """Disconnect the Bullet client (idempotent); the walker can no longer step."""
        self.bullet.close()

    @property
    def closed(self) -> bool:
        return self.bullet.closed

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _init_kwargs(self) -> dict:
        return {**super()._init_kwargs(), "bullet_options": dict(self.bullet_options)}

    def __getstate__(self):
        state = super().__getstate__()
        state["bullet"] = self.bullet.snapshot()
        if not (np.all(np.isfinite(state["bullet"]["q"])) and np.all(np.isfinite(state["bullet"]["v"]))):
            # after a Bullet failure: the last valid state, which the kinematic model kept
            state["bullet"].update(q=self.sim.q.copy(), v=self.sim.v.copy())
        return state

    def __setstate__(self, state):
        super().__setstate__(state)
        self.bullet.restore(state["bullet"])

    def reset(self, q=None, v=None, rng=None, angle_noise=0.0, speed_noise=0.0):
        q, v = super().reset(q, v, rng, angle_noise, speed_noise)
        self.bullet.reset(q, v)
        # Bullet's joint state (read back) is what the loop starts from
        self.sim.q[:] = self.bullet.q
        self.sim.v[:] = self.bullet.v
        self._pn[:] = 0.0
        self._pt[:] = 0.0
        return q, v

    def _limited_torques(self, tau, K, B, qref):
        """Joint torques for this sub-step: the backend's implicit prediction with any actuated
        joint over its limit switched to its saturated torque (module docstring)."""
        bl = self.bullet
        h = self.h
        vref = self._vref
        for _ in range(len(ACT) + 1):
            c0 = tau + K * qref + B * vref
            d = h * h * K + h * B
            u = bl._impedance_torque(c0, K, B, d) if (np.any(K != 0.0) or np.any(B != 0.0)) else tau.copy()
            switched = False
            for jj, j in enumerate(ACT):
                if K[j] > 0.0 or B[j] > 0.0:
                    lim = self._limits[jj]
                    if abs(u[j]) > lim:
                        tau[j] = lim if u[j] > 0.0 else -lim
                        K[j] = 0.0
                        B[j] = 0.0
                        qref[j] = 0.0
                        switched = True
                        self.counts[C_SATURATED] += 1
            if not switched:
                return u
        return u  # unreachable: each pass switches at least one of the 6 joints

    def _advance(self, dev, sig):
        """The control period sub-step by sub-step on Bullet, around the shared pre/post sub-step
        logic of the compiled loop.  Returns (0, sub-steps done); a Bullet failure raises."""
        sim, bl, model = self.sim, self.bullet, self._mv
        q, v, h = sim.q, sim.v, self.h
        pos, ang, Jx, Jy = self._pos, self._ang, self._Jx, self._Jy
        tau, K, B, qref = self._tau, self._K, self._B, self._qref
        pn, zn = self._pn, self._zn
        if self.closed:
            raise RuntimeError("PyBulletWalker: closed (its Bullet client is disconnected); build a new walker")
        self._vref[:] = 0.0
        done = 0
        for s in range(self.substeps):
            pre_step(model, pos, ang, q, v, self.gp, self.cs, dev, h, s == 0, tau, K, B, qref)
            u = self._limited_torques(tau, K, B, qref)
            try:
                bl.step(u, None, None, None, None, nsteps=1, include_passive=False)
            except PhysicsError as exc:  # booked and raised by Walker.end_period, as in-house
                bl.time = sim.time + done * h
                return _STATUS_CODE.get(exc.status, FAILED), done
            q[:] = bl.q
            v[:] = bl.v
            pn[:], self._pt[:] = bl.last_impulses
            # the applied torques are recorded: explicit τ = u, no impedance left
            tau[:] = u
            K[:] = 0.0
            B[:] = 0.0
            qref[:] = zn
            self.counts[C_STEPS] += 1
            done += 1
            if post_step(model, pos, ang, Jx, Jy, q, v, self.gp, self.cs, dev, h, pn, self._pt, self._filt,
                         self._fstate,
                         self._sock, sig, s, self._events, tau, K, B, qref, self.socket_local, self.fall_height):
                break
        bl.time = sim.time + done * h
        return 0, done


_WALKERS = {"lcp": Walker, "pybullet": PyBulletWalker}  # one per backend of physics.backend


def check_walking_backend(backend: str) -> None:
    """Raise ValueError for a backend name :func:`make_walker` does not know, and ImportError
    (naming the extra to install) when its optional dependency is missing; else nothing."""
    if backend not in available_backends() or backend not in _WALKERS:
        raise ValueError(f"unknown walking backend {backend!r}; choose one of {list(available_backends())}")
    if backend == "pybullet":
        _import_pybullet_backend()


def make_walker(config: WalkConfig | None = None, backend: str = "lcp", **kw) -> Walker:
    """The walking patient on ``backend``: "lcp" (in-house, compiled loop) or "pybullet".

    ``kw`` go to the walker's constructor (``record``, ``max_seconds``; for pybullet also
    ``bullet_options``).  Raises ValueError for an unknown backend and ImportError (naming the
    extra to install) when pybullet is missing.
    """
    check_walking_backend(backend)
    return _WALKERS[backend](config, **kw)
