"""The paper's passive prosthesis drop (§3, docs/model.md §1), by two methods.

* ``"event"``: :func:`simulate_event` (:mod:`.event`), the event-driven hybrid simulation:
  flight, impact and contact phases integrated with :func:`scipy.integrate.solve_ivp` between
  located events, with the damper's dissipation as a state (an energy-balance check of the run).
* ``"lcp"``: :func:`simulate_lcp` (:mod:`.stepping`), the same drop on the velocity–impulse LCP
  time-stepper at a fixed step, the stump's acceleration measured like an accelerometer.

Both return a :class:`DropResult` (:mod:`.results`: the time series, the events and
:meth:`DropResult.metrics`, the figures of merit); :func:`simulate` picks the method by name
(:data:`METHODS`).
"""

from __future__ import annotations

from prosthesis_env.model.drop_model import DropParams
from prosthesis_env.signals import STUMP_ACCEL_FILTER_HZ, LowPass2

from .event import BOUNCE_REST_SPEED, simulate_event
from .results import CONTACT, FLIGHT, PHASE_NAMES, STUMP_STOP_SPEED, DropEvent, DropResult, LcpDropResult
from .stepping import simulate_lcp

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
