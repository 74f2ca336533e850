"""Design of the passive spring–damper of the prosthesis (paper §3.4).

The paper sizes the passive element of its two-body prosthesis from the load it carries:

* the spring holds the weight ``m1 g`` of the upper body (socket + stump, half the patient) when it
  is compressed to 80 % of its rest length, i.e. by ``compression = 0.2`` of ``l0``::

      k = m1 g / (compression · l0)

* with the change of variable ``x = q1 - d1 - d_m - m1 g / k`` the contact model (eq. 3) becomes
  the classical mass–spring–damper ``x'' + 2 ξ ω_n x' + ω_n² x = 0``, with
  ``ω_n = sqrt(k / m1)`` and ``ξ = β / (2 sqrt(m1 k))``; the paper picks ``ξ = √2/2``::

      β = 2 ξ sqrt(m1 k)

For the paper's numbers (m1 = 40 kg, l0 = 0.15 m, g = 9.81 m/s²): k = 13 080 N/m,
β ≈ 1 022.9 N·s/m, ω_n ≈ 18.08 rad/s.

Pure functions of floats; each argument is checked and a bad one raises :class:`ValueError`
naming it.
"""

from __future__ import annotations

import math

__all__ = [
    "DESIGN_COMPRESSION",
    "DESIGN_DAMPING_RATIO",
    "spring_stiffness",
    "damping_coefficient",
    "natural_frequency",
    "damping_ratio",
]

#: Static compression of the spring under the weight m1 g, as a fraction of its rest length (§3.4).
DESIGN_COMPRESSION = 0.2
#: Damping ratio the paper designs for (§3.4).
DESIGN_DAMPING_RATIO = math.sqrt(2.0) / 2.0


def _number(name: str, value: float) -> float:
    if isinstance(value, bool):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    return x


def _positive(name: str, value: float) -> float:
    x = _number(name, value)
    if x <= 0.0:
        raise ValueError(f"{name}: must be > 0, got {value!r}")
    return x


def _nonnegative(name: str, value: float) -> float:
    x = _number(name, value)
    if x < 0.0:
        raise ValueError(f"{name}: must be >= 0, got {value!r}")
    return x


def spring_stiffness(m1: float, l0: float, g: float = 9.81, compression: float = DESIGN_COMPRESSION) -> float:
    """Spring stiffness k in N/m that holds ``m1 g`` at ``(1 - compression) l0`` (paper §3.4).

    Parameters
    ----------
    m1 : float
        Supported mass in kg (upper body of the prosthesis + half the patient), > 0.
    l0 : float
        Rest length of the spring in m, > 0.
    g : float
        Gravitational acceleration in m/s², > 0.
    compression : float
        Static compression under the load as a fraction of ``l0``, in (0, 1]; the paper's 0.2
        (the spring at 80 % of its rest length).

    Returns
    -------
    float
        ``k = m1 g / (compression l0)`` in N/m.
    """
    m1 = _positive("m1", m1)
    l0 = _positive("l0", l0)
    g = _positive("g", g)
    compression = _positive("compression", compression)
    if compression > 1.0:
        raise ValueError(f"compression: must be in (0, 1] (a fraction of l0), got {compression!r}")
    return m1 * g / (compression * l0)


def damping_coefficient(m1: float, k: float, xi: float = DESIGN_DAMPING_RATIO) -> float:
    """Viscous damping β in N·s/m that gives the damping ratio ``xi`` (paper §3.4).

    Parameters
    ----------
    m1 : float
        Supported mass in kg, > 0.
    k : float
        Spring stiffness in N/m, > 0.
    xi : float
        Damping ratio, dimensionless, >= 0 (the paper's √2/2; 1 is critical damping).

    Returns
    -------
    float
        ``β = 2 ξ sqrt(m1 k)`` in N·s/m.
    """
    m1 = _positive("m1", m1)
    k = _positive("k", k)
    xi = _nonnegative("xi", xi)
    return 2.0 * xi * math.sqrt(m1 * k)


def natural_frequency(m1: float, k: float) -> float:
    """Undamped natural frequency ``ω_n = sqrt(k / m1)`` in rad/s of the stump on the spring."""
    m1 = _positive("m1", m1)
    k = _positive("k", k)
    return math.sqrt(k / m1)


def damping_ratio(m1: float, k: float, beta: float) -> float:
    """Damping ratio ``ξ = β / (2 sqrt(m1 k))`` (dimensionless) of a given β in N·s/m."""
    m1 = _positive("m1", m1)
    k = _positive("k", k)
    beta = _nonnegative("beta", beta)
    return beta / (2.0 * math.sqrt(m1 * k))
