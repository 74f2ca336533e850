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

The same drop on the LCP time-stepper: :func:`prosthesis_env.drop.stepping.simulate_lcp`.
"""

from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np
from scipy.integrate import solve_ivp

from prosthesis_env.model.drop_model import DropParams

from .results import CONTACT, FLIGHT, DropEvent, DropResult

#: m/s. A bounce slower than this ends the bouncing: the base stays on the ground. At the
#: base's post-impact accelerations (hundreds of m/s²) a 1 mm/s bounce would rise about 1e-9 m
#: for a few µs; its energy (½ m0 v² ≈ 5e-7 J for 1 kg) is booked as impact loss.
BOUNCE_REST_SPEED = 1e-3

_MAX_SEGMENTS = 10_000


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
