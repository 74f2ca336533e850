"""The paper's drop on the in-house velocity–impulse LCP time-stepper (paper §4.1, docs/model.md §3).

:func:`simulate_lcp` runs :class:`~prosthesis_env.physics.lcp_backend.LcpBackend` on the drop's
:class:`~prosthesis_env.model.multibody.MultibodyModel`
(:func:`~prosthesis_env.model.drop_multibody.drop_multibody`) at a fixed step ``h`` and reads the
events and the figures off the stepped series; it returns the same :class:`DropResult` structure
(an :class:`~prosthesis_env.drop.results.LcpDropResult`) and the same metric keys as the
event-driven reference (:func:`prosthesis_env.drop.event.simulate_event`), with the stump's
acceleration measured like an accelerometer (:class:`~prosthesis_env.signals.LowPass2`).
"""

from __future__ import annotations

import math

import numpy as np

from prosthesis_env.model.drop_model import DropParams
from prosthesis_env.signals import STUMP_ACCEL_FILTER_HZ, LowPass2

from .event import BOUNCE_REST_SPEED
from .results import CONTACT, FLIGHT, DropEvent, LcpDropResult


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
