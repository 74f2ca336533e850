"""The walking patient: the biped, its gait controller and the prosthesis impedance, stepped together.

:class:`Walker` owns an in-house LCP backend and runs the compiled loop of
:mod:`prosthesis_env.gait.walk_kernel` in control periods (default 10 ms); the prosthesis
impedance (k, β and the spring's rest length) is an input of each period: a classical controller's
or an agent's.  Signals and gait events are kept for :mod:`prosthesis_env.gait.metrics`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..devices.device_state import DEV_BETA, DEV_FSM_PHASE, DEV_K, DEV_KNEE_B, NDEV, load_period
from ..devices.device_state import start_device as _start_device
from ..devices.powered_knee_ankle import EARLY_SWING, LATE_SWING, NFSM
from ..model.biped import IDX, knee_fit_factors
from ..physics.backend import PhysicsError
from ..physics.lcp_backend import LcpBackend
from ..physics.stepper import NCOUNTS, STATUS_NAMES
from ..signals import STUMP_ACCEL_FILTER_HZ, LowPass2
from . import controller as gc
from .controller import (
    NSTATE,
    PH_SINGLE,
    S_COMX,
    S_CONTACT_L,
    S_CONTACT_R,
    S_FELL,
    S_LIFT_A,
    S_LIFT_X,
    S_LIFT_Y,
    S_NEVENTS,
    S_PHASE,
    S_STANCE,
    S_STEP_X,
    S_T,
    S_TOUCH_R,
    S_TSW,
    S_VCOM,
)
from .params import SPEED_RANGE, GaitParams, WalkConfig, check_speed  # noqa: F401  (re-exported)
from .walk_kernel import NSIG, SIG, walk_kernel

_SIG_COL = {name: i for i, name in enumerate(SIG)}


class Walker:
    """The walking patient on the in-house stepper.

    ``step(k, beta, rest=None)`` advances one control period with the prosthesis impedance;
    ``fell`` tells a fall; ``signals()``, ``events()`` give what was recorded.

    What an env drives it through (the same on every backend: :func:`make_walker
    <prosthesis_env.gait.walker_pybullet.make_walker>`): :meth:`reset`, :meth:`start_device`,
    :meth:`step`; :attr:`sim` (the kinematic model and state q, v), :attr:`cs` (the gait
    controller's state, ``gait.controller.S_*``), :attr:`last_signals`, :attr:`events_array` /
    :attr:`n_events` / :meth:`events`, :meth:`signals`, :attr:`contact_impulses`,
    :attr:`device_state`, :attr:`fell`, :attr:`time`, :meth:`observation`; :meth:`close`.  A driver
    that runs many walkers' sub-steps in one compiled call (the batched env, docs/vector.md) uses
    the three parts of :meth:`step` around it: :meth:`begin_period`, :meth:`period_buffer`,
    :meth:`end_period`.  A walker pickles (its config and state arrays; the model and the backend
    are rebuilt on load) and continues bit for bit.
    """

    #: the physics backend (``physics.backend.available_backends``) this walker steps on
    backend = "lcp"

    def __init__(self, config: WalkConfig | None = None, record: bool = True, max_seconds: float = 120.0):
        """``record``: keep every sub-step's signals (``signals()``) for the first ``max_seconds``
        of simulated time (``NSIG`` floats a sub-step; later sub-steps are not recorded, see
        ``recording_full``); gait events are kept for as long."""
        self.config = cfg = config or WalkConfig()
        self.max_seconds = float(max_seconds)
        self.model = cfg.biped.build()
        self.sim = LcpBackend(self.model, h=cfg.h)
        self.h = cfg.h
        self.substeps = int(round(cfg.control_dt / cfg.h))
        P = cfg.biped.patient
        self.gp = cfg.gait.vector(P.mass_kg, P.height_m, cfg.biped.gravity, self.model.meta["foot_height_m"],
                                  self.model.meta["leg_length_m"], self.model.meta["q2_nominal_m"])
        R = cfg.biped.prosthesis
        self.semi_active = R.kind == "semi_active"
        # the whole-body gait swings a knee the device drives from the thigh (gait/wbc.py)
        self._device_swing = self.config.gait.wbc > 0.0 and R.kind != "ideal"
        if self.semi_active:
            self.gp[gc.I_SEMI_ACTIVE] = 1.0
            spring_fit = knee_fit_factors(P.mass_kg, P.height_m)[1] if R.knee_fit_to_patient else 1.0
            self.gp[gc.I_KNEE_ASSIST] = R.knee_extension_assist_n_m_rad * spring_fit
            self.gp[gc.I_FOOT_STIFFNESS] = R.foot_stiffness_n_m_rad_kg * P.mass_kg
            self.gp[gc.I_FOOT_DAMPING] = R.foot_damping_n_m_s_rad
        # the motor noise's standing deviation, N·m: patient.motor_noise in units of m·g·L
        self.gp[gc.I_MOTOR_NOISE] = P.motor_noise * P.mass_kg * cfg.biped.gravity * self.model.meta["leg_length_m"]
        if R.kind == "powered":  # the powered knee-ankle's own controller, fitted to the patient
            self.gp[gc.I_POWERED] = 1.0
            bw = self.model.total_mass * cfg.biped.gravity
            self.gp[gc.I_FSM:gc.I_FSM + NFSM] = R.fsm.vector(P.mass_kg, P.height_m, bw)
        #: the MR knee's damping range (N·m·s/rad; semi-active prosthesis only)
        self.knee_damping_range = (R.knee_damping_min, R.knee_damping_max)
        self.cs = np.zeros(NSTATE)
        self.record = record
        nrec = int(round(max_seconds / cfg.h)) + 1 if record else self.substeps
        self._sig = np.zeros((nrec, NSIG))
        self._scratch_sig = np.zeros((self.substeps, NSIG))
        self._events = np.zeros((4 * int(max_seconds * 4) + 64, 4))
        self._nrec = 0
        self._filt = LowPass2(STUMP_ACCEL_FILTER_HZ, cfg.h).coefficients()  # the socket accelerometer
        self._fstate = np.zeros((2, 2))
        self._sock = np.zeros(4)
        n, nv = self.model.ndof, len(self.model.vertices)
        self._pn, self._pt, self._pl = np.zeros(nv), np.zeros(nv), np.zeros(n)
        self._tau, self._K, self._B = np.zeros(n), np.zeros(n), np.zeros(n)
        self._qref, self._vref = np.zeros(n), np.zeros(n)
        self.counts = np.zeros(NCOUNTS, np.int64)
        self.socket_local = np.array([0.0, -self.model.meta["stump_length_m"]])
        self.fall_height = cfg.fall_height_fraction * self.model.meta["leg_length_m"]
        self.k_design = self.model.meta["spring_stiffness_n_m"]
        self.beta_design = self.model.meta["spring_damping_n_s_m"]
        self.rest = cfg.biped.prosthesis.rest_length_m
        self.status = "solved"
        self._dev = np.zeros(NDEV)
        self._dev_started = False
        self._last_sig = None

    # ---- start ---------------------------------------------------------------------------
    def initial_state(self, rng: np.random.Generator | None = None, angle_noise: float = 0.0,
                      speed_noise: float = 0.0):
        """A state on the gait cycle: sound (left) mid-stance, prosthetic (right) leg in early swing.

        The stance leg is near vertical under the hip, the swing thigh slightly forward with its
        knee flexed and foot clear of the ground, the body moving at ``start_speed`` with the stance
        heel at rest; the controller starts in single support, mid-stance and early in the
        swing.  With ``rng``, every joint
        angle gets uniform noise of ±angle_noise rad and the speed ±speed_noise (a fraction).
        """
        cfg = self.config
        g = cfg.gait
        sim = self.sim
        q = np.zeros(self.model.ndof)
        q[IDX["pelvis"]] = g.trunk_target
        q[IDX["hip_l"]] = 0.05 - g.trunk_target
        q[IDX["knee_l"]] = -0.05
        q[IDX["ankle_l"]] = -(q[IDX["pelvis"]] + q[IDX["hip_l"]] + q[IDX["knee_l"]])
        q[IDX["hip_r"]] = 0.25 - g.trunk_target
        q[IDX["knee_r"]] = -1.0
        # toes up (clear of the ground), inside the ankle's range
        q[IDX["ankle_r"]] = min(0.1 - (q[IDX["pelvis"]] + q[IDX["hip_r"]] + q[IDX["knee_r"]]),
                                cfg.biped.limits.ankle_max - 0.05)
        if self._device_swing:
            # a knee the device drives swings as a pendulum from the thigh (gait/wbc.py's thigh
            # swing): the walk starts later in that swing, the thigh forward, the knee extending, the
            # passive foot at its rest (a toes-up foot its spring turns down onto the ground at once)
            q[IDX["hip_r"]] = 0.45 - g.trunk_target
            q[IDX["knee_r"]] = -0.1
            q[IDX["ankle_r"]] = 0.1
        q[IDX["pylon"]] = self.rest
        speed = cfg.start_speed
        if rng is not None:
            for j in range(2, 10):
                if j != IDX["pylon"]:
                    q[j] += rng.uniform(-angle_noise, angle_noise)
            speed *= 1.0 + rng.uniform(-speed_noise, speed_noise)
            q[IDX["knee_l"]] = min(q[IDX["knee_l"]], -0.02)  # the stance knee stays off its stop
        q[IDX["base_y"]] = 1.0
        vxy = sim.vertex_positions(q)
        q[IDX["base_y"]] += -vxy[2:, 1].min() + 1e-4  # the stance (left) foot on the ground
        if self._device_swing:
            # the prosthetic foot 1 cm clear of the ground: its knee flexed as far as that needs
            while sim.vertex_positions(q)[:2, 1].min() < 0.01 and q[IDX["knee_r"]] > -1.0:
                q[IDX["knee_r"]] -= 0.01
        # velocities: pelvis forward at `speed`, the stance heel and toe at rest
        v = np.zeros_like(q)
        v[IDX["base_x"]] = speed
        _, Jn, Jt = sim.vertex_jacobians(q)
        cols = [IDX["hip_l"], IDX["knee_l"], IDX["ankle_l"]]
        Jh = np.vstack([Jt[2], Jn[2], Jt[3], Jn[3]])
        Jc = Jh[:, cols]
        # damped least squares: a nearly straight stance knee makes Jc ill-conditioned, and plain
        # least squares would answer with huge joint velocities
        sol = np.linalg.solve(Jc.T @ Jc + 1e-3 * np.eye(3), Jc.T @ -(Jh @ v))
        v[cols] = sol
        return q, v

    def reset(self, q=None, v=None, rng=None, angle_noise=0.0, speed_noise=0.0):
        if q is None:
            q, v = self.initial_state(rng, angle_noise, speed_noise)
        self.sim.reset(q, v)
        cs = self.cs
        cs[:] = 0.0
        cs[S_STANCE] = 1.0  # left (sound) stance first, the prosthetic leg in early swing
        if self.gp[gc.I_MOTOR_NOISE] > 0.0:  # the noise's seed: the reset's (a draw only with noise on)
            cs[gc.S_NOISE_SEED] = float(rng.integers(1, 2 ** 52)) if rng is not None else 1.0
        cs[S_COMX] = np.nan
        cs[S_VCOM] = float(v[IDX["base_x"]])
        cs[gc.S_VBAR] = cs[S_VCOM]
        cs[S_STEP_X] = self.sim.center_of_mass(q)[0]
        g = self.config.gait
        cs[S_PHASE] = PH_SINGLE
        cs[S_T] = 0.5 * g.step_time  # mid-stance
        cs[S_TSW] = (0.6 if self._device_swing else 0.15) * g.swing_time  # early swing (initial_state)
        # the centre of mass where that swing's toe-off would have left it, at the start's speed
        cs[gc.S_LIFT_COM] = cs[S_STEP_X] - float(v[IDX["base_x"]]) * cs[S_TSW]
        # the swing path starts where a toe-off half a swing ago would have put the ankle
        cs[S_LIFT_X] = -0.1  # the swing leg's world angle then
        cs[S_LIFT_Y] = self.gp[gc.I_ANKLE_HEIGHT] + 0.03
        cs[S_LIFT_A] = q[IDX["ankle_r"]]
        poses = self.sim.body_poses(q)
        cs[gc.S_LIFT_AX] = poses[IDX["ankle_r"], 0] - 0.05  # its ankle then
        cs[gc.S_LIFT_PITCH] = poses[IDX["ankle_r"], 2]  # its foot's pitch
        cs[gc.S_LIFT_THIGH] = q[IDX["pelvis"]] + q[IDX["hip_r"]]  # its thigh's world angle (near its path's end)
        self._fstate[:] = 0.0
        self._sock[:] = 0.0
        self._nrec = 0
        self.counts[:] = 0
        self.status = "solved"
        self._dev[:] = 0.0
        if self.gp[gc.I_POWERED] > 0.0:  # the device's phase where the walk starts: its leg's swing
            self._dev[DEV_FSM_PHASE] = LATE_SWING if self._device_swing else EARLY_SWING
        self._dev_started = False
        self._last_sig = None
        # feet that start on the ground are in contact: no heel strike is logged for them at t = 0
        low = self.sim.vertex_positions(q)[:, 1]
        cs[S_CONTACT_R] = float(min(low[0], low[1]) < 1e-3)
        cs[S_CONTACT_L] = float(min(low[2], low[3]) < 1e-3)
        cs[S_TOUCH_R] = -np.inf
        return q, v

    # ---- the commanded speed -------------------------------------------------------------------
    def set_speed(self, v: float) -> None:
        """Command the walking speed ``v`` (m/s) from now on: the gait controller's target speed
        and, under ``gait.similarity`` with a ``cadence_exponent``, its timing (cadence rises with
        speed).  Kept through a pickle (it lives in the packed parameters)."""
        v = check_speed(v)
        cfg = self.config
        P = cfg.biped.patient
        gait = dataclasses.replace(cfg.gait, v_target=v)
        vec = gait.vector(P.mass_kg, P.height_m, cfg.biped.gravity, self.model.meta["foot_height_m"],
                          self.model.meta["leg_length_m"], self.model.meta["q2_nominal_m"])
        for name, idx in gc.P.items():
            if name not in gc.MODEL_PARAMS:  # the gait's own slots, not the model's or the device fit's
                self.gp[idx] = vec[idx]

    @property
    def speed_command(self) -> float:
        """m/s, the commanded walking speed now."""
        return float(self.gp[gc.P["v_target"]])

    # ---- run ---------------------------------------------------------------------------------
    def step(self, k: float | None = None, beta: float | None = None, rest: float | None = None,
             damper_tau: float = 0.0, k_rate: float = np.inf, knee_damping: float | None = None) -> bool:
        """One control period with the prosthesis impedance; False once the patient has fallen.

        k (N/m), beta (N·s/m): the targets of the spring stiffness and damping (default: the paper's
        design values for this patient); rest: the spring's rest length (m).  The damping follows its
        target through a first-order lag of time constant ``damper_tau`` (s; 0 = at once) and the
        stiffness moves at most ``k_rate`` N/m/s, sub-step by sub-step (the MR damper model of
        :mod:`prosthesis_env.devices.mr_damper`; the env passes its parameters).

        knee_damping (N·m·s/rad): the semi-active knee's damping command, clipped to
        ``knee_damping_range`` and followed through the knee damper's own lag (default: the middle
        of its range); ignored by the other kinds.
        """
        if not self.begin_period(k, beta, rest, damper_tau, k_rate, knee_damping):
            return False
        sig, recorded = self.period_buffer()
        st, done = self._advance(self._dev, sig)
        return self.end_period(st, done, sig, recorded)

    # the three parts of ``step``; the batched env (envs/walk_vector.py) runs the middle one for
    # many walkers in one compiled call and these two around it (docs/vector.md)
    def begin_period(self, k, beta, rest, damper_tau, k_rate, knee_damping=None) -> bool:
        """Check the impedance and load the device for the period; False once the patient has fallen."""
        k = self.k_design if k is None else float(k)
        beta = self.beta_design if beta is None else float(beta)
        rest = self.rest if rest is None else float(rest)
        if not (np.isfinite(k) and np.isfinite(beta) and np.isfinite(rest)) or k < 0 or beta < 0:
            raise ValueError(f"prosthesis impedance must be finite and >= 0, got k={k!r}, beta={beta!r}")
        if self.fell:
            return False
        dev = self._dev
        if not self._dev_started:
            _start_device(dev, k, beta)
            self._dev_started = True
        knee_b = None
        if self.semi_active:
            lo, hi = self.knee_damping_range
            b = 0.5 * (lo + hi) if knee_damping is None else float(knee_damping)
            if not np.isfinite(b):
                raise ValueError(f"knee damping must be finite, got {knee_damping!r}")
            knee_b = min(hi, max(lo, b))
        load_period(dev, k, beta, rest, damper_tau, k_rate, knee_b, self.config.biped.prosthesis.knee_damper_tau_s)
        return True

    def period_buffer(self):
        """(rows the period's signals go to, whether they are the record's)."""
        if self.record and self._nrec + self.substeps <= self._sig.shape[0]:
            return self._sig[self._nrec:self._nrec + self.substeps], True
        return self._scratch_sig, False

    def end_period(self, st, done, sig, recorded) -> bool:
        """Book the period's ``done`` sub-steps (signals in ``sig``); raise on a solver failure."""
        self.sim.time += done * self.h
        if recorded:
            self._nrec += done
        self._last_sig = sig[:done]
        if st >= 3:
            self.status = STATUS_NAMES[int(st)]
            raise PhysicsError(f"walking step failed at t = {self.sim.time:.3f} s: {self.status}", self.status,
                               self.sim.time)
        return not self.fell

    def _advance(self, dev, sig):
        """Run one control period's sub-steps; returns (stepper status, sub-steps done).  The
        in-house backend runs the whole period in the compiled loop; other backends override this."""
        sim = self.sim
        mf, mi, wsf, wsi = sim.kernel_arrays()
        return walk_kernel(mf, mi, wsf, wsi, sim.q, sim.v, self.gp, self.cs, dev,
                           self.substeps, self.h, sim.gap_tol, sim.erp, sim.max_pivots, sim.lcp_tol,
                           self.fall_height, self._filt, self._fstate, self._sock, sig, self._events,
                           self._pn, self._pt, self._pl, self._tau, self._K, self._B, self._qref,
                           self._vref, self.counts, self.socket_local)

    @property
    def knee_extension_assist(self) -> float:
        """The extension-assist spring as fitted to this patient (N·m/rad; semi-active prosthesis only)."""
        return float(self.gp[gc.I_KNEE_ASSIST])

    @property
    def knee_damping(self) -> float:
        """The semi-active knee's damping now, after its lag (N·m·s/rad; 0 for the other kinds)."""
        return float(self._dev[DEV_KNEE_B])

    @property
    def device_state(self):
        """(k, beta) of the prosthesis device now (after its lag); (0, 0) until it has started
        (:attr:`device_started`)."""
        return float(self._dev[DEV_K]), float(self._dev[DEV_BETA])

    @property
    def device_started(self) -> bool:
        """Whether the device holds an impedance: after the first :meth:`step` or :meth:`start_device`
        since :meth:`reset`."""
        return bool(self._dev_started)

    def start_device(self, k: float, beta: float) -> None:
        """Start the device at stiffness ``k`` (N/m) and damping ``beta`` (N·s/m) now, after
        :meth:`reset` and before the first :meth:`step`, so that the first command follows its lag
        and rate limit from there like every later one (without it the device starts at the first
        command)."""
        k, beta = float(k), float(beta)
        if not (np.isfinite(k) and np.isfinite(beta)) or k < 0 or beta < 0:
            raise ValueError(f"prosthesis impedance must be finite and >= 0, got k={k!r}, beta={beta!r}")
        _start_device(self._dev, k, beta)
        self._dev_started = True

    @property
    def last_signals(self) -> np.ndarray | None:
        """The last control period's signals: one row per physics sub-step done, the columns of
        ``walk_kernel.SIG`` (a view, valid until the next :meth:`step`; do not write to it); None
        after :meth:`reset` until the first step."""
        return self._last_sig

    #: the older name of :attr:`last_signals`
    last_sig = last_signals

    @property
    def events_array(self) -> np.ndarray:
        """The gait-event log itself, no copy (do not write to it): rows ``[:n_events]`` are the
        events so far, the columns of :meth:`events`.  For compiled per-period code
        (``envs.walk_terms.period_terms``) that must not copy the log every step."""
        return self._events

    @property
    def n_events(self) -> int:
        """How many gait events are logged (the valid rows of :attr:`events_array`)."""
        return int(self.cs[S_NEVENTS])

    @property
    def contact_impulses(self) -> tuple[np.ndarray, np.ndarray]:
        """(normal, tangential) impulse (N·s) of each contact vertex in the last physics sub-step
        (copies; zeros after :meth:`reset`)."""
        return self._pn.copy(), self._pt.copy()

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` released the backend (never, for the in-house one)."""
        return False

    def close(self) -> None:
        """Release what the backend holds (nothing here; PyBullet's client for
        :class:`~prosthesis_env.gait.walker_pybullet.PyBulletWalker`); idempotent."""

    def run(self, seconds: float, prosthesis=None, knee=None, damper_tau: float = 0.0, each_period=None) -> bool:
        """Walk ``seconds`` (whole control periods); False once the patient has fallen.

        ``prosthesis``: the pylon's controller, a callable :meth:`observation` dict -> (k, beta)
        (``controllers/impedance.py``; None: the design values); ``knee``: the semi-active knee's,
        observation dict -> damping (``controllers/knee.py``); both see the same observation, taken
        before the period.  ``damper_tau``: the damper's lag (:meth:`step`).  ``each_period``: a
        callable ``walker -> None`` after every period (``prosthesis walk --video`` keeps frames).
        A :class:`~prosthesis_env.physics.backend.PhysicsError` propagates (the periods before it
        are booked)."""
        n = int(round(seconds / self.config.control_dt))
        for _ in range(n):
            obs = self.observation() if prosthesis is not None or knee is not None else None
            k, beta = prosthesis(obs) if prosthesis is not None else (None, None)
            b = knee(obs) if knee is not None else None
            ok = self.step(k, beta, damper_tau=damper_tau, knee_damping=b)
            if each_period is not None:
                each_period(self)
            if not ok:
                return False
        return True

    def observation(self) -> dict:
        """Named quantities a prosthesis controller (or an agent, flattened) sees, now.

        =====================  ==========================================================  =====
        key                    meaning                                                     unit
        =====================  ==========================================================  =====
        pylon_compression      (rest − spring length) / rest                               1
        pylon_rate             spring length rate (+ extending)                            m/s
        stump_accel_axial_g    filtered socket acceleration along the pylon                g
        stump_accel_vertical_g filtered socket vertical acceleration                       g
        socket_force_n         spring–damper force along the pylon (compression +)         N
        prosthetic_contact     prosthetic foot on the ground                               0/1
        sound_contact          sound foot on the ground                                    0/1
        since_prosthetic_hs_s  time since the prosthetic foot last touched down            s
        prosthetic_stance      the gait controller has the prosthetic leg in stance        0/1
        step_phase             time in the current step / nominal step time                1
        speed_m_s              forward speed of the centre of mass                         m/s
        k_n_m, beta_n_s_m      the device's stiffness and damping now                      SI
        knee_angle_rad         prosthetic knee angle (flexion −), as its encoder reads it  rad
        knee_velocity_rad_s    its rate                                                    rad/s
        knee_damping           the semi-active knee's damping now (0: others)              N·m·s/rad
        =====================  ==========================================================  =====
        """
        from .controller import S_CONTACT_L, S_CONTACT_R, S_T

        q, v = self.sim.q, self.sim.v
        last = self._last_sig[-1] if self._last_sig is not None and len(self._last_sig) else None
        ev = self._events[: int(self.cs[S_NEVENTS])]
        touches = ev[(ev[:, 1] == 0) & (ev[:, 2] == 0)]
        since = self.time - touches[-1, 0] if len(touches) else self.time
        k, beta = self.device_state if self._dev_started else (self.k_design, self.beta_design)
        return {
            "pylon_compression": (self.rest - q[IDX["pylon"]]) / self.rest,
            "pylon_rate": float(v[IDX["pylon"]]),
            "stump_accel_axial_g": float(last[1] / 9.81) if last is not None else 0.0,
            "stump_accel_vertical_g": float(last[2] / 9.81) if last is not None else 0.0,
            "socket_force_n": float(last[3]) if last is not None else 0.0,
            "prosthetic_contact": float(self.cs[S_CONTACT_R]),
            "sound_contact": float(self.cs[S_CONTACT_L]),
            "since_prosthetic_hs_s": float(since),
            "prosthetic_stance": float(self.cs[S_STANCE] == 0),
            "step_phase": float(self.cs[S_T] / self.config.gait.step_time),
            "speed_m_s": float(self.cs[S_VCOM]),
            "k_n_m": k,
            "beta_n_s_m": beta,
            "knee_angle_rad": float(q[IDX["knee_r"]]),
            "knee_velocity_rad_s": float(v[IDX["knee_r"]]),
            "knee_damping": self.knee_damping,
        }

    @property
    def recording_full(self) -> bool:
        return self.record and self._nrec + self.substeps > self._sig.shape[0]

    @property
    def fell(self) -> bool:
        return bool(self.cs[S_FELL])

    @property
    def time(self) -> float:
        return self.sim.time

    def signals(self, names=None) -> dict:
        """The recorded signals (copies), every column of ``walk_kernel.SIG`` or only ``names``."""
        s = self._sig[: self._nrec]
        cols = SIG if names is None else names
        return {name: s[:, _SIG_COL[name]].copy() for name in cols}

    def events(self) -> np.ndarray:
        """(m, 4): time (s), type (0 heel strike, 1 toe off), side (0 right, 1 left), x (m)."""
        return self._events[: int(self.cs[S_NEVENTS])].copy()

    # ---- pickling: the config and the state arrays; the model and the backend are rebuilt on load

    #: attributes rebuilt by the constructor, not pickled
    _REBUILT = frozenset({"config", "model", "sim"})

    def _init_kwargs(self) -> dict:
        """The constructor's keyword arguments that rebuild this walker (before its state)."""
        return {"config": self.config, "record": bool(self.record), "max_seconds": self.max_seconds}

    def __getstate__(self):
        return {"init": self._init_kwargs(), "walker": _grab(self, self._REBUILT),
                "sim": _grab(self.sim, {"model", "arrays"})}

    def __setstate__(self, state):
        type(self).__init__(self, **state["init"])
        _put(self, state["walker"])
        _put(self.sim, state["sim"])


def _grab(obj, skip) -> dict:
    """Copies of ``obj``'s array and scalar attributes (not those in ``skip``); of a record buffer
    only the recorded rows."""
    out = {}
    for name, val in vars(obj).items():
        if name in skip:
            continue
        if isinstance(val, np.ndarray):
            if name == "_sig" and isinstance(getattr(obj, "_nrec", None), (int, np.integer)):
                val = val[: obj._nrec]  # only the recorded rows
            out[name] = val.copy()
        elif val is None or isinstance(val, (bool, int, float, str, np.generic)):
            out[name] = val
    return out


def _put(obj, saved: dict) -> None:
    """Put what :func:`_grab` took back into a freshly built ``obj``: into its own arrays in place
    (views of them, e.g. the model views of a packed model, stay valid), else as attributes."""
    for name, val in saved.items():
        cur = getattr(obj, name, None)
        if (isinstance(val, np.ndarray) and isinstance(cur, np.ndarray) and cur.base is None
                and cur.dtype == val.dtype and cur.ndim == val.ndim
                and (cur.shape == val.shape or (cur.ndim >= 1 and cur.shape[1:] == val.shape[1:]
                                                and cur.shape[0] >= val.shape[0]))):
            if cur.shape == val.shape:
                cur[...] = val
            else:
                cur[: val.shape[0]] = val  # a record buffer kept only up to its recorded rows
        else:
            setattr(obj, name, val.copy() if isinstance(val, np.ndarray) else val)
