"""The results of a simulated drop: the events, the time series and the figures of merit.

:class:`DropResult` (and :class:`DropEvent`) is what both methods return: the event-driven
hybrid simulation (:func:`~prosthesis_env.drop.event.simulate_event`) and the LCP time-stepper
(:func:`~prosthesis_env.drop.stepping.simulate_lcp`, whose :class:`LcpDropResult` adds the
stepper's figures); :meth:`DropResult.metrics` holds the definitions of the figures of merit
(docs/model.md §1, the paper's §3).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Optional

import numpy as np

from prosthesis_env.model.drop_model import DropParams
from prosthesis_env.signals import STUMP_ACCEL_FILTER_HZ

#: Phase codes of :attr:`DropResult.phase`.
FLIGHT = 0
CONTACT = 1
PHASE_NAMES = ("flight", "contact")

#: m/s. The stump counts as stopped once |q1'| stays below this (see ``stump_stop_time_s``).
STUMP_STOP_SPEED = 0.05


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
        ``"event"`` (the hybrid simulation, :mod:`prosthesis_env.drop.event`) or another method's name.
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
