"""The paper's passive prosthesis drop (§3) as an event-driven hybrid simulation.

Two bodies on a vertical line (:class:`~prosthesis_env.model.drop_model.DropParams`): the base
(``q0``, mass ``m0``) and the stump/socket (``q1``, mass ``m1``), joined by a spring ``k`` (rest
length ``l0``) and a damper ``β``.  Write ``s = q1 - q0 - d_m`` for the spring's elongation and
``T = k s + β (q1' - q0')`` for the element's tension (positive when it pulls the bodies together).

Phases, each integrated with :func:`scipy.integrate.solve_ivp` (DOP853, ``rtol = 1e-10``,
``atol = 1e-12``) until a terminal event, located on the integrator's dense output by a root
finder to about 1e-10 s:

* **flight**, eq. (1): ``q0'' = T/m0 - g``, ``q1'' = -T/m1 - g``; ends at the **impact** event
  ``q0 = d1`` with ``q0' < 0``.
* **impact**, eqs. (4)–(7): Newton restitution ``q0'(t+) = -ε q0'(t-)``; ``q1'`` is continuous
  (the spring–damper transmits no impulse).  The kinetic energy ``½ m0 (q0'(t-)² - q0'(t+)²)`` is
  lost.  If ``q0'(t+)`` is above :data:`BOUNCE_REST_SPEED` the base flies again, else it stays
  down (``q0'(t+) = 0``, the rest of its kinetic energy booked as impact loss): this ends the
  geometric series of ever shorter bounces (Zeno) after finitely many.
* **contact**, eq. (3): ``q0 = d1``, ``q0' = q0'' = 0``, ``q1'' = -(k s + β q1')/m1 - g``; the
  ground force from eq. (2) with ``q0'' = 0`` is ``f_n = m0 g - T``.  Ends at the **lift-off**
  event ``f_n = 0`` crossing downwards (the ground would have to pull), after which the base flies.

The damper's dissipation ``∫ β (q1' - q0')² dt`` is integrated as a fifth state, so the energy
balance ``E(0) - E(t_end) = dissipated + impact losses`` is a check of the whole run
(:meth:`DropResult.energy_balance_error`).

The second method, :func:`simulate_lcp`, runs the same drop on the in-house velocity–impulse LCP
time-stepper (:class:`~prosthesis_env.physics.lcp_backend.LcpBackend`, docs/model.md §3) built from the
drop's :class:`~prosthesis_env.model.multibody.MultibodyModel`
(:func:`~prosthesis_env.model.drop_multibody.drop_multibody`) at a fixed step ``h``; it returns
the same :class:`DropResult` structure (an :class:`LcpDropResult`) and the same metric keys, with
the stump's acceleration measured like an accelerometer (:class:`LowPass2`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Optional

import numpy as np
from scipy.integrate import solve_ivp

from prosthesis_env.model.drop_model import DropParams
from prosthesis_env.signals import STUMP_ACCEL_FILTER_HZ, LowPass2

__all__ = [
    "FLIGHT",
    "CONTACT",
    "PHASE_NAMES",
    "BOUNCE_REST_SPEED",
    "STUMP_STOP_SPEED",
    "DropEvent",
    "DropResult",
    "simulate_event",
    "simulate_lcp",
    "LcpDropResult",
    "LowPass2",
    "STUMP_ACCEL_FILTER_HZ",
    "simulate",
    "METHODS",
]

#: Phase codes of :attr:`DropResult.phase`.
FLIGHT = 0
CONTACT = 1
PHASE_NAMES = ("flight", "contact")

#: m/s. A bounce slower than this ends the bouncing: the base stays on the ground. At the
#: base's post-impact accelerations (hundreds of m/s²) a 1 mm/s bounce would rise about 1e-9 m
#: for a few µs; its energy (½ m0 v² ≈ 5e-7 J for 1 kg) is booked as impact loss.
BOUNCE_REST_SPEED = 1e-3

#: m/s. The stump counts as stopped once |q1'| stays below this (see ``stump_stop_time_s``).
STUMP_STOP_SPEED = 0.05

_MAX_SEGMENTS = 10_000


@dataclasses.dataclass(frozen=True)
class DropEvent:
    """A discrete event of the hybrid simulation.

    Attributes
    ----------
    kind : str
        ``"impact"`` (base reaches the ground moving down), or ``"lift_off"`` (the ground force
        reaches zero and the base leaves the ground).
    t : float
        s. Time of the event.
    q0, q1 : float
        m. Positions at the event.
    v0_minus, v0_plus : float
        m/s. Base velocity just before and just after the event.
    v1 : float
        m/s. Stump velocity (continuous across every event).
    a1_plus : float
        m/s². Stump acceleration ``q1''`` just after the event (right limit).
    energy_loss_j : float
        J. Kinetic energy lost in the event: ``½ m0 (v0_minus² - v0_plus²)`` (0 for lift-off).
    phase_after : int
        :data:`FLIGHT` or :data:`CONTACT`, the phase entered.
    """

    kind: str
    t: float
    q0: float
    q1: float
    v0_minus: float
    v0_plus: float
    v1: float
    a1_plus: float
    energy_loss_j: float
    phase_after: int


@dataclasses.dataclass
class DropResult:
    """A simulated drop: uniform-grid time series, the events, and the metrics.

    Every array has shape ``(n,)`` with ``n = len(t)``; ``t`` runs from 0 to ``t_end`` in steps
    of ``grid_dt`` (the last step may be shorter).  A grid time that coincides with an event
    holds the state just after it.

    Attributes
    ----------
    params : DropParams
        The parameters simulated.
    method : str
        ``"event"`` (this module's hybrid simulation) or another method's name.
    t : ndarray
        s. Grid times.
    q0, q1 : ndarray
        m. Heights of the base's and the stump's centres of mass.
    v0, v1 : ndarray
        m/s. Their velocities ``q0'``, ``q1'``.
    a1 : ndarray
        m/s². Stump acceleration ``q1''`` from the phase's ODE right-hand side (positive up:
        after the impact, a positive value is a deceleration of the falling stump).
    phase : ndarray of int8
        :data:`FLIGHT` (0) or :data:`CONTACT` (1).
    f_n : ndarray
        N. Ground normal force (0 in flight; the impact impulse itself is not a force sample).
    dissipated : ndarray
        J. Energy dissipated by the damper since t = 0, ``∫ β (q1' - q0')² dt``.
    events : list of DropEvent
        The events in time order.
    """

    params: DropParams
    method: str
    t: np.ndarray
    q0: np.ndarray
    q1: np.ndarray
    v0: np.ndarray
    v1: np.ndarray
    a1: np.ndarray
    phase: np.ndarray
    f_n: np.ndarray
    dissipated: np.ndarray
    events: list = dataclasses.field(default_factory=list)

    # --- derived quantities -------------------------------------------------------------------

    @property
    def impacts(self) -> list:
        """The ``"impact"`` events."""
        return [e for e in self.events if e.kind == "impact"]

    @property
    def impact_energy_loss_j(self) -> float:
        """J. Kinetic energy lost in all impacts, ``Σ ½ m0 (q0'(t-)² - q0'(t+)²)``."""
        return float(sum(e.energy_loss_j for e in self.events))

    def spring_length(self) -> np.ndarray:
        """m. Spring length ``q1 - q0 - d2 - d4`` on the grid."""
        p = self.params
        return self.q1 - self.q0 - p.d2 - p.d4

    def mechanical_energy(self) -> np.ndarray:
        """J. Kinetic + gravitational (zero at the ground) + elastic energy on the grid."""
        p = self.params
        s = self.q1 - self.q0 - p.d_m
        return (
            0.5 * p.m0 * self.v0**2
            + 0.5 * p.m1 * self.v1**2
            + p.g * (p.m0 * self.q0 + p.m1 * self.q1)
            + 0.5 * p.k_value * s**2
        )

    def energy_balance_error(self) -> float:
        """Relative energy residual ``(E(0) - E(t_end) - dissipated - impact losses) / scale``.

        ``scale`` is the larger of the total energy lost (dissipated + impact losses) and the
        largest kinetic energy of the run, so the figure is meaningful with or without damping.
        A correct simulation gives ~1e-9 with the default tolerances.
        """
        p = self.params
        energy = self.mechanical_energy()
        lost = float(self.dissipated[-1]) + self.impact_energy_loss_j
        residual = float(energy[0] - energy[-1]) - lost
        kinetic = 0.5 * p.m0 * self.v0**2 + 0.5 * p.m1 * self.v1**2
        scale = max(lost, float(np.max(kinetic)), 1e-12)
        return residual / scale

    def metrics(self) -> dict[str, Any]:
        """Scalar summary of the drop (JSON-ready; ``None`` where a quantity does not exist).

        Keys (units in the names):

        ``method``
            The simulation method.
        ``k_n_per_m``, ``beta_n_s_per_m``
            The stiffness and damping used.
        ``impact_time_s``
            Time of the first impact (``None`` if the base never lands).
        ``impact_speed_m_per_s``
            Base speed ``-q0'(t-)`` at the first impact.
        ``impact_count``
            Number of impacts (1 with ε = 0; several bounces with ε > 0).
        ``min_q1_m``
            Lowest stump height on the grid (the paper requires > 0.40 m).
        ``max_compression_fraction``
            Largest ``(l0 - L)/l0`` on the grid, ``L = q1 - q0 - d2 - d4`` the spring length
            (the paper requires < 0.40).
        ``peak_stump_decel_g``
            Largest upward stump acceleration ``q1''/g`` at or after the first impact, from the
            ODE right-hand side on the grid and at the right limit of every event.  The
            acceleration jumps at an impact (the base's velocity does), and for the paper's case
            its maximum is that right limit.
        ``peak_stump_decel_time_s``
            When that peak occurs.
        ``compression_stroke_time_s``
            Time from the first impact until the stump first stops descending (``q1'`` first
            reaches 0; linear interpolation between grid points).
        ``mean_stump_decel_g``
            ``-q1'(impact) / (g · compression_stroke_time_s)``: the stump's mean deceleration
            over that stroke — the paper's "1.4 m/s in about 0.05 s, about 2.85 g" figure.
        ``stump_stop_time_s``
            The earliest grid time ``t_s >= impact_time_s`` such that ``|q1'(t)| <``
            :data:`STUMP_STOP_SPEED` (0.05 m/s) for every grid time in ``[t_s, t_end]``
            (absolute time since the release; ``None`` if it is not below at ``t_end``).
        ``final_q1_m``
            Stump height at ``t_end``.
        ``dissipated_energy_j``
            Damper dissipation ``∫ β (q1' - q0')² dt`` over the run.
        ``impact_energy_loss_j``
            Kinetic energy lost in the impacts, ``Σ ½ m0 (q0'(t-)² - q0'(t+)²)``.
        ``energy_balance_error``
            :meth:`energy_balance_error` (relative, dimensionless).
        """
        p = self.params
        impacts = self.impacts
        out: dict[str, Any] = {"method": self.method}
        out["k_n_per_m"] = float(p.k_value)
        out["beta_n_s_per_m"] = float(p.beta_value)
        first = impacts[0] if impacts else None
        out["impact_time_s"] = float(first.t) if first else None
        out["impact_speed_m_per_s"] = float(-first.v0_minus) if first else None
        out["impact_count"] = len(impacts)
        out["min_q1_m"] = float(np.min(self.q1))
        compression = (p.l0 - self.spring_length()) / p.l0
        out["max_compression_fraction"] = float(np.max(compression))

        peak = peak_t = stroke = mean_decel = stop = None
        if first is not None:
            after = self.t >= first.t
            candidates_a = list(self.a1[after])
            candidates_t = list(self.t[after])
            for e in self.events:
                if e.t >= first.t:
                    candidates_a.append(e.a1_plus)
                    candidates_t.append(e.t)
            i = int(np.argmax(candidates_a))
            peak, peak_t = float(candidates_a[i] / p.g), float(candidates_t[i])

            t_up = _first_crossing_up(self.t, self.v1, first.t, first.v1)
            if t_up is not None:
                stroke = t_up - first.t
                if stroke > 0.0:
                    mean_decel = float(-first.v1 / (p.g * stroke))

            fast = np.abs(self.v1) >= STUMP_STOP_SPEED
            if not fast[-1]:
                idx = np.flatnonzero(fast & after)
                stop = float(self.t[idx[-1] + 1]) if idx.size else float(first.t)
        out["peak_stump_decel_g"] = peak
        out["peak_stump_decel_time_s"] = peak_t
        out["compression_stroke_time_s"] = stroke
        out["mean_stump_decel_g"] = mean_decel
        out["stump_stop_time_s"] = stop
        out["final_q1_m"] = float(self.q1[-1])
        out["dissipated_energy_j"] = float(self.dissipated[-1])
        out["impact_energy_loss_j"] = self.impact_energy_loss_j
        out["energy_balance_error"] = self.energy_balance_error()
        return out


def _first_crossing_up(t: np.ndarray, v: np.ndarray, t0: float, v_start: float) -> Optional[float]:
    """First time > t0 at which ``v`` rises through 0 (linear interpolation on the grid)."""
    if v_start >= 0.0:
        return t0
    idx = np.flatnonzero(t > t0)
    if idx.size == 0:
        return None
    prev_t, prev_v = t0, v_start
    tt, vv = t[idx], v[idx]
    up = np.flatnonzero(vv >= 0.0)
    if up.size == 0:
        return None
    j = int(up[0])
    if j > 0:
        prev_t, prev_v = float(tt[j - 1]), float(vv[j - 1])
    t1, v1 = float(tt[j]), float(vv[j])
    if v1 == prev_v:
        return t1
    return prev_t + (0.0 - prev_v) * (t1 - prev_t) / (v1 - prev_v)


# --- the hybrid simulation --------------------------------------------------------------------


class _Model:
    """Right-hand sides, events and ground force of the two phases (state y = q0 q1 v0 v1 E_d)."""

    def __init__(self, p: DropParams):
        self.m0, self.m1, self.g = p.m0, p.m1, p.g
        self.k, self.beta = p.k_value, p.beta_value
        self.d1, self.dm = p.d1, p.d_m

    def tension(self, q0, q1, v0, v1):
        return self.k * (q1 - q0 - self.dm) + self.beta * (v1 - v0)

    def flight(self, t, y):
        q0, q1, v0, v1, _ = y
        tension = self.tension(q0, q1, v0, v1)
        dv = v1 - v0
        return [v0, v1, tension / self.m0 - self.g, -tension / self.m1 - self.g, self.beta * dv * dv]

    def contact(self, t, y):
        _, q1, _, v1, _ = y
        tension = self.tension(self.d1, q1, 0.0, v1)
        return [0.0, v1, 0.0, -tension / self.m1 - self.g, self.beta * v1 * v1]

    def ground_force(self, q1, v1):
        """N. Contact force of eq. (2) with q0 = d1, q0' = q0'' = 0 (vectorised)."""
        return self.m0 * self.g - self.tension(self.d1, q1, 0.0, v1)

    def a1(self, q0, q1, v0, v1):
        return -self.tension(q0, q1, v0, v1) / self.m1 - self.g

    def a0_flight(self, q0, q1, v0, v1):
        return self.tension(q0, q1, v0, v1) / self.m0 - self.g


def simulate_event(
    params: DropParams | None = None,
    *,
    grid_dt: float = 1e-4,
    integrator: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    rest_speed: float = BOUNCE_REST_SPEED,
) -> DropResult:
    """Simulate the drop of ``params`` (default: the paper's §3.5) as a hybrid system.

    Parameters
    ----------
    params : DropParams, optional
        The drop; the paper's numbers if omitted.
    grid_dt : float
        s. Spacing of the uniform output grid (default 0.1 ms).
    integrator : str
        A :func:`scipy.integrate.solve_ivp` method with dense output (``"DOP853"``, ``"RK45"``).
    rtol, atol : float
        The integrator's tolerances.
    rest_speed : float
        m/s. Bounces slower than this end the bouncing (see :data:`BOUNCE_REST_SPEED`).

    Returns
    -------
    DropResult
    """
    p = params if params is not None else DropParams()
    if not (math.isfinite(grid_dt) and grid_dt > 0.0):
        raise ValueError(f"grid_dt: must be a positive time step in s, got {grid_dt!r}")
    if not (math.isfinite(rest_speed) and rest_speed >= 0.0):
        raise ValueError(f"rest_speed: must be >= 0 m/s, got {rest_speed!r}")
    model = _Model(p)
    t_end = p.t_end
    opts = dict(method=integrator, rtol=rtol, atol=atol, dense_output=True)

    def impact(t, y):
        return y[0] - p.d1

    impact.terminal, impact.direction = True, -1

    def lift_off(t, y):
        return model.ground_force(y[1], y[3])

    lift_off.terminal, lift_off.direction = True, -1

    y = np.array([p.q0, p.q1, 0.0, 0.0, 0.0])
    t = 0.0
    if p.q0 > p.d1:
        phase = FLIGHT
    else:  # resting on the ground at release (both bodies start at rest)
        y[0] = p.d1
        phase = CONTACT if model.ground_force(y[1], y[3]) >= 0.0 else FLIGHT

    segments: list[tuple[float, float, int, Any]] = []
    events: list[DropEvent] = []
    first_step: Optional[float] = None
    while t < t_end:
        if len(segments) >= _MAX_SEGMENTS:
            raise RuntimeError(
                f"drop simulation: more than {_MAX_SEGMENTS} phases by t = {t:.6g} s "
                "(chattering between contact and flight?)"
            )
        fun, ev = (model.flight, impact) if phase == FLIGHT else (model.contact, lift_off)
        extra = {"first_step": first_step} if first_step else {}
        sol = solve_ivp(fun, (t, t_end), y, events=[ev], **opts, **extra)
        if sol.status < 0:
            raise RuntimeError(f"drop simulation: integrator failed at t = {t:.6g} s: {sol.message}")
        if sol.status == 0 or sol.t_events[0].size == 0:
            segments.append((t, t_end, phase, sol.sol))
            break
        te = float(sol.t_events[0][0])
        ye = np.array(sol.y_events[0][0], dtype=float)
        segments.append((t, te, phase, sol.sol))
        first_step = None
        if phase == FLIGHT:
            v_minus = float(ye[2])
            v_plus = -p.eps * v_minus
            ye[0] = p.d1
            if v_plus > rest_speed and v_minus < 0.0:
                next_phase = FLIGHT
                # Start the next flight with a step well inside it, so that the impact event,
                # which is exactly zero at the start, is not mistaken for a crossing.
                a0 = model.a0_flight(ye[0], ye[1], v_plus, ye[3])
                if a0 < 0.0:
                    first_step = 0.05 * 2.0 * v_plus / -a0
            else:
                v_plus = 0.0
                next_phase = CONTACT if model.ground_force(ye[1], ye[3]) >= 0.0 else FLIGHT
            ye[2] = v_plus
            loss = 0.5 * p.m0 * (v_minus * v_minus - v_plus * v_plus)
            a1_plus = model.a1(ye[0], ye[1], ye[2], ye[3])
            events.append(
                DropEvent("impact", te, p.d1, float(ye[1]), v_minus, v_plus, float(ye[3]),
                          float(a1_plus), float(loss), next_phase)
            )
        else:
            ye[0], ye[2] = p.d1, 0.0
            next_phase = FLIGHT
            a1_plus = model.a1(ye[0], ye[1], ye[2], ye[3])
            events.append(
                DropEvent("lift_off", te, p.d1, float(ye[1]), 0.0, 0.0, float(ye[3]),
                          float(a1_plus), 0.0, next_phase)
            )
        t, y, phase = te, ye, next_phase

    return _sample(p, model, segments, events, grid_dt)


def _sample(p: DropParams, model: _Model, segments, events, grid_dt: float) -> DropResult:
    """Evaluate the phases' dense outputs on the uniform grid."""
    t_end = p.t_end
    n = int(math.floor(t_end / grid_dt + 1e-9))
    grid = np.arange(n + 1, dtype=float) * grid_dt
    if t_end - grid[-1] > 1e-12:
        grid = np.append(grid, t_end)
    else:
        grid[-1] = t_end
    q0 = np.empty_like(grid)
    q1 = np.empty_like(grid)
    v0 = np.empty_like(grid)
    v1 = np.empty_like(grid)
    ed = np.empty_like(grid)
    phase = np.empty(grid.shape, dtype=np.int8)
    for i, (t0, t1, ph, sol) in enumerate(segments):
        last = i == len(segments) - 1
        mask = (grid >= t0) & ((grid <= t1) if last else (grid < t1))
        if not mask.any():
            continue
        ys = sol(np.clip(grid[mask], t0, t1))
        q0[mask], q1[mask], v0[mask], v1[mask], ed[mask] = ys
        phase[mask] = ph
        if ph == CONTACT:
            q0[mask], v0[mask] = p.d1, 0.0
    a1 = model.a1(q0, q1, v0, v1)
    f_n = np.where(phase == CONTACT, model.ground_force(q1, v1), 0.0)
    return DropResult(
        params=p, method="event", t=grid, q0=q0, q1=q1, v0=v0, v1=v1, a1=a1,
        phase=phase, f_n=f_n, dissipated=ed, events=list(events),
    )


# --- the LCP time-stepping method -------------------------------------------------------------

@dataclasses.dataclass
class LcpDropResult(DropResult):
    """A drop simulated by :func:`simulate_lcp`: a :class:`DropResult` on the stepper's grid.

    Differences from the event method's result: the grid is the time step ``h`` (``t[i] = i h``);
    ``a1`` is the stump acceleration *as an accelerometer measures it*: the one-step finite
    difference ``a1_raw`` passed through a causal 2nd-order Butterworth low-pass at
    ``filter_hz`` (:class:`LowPass2`, started in its steady state for the first sample);
    ``f_n`` is the contact impulse of the step ending at ``t[i]`` divided by ``h``; ``phase[i]`` is
    :data:`CONTACT` when that impulse is positive.  The events are read off the series (see
    :func:`simulate_lcp`).

    Extra attributes
    ----------------
    h : float
        s. The time step.
    filter_hz : float
        Hz. Cut-off of the accelerometer filter.
    a1_raw : ndarray, shape (n,)
        m/s². ``(q1'(t[i]) - q1'(t[i-1])) / h`` (``a1_raw[0] = a1_raw[1]``).
    solver : dict
        Counts over the run: ``steps``, ``regularized`` (Lemke solved after a regularised retry),
        ``fallbacks`` (projected Gauss–Seidel used), ``pivots`` (Lemke pivots in total).
    """

    h: float = 1e-3
    filter_hz: float = STUMP_ACCEL_FILTER_HZ
    a1_raw: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    solver: dict = dataclasses.field(default_factory=dict)

    def metrics(self) -> dict[str, Any]:
        """The keys of :meth:`DropResult.metrics`, with these definitions for time stepping, plus
        a few more.

        ``peak_stump_decel_g``, ``peak_stump_decel_time_s``
            Largest *filtered* stump acceleration ``a1 / g`` at or after the first impact (the
            accelerometer reading: ``a1_raw`` low-passed at ``filter_hz``, causal) and when.
        ``impact_time_s``, ``impact_speed_m_per_s``
            Interpolated inside the step in which the base first reaches the ground (see
            :func:`simulate_lcp`).
        ``impact_energy_loss_j``
            ``Σ ½ m0 (v0⁻² - v0⁺²)`` over the impacts, ``v0⁻`` the interpolated speed at touch-down
            and ``v0⁺`` the base velocity once the contact has stopped (or bounced) it.
        ``energy_balance_error``
            As for the event method; here it also holds the scheme's numerical dissipation (the
            implicit update loses ``½ Δvᵀ A Δv + ½ k Δx²`` a step), which vanishes as ``h → 0``.

        Extra keys: ``h_s`` (the step), ``stump_accel_filter_hz``,
        ``peak_stump_decel_raw_g`` and ``peak_stump_decel_raw_time_s`` (the same peak from the
        unfiltered one-step difference ``a1_raw``: an impulse divided by ``h`` at an impact, so it
        depends on ``h``), ``lcp_steps``, ``lcp_regularized_steps``, ``lcp_fallback_steps``,
        ``lcp_pivots``.
        """
        out = super().metrics()
        p = self.params
        out["h_s"] = float(self.h)
        out["stump_accel_filter_hz"] = float(self.filter_hz)
        impacts = self.impacts
        raw = raw_t = None
        if impacts:
            after = self.t >= impacts[0].t
            i = int(np.argmax(np.where(after, self.a1_raw, -np.inf)))
            raw, raw_t = float(self.a1_raw[i] / p.g), float(self.t[i])
        out["peak_stump_decel_raw_g"] = raw
        out["peak_stump_decel_raw_time_s"] = raw_t
        out["lcp_steps"] = int(self.solver.get("steps", 0))
        out["lcp_regularized_steps"] = int(self.solver.get("regularized", 0))
        out["lcp_fallback_steps"] = int(self.solver.get("fallbacks", 0))
        out["lcp_pivots"] = int(self.solver.get("pivots", 0))
        return out


def simulate_lcp(
    params: DropParams | None = None,
    h: float = 1e-3,
    *,
    filter_hz: float = STUMP_ACCEL_FILTER_HZ,
    rest_speed: float = BOUNCE_REST_SPEED,
    **backend_options,
) -> LcpDropResult:
    """Simulate the drop by velocity–impulse time stepping with an LCP (paper §4.1, docs/model.md §3).

    The drop's :class:`~prosthesis_env.model.multibody.MultibodyModel`
    (:func:`~prosthesis_env.model.drop_multibody.drop_multibody`: base on a prismatic joint along
    y, stump on a prismatic joint along y relative to it, the spring–damper as the model's
    passive element, one contact vertex ``d1`` below the base's centre of mass) runs on
    :class:`~prosthesis_env.physics.lcp_backend.LcpBackend` at the fixed step ``h``: one Lemke
    LCP per step for the ground contact (Signorini, Newton restitution ``eps``), the
    spring–damper implicit, the semi-implicit position update ``q⁺ = q + h v⁺``.  No events are
    located: the contact is whatever the LCP gives.

    What is read off the stepped series (grid ``t[i] = i h``, state after step ``i``):

    * **stump acceleration**, like an accelerometer: the one-step difference
      ``a1_raw[i] = (q1'[i] - q1'[i-1]) / h`` is, at the impact, an impulse divided by ``h`` (it
      grows without bound as ``h → 0`` for a stiff contact), so the metric
      ``peak_stump_decel_g`` is taken from ``a1`` = ``a1_raw`` through a causal 2nd-order
      Butterworth low-pass at ``filter_hz`` (default 30 Hz; :class:`LowPass2`).  The raw peak is
      reported as ``peak_stump_decel_raw_g``.
    * **impacts**: a step with a positive normal impulse after a sample in flight.  Its time is
      interpolated inside the step, ``t[i-1] + φ / (-v0*)``, from the gap ``φ`` at ``t[i-1]`` and
      the base's free velocity ``v0* ≈ 2 q0'[i-1] - q0'[i-2]`` (extrapolated one step); its speed
      is that velocity at the interpolated time.  The post-impact velocity ``v0⁺`` is the base
      velocity at the first sample of the run of contact steps with ``q0' >= -rest_speed`` (or at
      its last sample): the velocity–impulse scheme may take two steps to stop the base, one to
      close the gap and one to stop it.  ``|v0⁺| <= rest_speed`` counts as 0.
    * **lift-off**: the first sample in flight after a sample resting in contact.
    * **damper dissipation**: ``Σ h β (q1'⁺ - q0'⁺)²``, the exact work of the implicit damper.

    Parameters
    ----------
    params : DropParams, optional
        The drop; the paper's numbers if omitted.
    h : float
        s. The time step (default 1 ms).
    filter_hz : float
        Hz. Cut-off of the accelerometer filter (below the Nyquist frequency ``1 / (2h)``).
    rest_speed : float
        m/s. A base velocity above ``-rest_speed`` after a contact step counts as stopped (or
        bouncing, if above ``+rest_speed``).
    **backend_options
        Passed to :class:`LcpBackend` (``position_update``, ``gap_tol``, ``erp``, ...).

    Returns
    -------
    LcpDropResult

    Raises
    ------
    PhysicsError
        If a step fails (non-finite state, LCP failure beyond its fallback).
    """
    from prosthesis_env.model.drop_multibody import drop_initial_state, drop_multibody
    from prosthesis_env.physics.lcp_backend import LcpBackend

    p = params if params is not None else DropParams()
    if isinstance(h, bool) or not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0.0):
        raise ValueError(f"h: time step must be a finite number > 0 s, got {h!r}")
    if not (math.isfinite(rest_speed) and rest_speed >= 0.0):
        raise ValueError(f"rest_speed: must be >= 0 m/s, got {rest_speed!r}")
    h = float(h)
    accel_filter = LowPass2(filter_hz, h)  # validates filter_hz against h
    n = max(1, int(round(p.t_end / h)))
    backend = LcpBackend(drop_multibody(p), h=h, **backend_options)
    q, v = drop_initial_state(p)
    backend.reset(q, v)

    t = np.arange(n + 1, dtype=float) * h
    q0 = np.empty(n + 1)
    q1 = np.empty(n + 1)
    v0 = np.empty(n + 1)
    v1 = np.empty(n + 1)
    pn = np.zeros(n + 1)
    ed = np.zeros(n + 1)
    q0[0], q1[0], v0[0], v1[0] = q[0], q[0] + q[1], v[0], v[0] + v[1]
    beta = p.beta_value
    for i in range(1, n + 1):
        backend.step()
        qs, vs = backend.q, backend.v
        q0[i], q1[i], v0[i], v1[i] = qs[0], qs[0] + qs[1], vs[0], vs[0] + vs[1]
        pn[i] = backend.last_impulses[0][0]
        ed[i] = ed[i - 1] + h * beta * vs[1] * vs[1]

    phase = np.where(pn > 0.0, CONTACT, FLIGHT).astype(np.int8)
    phase[0] = FLIGHT if p.q0 > p.d1 else CONTACT
    a1_raw = np.empty(n + 1)
    a1_raw[1:] = np.diff(v1) / h
    a1_raw[0] = a1_raw[1] if n >= 1 else -p.g
    a1 = accel_filter.filter(a1_raw)

    events: list[DropEvent] = []
    i = 1
    while i <= n:
        if phase[i] == CONTACT and phase[i - 1] == FLIGHT:
            gap = max(q0[i - 1] - p.d1, 0.0)
            v_prev = v0[i - 2] if i >= 2 else v0[i - 1]
            v_free = 2.0 * v0[i - 1] - v_prev
            tau = min(gap / -v_free, h) if v_free < 0.0 else 0.0
            v_minus = v0[i - 1] + (v0[i - 1] - v_prev) * tau / h
            j = i
            while j < n and phase[j + 1] == CONTACT and v0[j] < -rest_speed:
                j += 1
            v_plus = float(v0[j]) if abs(v0[j]) > rest_speed else 0.0
            after = FLIGHT if (j < n and phase[j + 1] == FLIGHT) or v_plus > 0.0 else CONTACT
            events.append(DropEvent(
                "impact", float(t[i - 1] + tau), p.d1, float(q1[i - 1] + tau * v1[i - 1]),
                float(v_minus), float(v_plus), float(v1[i - 1] + (v1[i] - v1[i - 1]) * tau / h),
                float(a1[i]), float(0.5 * p.m0 * max(v_minus * v_minus - v_plus * v_plus, 0.0)),
                after,
            ))
            i = j + 1
            continue
        if phase[i] == FLIGHT and phase[i - 1] == CONTACT and abs(v0[i - 1]) <= rest_speed:
            events.append(DropEvent(
                "lift_off", float(t[i - 1]), float(q0[i - 1]), float(q1[i - 1]), 0.0,
                float(v0[i]), float(v1[i - 1]), float(a1[i]), 0.0, FLIGHT,
            ))
        i += 1

    c = backend.total_counts
    solver = {"steps": int(c[0]), "fallbacks": int(c[1]), "regularized": int(c[2]),
              "pivots": int(c[3])}
    return LcpDropResult(
        params=p, method="lcp", t=t, q0=q0, q1=q1, v0=v0, v1=v1, a1=a1, phase=phase,
        f_n=pn / h, dissipated=ed, events=events, h=h, filter_hz=float(filter_hz),
        a1_raw=a1_raw, solver=solver,
    )


#: Method name -> name of the function of this module that simulates it (looked up at call time).
METHODS = {"event": "simulate_event", "lcp": "simulate_lcp"}


def simulate(params: DropParams | None = None, method: str = "event", **options) -> DropResult:
    """Simulate with ``method`` (a key of :data:`METHODS`); an unknown name is a ValueError.

    ``options`` go to the method's function (e.g. ``h=5e-4`` for ``"lcp"``).
    """
    try:
        name = METHODS[method]
    except KeyError:
        raise ValueError(f"unknown drop method {method!r} (known: {', '.join(METHODS)})") from None
    return globals()[name](params, **options)
