"""The magnetorheological (MR) damper of the prosthesis, shared by every environment.

A semi-active device: the controller (an RL agent, a finite-state impedance law) does not push,
it only sets how much the damper resists.  The model is the simple default of the literature
(see docs/model.md §5–6): a viscous damper whose coefficient β is bounded between its field-off and
saturated values and follows its command through a first-order lag, plus an optional
variable-stiffness spring whose stiffness k is rate-limited.

* Command: an action ``a`` in [-1, 1] maps linearly to ``β* = β_min + (a + 1)/2 (β_max - β_min)``
  (likewise ``k*`` in [k_min, k_max]); actions outside [-1, 1] are clipped, NaN/inf is refused.
* Lag: over a step ``dt`` the coefficient moves exactly as ``τ β' = β* - β`` does:
  ``β ← β* + (β - β*) exp(-dt/τ)`` (63 % of a step command after one τ).
* Stiffness: ``k`` moves toward ``k*`` at no more than ``k_rate_limit`` N/m per second.
* Force: ``F = -k x - β v`` for the elongation ``x`` (m, from the spring's rest length) and its
  rate ``v`` (m/s).  β >= 0 always, so the damper part ``-β v`` always opposes the relative
  velocity and its power ``-β v²`` is never positive: the device is dissipative only.

Defaults are set relative to the paper's design damping for its load (§3.4: m1 = 40 kg,
l0 = 0.15 m, ξ = √2/2 gives β_d ≈ 1 023 N·s/m): ``β_max = 2.5 β_d`` and ``β_min = β_max / 10``
(an on/off ratio of 10, typical of MR devices).  That range spans damping ratios
ξ ≈ 0.18 … 1.77 on the design spring, so the controller can go well below the paper's passive
choice (soft, for a smooth stump) and well above it (overdamped, stops the stump fast), with the
paper's β at action ≈ -1/3.  ``MRDamperParams.for_load`` sizes the same rule for another load.
τ = 15 ms is the middle of the 10–20 ms of real devices.

The pure functions (:func:`action_to_value`, :func:`damper_force`) work on
floats or arrays and can be used anywhere; :func:`first_order_lag` is compiled (numba, scalars) so
that the walking loop's sub-steps run the device's own lag, and :func:`damper_step` (the lag, the
bounds and the stiffness's rate limit: what :meth:`MRDamper.step` runs) so that the drop env's
compiled control period does (docs/vector.md).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np
from numba import njit

from prosthesis_env.devices import design

__all__ = [
    "MRDamperParams",
    "MRDamper",
    "action_to_value",
    "value_to_action",
    "first_order_lag",
    "damper_step",
    "damper_force",
    "DEFAULT_BETA_MAX_FACTOR",
    "DEFAULT_ON_OFF_RATIO",
]

#: β_max as a multiple of the paper's design damping for the load.
DEFAULT_BETA_MAX_FACTOR = 2.5
#: β_max / β_min of a typical MR damper.
DEFAULT_ON_OFF_RATIO = 10.0

_PAPER_BETA = design.damping_coefficient(40.0, design.spring_stiffness(40.0, 0.15, 9.81))


# --- pure functions ---------------------------------------------------------------------------


def action_to_value(action, lo, hi):
    """Map ``action`` in [-1, 1] linearly to [lo, hi] (clipped; -1 → lo, +1 → hi).  A float gives a
    float (the envs call it every control step), an array an array."""
    if isinstance(action, float):
        return unit_to_value(-1.0 if action < -1.0 else (1.0 if action > 1.0 else action), lo, hi)
    return unit_to_value(np.clip(action, -1.0, 1.0), lo, hi)


def unit_to_value(a, lo, hi):
    """:func:`action_to_value` of an ``a`` already in [-1, 1] (not clipped)."""
    return lo + 0.5 * (a + 1.0) * (hi - lo)


def value_to_action(x, lo, hi):
    """The inverse of :func:`action_to_value` (not clipped): a value in [lo, hi] as an action or
    observation coordinate in [-1, 1]."""
    return 2.0 * (x - lo) / (hi - lo) - 1.0


# the two maps compiled (the same source; the envs' compiled periods call these)
unit_to_value_compiled = njit(cache=True)(unit_to_value)
value_to_action_compiled = njit(cache=True)(value_to_action)


@njit(cache=True)
def first_order_lag(value, target, dt, tau):
    """Exact step of ``tau x' = target - x`` over ``dt`` with ``target`` held: ``tau = 0`` jumps.

    Compiled (scalars), so the walking loop's sub-steps run this same function."""
    if tau <= 0.0:
        return target
    return target + (value - target) * math.exp(-dt / tau)


@njit(cache=True)
def damper_step(beta, beta_target, k, k_target, dt, tau, beta_min, beta_max, k_rate):
    """One step of ``dt`` of the damper's state: β by :func:`first_order_lag` toward ``beta_target``,
    then bounded to [``beta_min``, ``beta_max``]; k toward ``k_target`` by at most ``k_rate * dt``
    (``k_rate = inf``: at once).  Returns (β, k).

    Compiled (scalars): :meth:`MRDamper.step`, the drop env's compiled control period and the walking
    loop (:func:`~prosthesis_env.devices.device_state.device_substep`) run it."""
    beta = first_order_lag(beta, beta_target, dt, tau)
    beta = min(max(beta, beta_min), beta_max)
    step = k_rate * dt  # inf: no bound
    dk = k_target - k
    if dk < -step:
        dk = -step
    elif dk > step:
        dk = step
    return beta, k + dk



def damper_force(x_rel, v_rel, k, beta):
    """Axial force ``-k x_rel - beta v_rel`` in N (elongation in m, its rate in m/s).

    ``beta`` is clipped at 0 so the damping part never injects energy.
    """
    return -k * x_rel - np.maximum(beta, 0.0) * v_rel


# --- parameters -------------------------------------------------------------------------------


def _check(name: str, value, *, positive: bool = False, allow_none: bool = False) -> None:
    if value is None and allow_none:
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    if positive and value <= 0.0:
        raise ValueError(f"{name}: must be > 0, got {value!r}")
    if not positive and value < 0.0:
        raise ValueError(f"{name}: must be >= 0, got {value!r}")


@dataclasses.dataclass(frozen=True)
class MRDamperParams:
    """Bounds and dynamics of the MR damper (SI units).

    Attributes
    ----------
    beta_min : float
        N·s/m. Field-off damping, >= 0. Default β_max / 10 ≈ 255.7 (on/off ratio 10).
    beta_max : float
        N·s/m. Saturated damping, > beta_min. Default 2.5 × the paper's design β for
        m1 = 40 kg, l0 = 0.15 m (≈ 2 557.3).
    tau_s : float
        s. Time constant of the first-order response of β to its command, >= 0 (0: instant).
        Default 0.015.
    k_min, k_max : float or None
        N/m. Bounds of the variable-stiffness mode, 0 <= k_min < k_max; both ``None`` (default)
        turns the mode off (k stays at the value given to :meth:`MRDamper.reset`).
    k_rate_limit : float or None
        N/m/s. Largest rate of change of k, > 0; ``None`` (default): k follows its command at
        once.
    """

    beta_min: float = _PAPER_BETA * DEFAULT_BETA_MAX_FACTOR / DEFAULT_ON_OFF_RATIO
    beta_max: float = _PAPER_BETA * DEFAULT_BETA_MAX_FACTOR
    tau_s: float = 0.015
    k_min: Optional[float] = None
    k_max: Optional[float] = None
    k_rate_limit: Optional[float] = None

    def __post_init__(self) -> None:
        _check("beta_min", self.beta_min)
        _check("beta_max", self.beta_max, positive=True)
        if self.beta_max <= self.beta_min:
            raise ValueError(
                f"beta_max: must be > beta_min = {self.beta_min!r} N·s/m, got {self.beta_max!r}"
            )
        _check("tau_s", self.tau_s)
        _check("k_min", self.k_min, allow_none=True)
        _check("k_max", self.k_max, positive=True, allow_none=True)
        if (self.k_min is None) != (self.k_max is None):
            raise ValueError("k_min, k_max: give both (variable stiffness on) or neither (off)")
        if self.k_min is not None and self.k_max <= self.k_min:
            raise ValueError(f"k_max: must be > k_min = {self.k_min!r} N/m, got {self.k_max!r}")
        _check("k_rate_limit", self.k_rate_limit, positive=True, allow_none=True)

    @property
    def variable_stiffness(self) -> bool:
        """Whether the stiffness is commanded too (``k_min``/``k_max`` given)."""
        return self.k_min is not None

    @classmethod
    def for_load(
        cls,
        m1: float,
        l0: float,
        g: float = 9.81,
        *,
        beta_max_factor: float = DEFAULT_BETA_MAX_FACTOR,
        on_off_ratio: float = DEFAULT_ON_OFF_RATIO,
        **kwargs,
    ) -> MRDamperParams:
        """Bounds from the §3.4 design β of the load ``m1`` (kg) on a spring of rest length ``l0`` (m).

        ``beta_max = beta_max_factor · β_d`` and ``beta_min = beta_max / on_off_ratio``; other
        fields pass through ``kwargs``.
        """
        _check("beta_max_factor", beta_max_factor, positive=True)
        _check("on_off_ratio", on_off_ratio, positive=True)
        if on_off_ratio <= 1.0:
            raise ValueError(f"on_off_ratio: must be > 1, got {on_off_ratio!r}")
        beta_d = design.damping_coefficient(m1, design.spring_stiffness(m1, l0, g))
        beta_max = beta_max_factor * beta_d
        return cls(beta_min=beta_max / on_off_ratio, beta_max=beta_max, **kwargs)


# --- the stateful device ----------------------------------------------------------------------


def _action(name: str, value) -> float:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number in [-1, 1], got {value!r}") from None
    if arr.size != 1:
        raise ValueError(f"{name}: expected one number in [-1, 1], got shape {arr.shape}")
    x = float(arr.reshape(()))
    if not math.isfinite(x):
        raise ValueError(f"{name}: action must be finite (a number in [-1, 1]), got {x!r}")
    return x


class MRDamper:
    """The MR damper's state: current and commanded β (and k), advanced by :meth:`step`.

    Typical use, once per control step ``dt``::

        damper.command(action[0])          # action in [-1, 1]
        damper.step(dt)                    # β lags toward its command
        f = damper.force(x_rel, v_rel)     # N, on the prismatic joint
    """

    def __init__(self, params: MRDamperParams | None = None):
        self.params = params if params is not None else MRDamperParams()
        self.reset()

    def reset(self, beta0: float | None = None, k0: float | None = None) -> None:
        """Set β (N·s/m; default ``beta_min``, field off) and k (N/m) and hold them as commands.

        ``k0`` defaults to ``k_min`` in variable-stiffness mode and 0 otherwise (the spring is
        then a separate element).  A ``beta0`` (or ``k0`` in that mode) outside its bounds is a
        ValueError.
        """
        p = self.params
        beta = p.beta_min if beta0 is None else float(beta0)
        if not (math.isfinite(beta) and p.beta_min <= beta <= p.beta_max):
            raise ValueError(f"beta0: must be in [{p.beta_min:g}, {p.beta_max:g}] N·s/m, got {beta0!r}")
        if k0 is None:
            k = p.k_min if p.variable_stiffness else 0.0
        else:
            k = float(k0)
            if not math.isfinite(k) or k < 0.0:
                raise ValueError(f"k0: must be a finite stiffness >= 0 N/m, got {k0!r}")
            if p.variable_stiffness and not p.k_min <= k <= p.k_max:
                raise ValueError(f"k0: must be in [{p.k_min:g}, {p.k_max:g}] N/m, got {k0!r}")
        self._beta = self._beta_target = beta
        self._k = self._k_target = k

    def command(self, action_beta, action_k=None) -> None:
        """Set the targets from actions in [-1, 1] (clipped): -1 → the minimum, +1 → the maximum.

        ``action_k`` needs the variable-stiffness mode.  NaN or inf is a ValueError.
        """
        p = self.params
        a = _action("action_beta", action_beta)
        self._beta_target = float(action_to_value(a, p.beta_min, p.beta_max))
        if action_k is not None:
            if not p.variable_stiffness:
                raise ValueError("action_k: this damper has no variable stiffness (set k_min, k_max)")
            ak = _action("action_k", action_k)
            self._k_target = float(action_to_value(ak, p.k_min, p.k_max))

    def step(self, dt: float) -> None:
        """Advance β by the exact first-order lag and k by the rate limit over ``dt`` seconds."""
        if isinstance(dt, bool) or not math.isfinite(dt) or dt < 0.0:
            raise ValueError(f"dt: must be a finite time step >= 0 s, got {dt!r}")
        p = self.params
        rate = math.inf if p.k_rate_limit is None else float(p.k_rate_limit)
        beta, k = damper_step(self._beta, self._beta_target, self._k, self._k_target, float(dt), float(p.tau_s),
                              float(p.beta_min), float(p.beta_max), rate)
        self._beta, self._k = float(beta), float(k)

    @property
    def beta(self) -> float:
        """N·s/m. Current damping, always within [beta_min, beta_max]."""
        return self._beta

    @property
    def beta_target(self) -> float:
        """N·s/m. Commanded damping."""
        return self._beta_target

    @property
    def k(self) -> float:
        """N/m. Current stiffness."""
        return self._k

    @property
    def k_target(self) -> float:
        """N/m. Commanded stiffness."""
        return self._k_target

    def force(self, x_rel, v_rel):
        """N. Axial force ``-k x_rel - β v_rel`` (``x_rel``: elongation from rest in m; ``v_rel``
        its rate in m/s); the damping part always opposes ``v_rel``."""
        return damper_force(x_rel, v_rel, self._k, self._beta)

    def __repr__(self) -> str:
        return f"MRDamper(beta={self._beta:.6g}, k={self._k:.6g}, params={self.params!r})"
