"""Parameters of the paper's two-body passive prosthesis drop (Bravo & Rengifo 2014, §3).

Two bodies on one vertical line joined by a prismatic spring–damper: the prosthesis base (foot,
mass ``m0``, centre of mass at height ``q0``) and the upper body (socket + stump carrying half the
patient, mass ``m1``, at height ``q1``).  The ground is reached when ``q0 = d1``.  When the spring is
at its rest length ``l0`` the two centres of mass are ``d_m = d2 + d4 + l0`` apart, so the spring
length is ``q1 - q0 - d2 - d4``.

Defaults are the paper's numbers (§3.5); ``k`` and ``beta`` left as ``None`` are taken from the
design formulas of §3.4 (:mod:`prosthesis_env.devices.design`): ``k = m1 g / (0.2 l0)`` and
``β = 2 ξ sqrt(m1 k)``.  Both bodies start at rest.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, Optional

from prosthesis_env.config import (
    ConfigError,
    apply_mapping,
    check_finite,
    check_nonnegative,
    check_positive,
)
from prosthesis_env.devices import design

__all__ = ["DropParams"]


@dataclasses.dataclass(frozen=True)
class DropParams:
    """The passive prosthesis drop of the paper's §3 (all SI units; defaults are §3.5's numbers).

    Attributes
    ----------
    d1 : float
        m. Height of the base's centre of mass above the ground when the base touches it (the
        contact condition is ``q0 = d1``). >= 0. Default 0.15.
    d2 : float
        m. Distance from the base's centre of mass to the lower end of the spring (paper Fig. 3).
        >= 0. Default 0.15.
    d3 : float
        m. A dimension of the upper body in the paper's Figure 3; it does not enter eqs. (1)–(7)
        and is kept for completeness (drawing). >= 0. Default 0.09.
    d4 : float
        m. Distance from the upper end of the spring to the upper body's centre of mass. >= 0.
        Default 0.01.
    l0 : float
        m. Rest length of the spring. > 0. Default 0.15.
    m0 : float
        kg. Mass of the lower body (the prosthesis base/foot). > 0. Default 1.
    m1 : float
        kg. Mass of the upper body (socket + stump + half the patient). > 0. Default 40.
    g : float
        m/s². Gravitational acceleration. > 0. Default 9.81.
    eps : float
        Newton coefficient of restitution between base and ground, dimensionless, in [0, 1]
        (0: plastic, the base stays down; 1: elastic). Default 0.
    xi : float
        Damping ratio the design formula for ``beta`` aims at, dimensionless, >= 0. Only used
        when ``beta`` is ``None``. Default √2/2.
    k : float or None
        N/m. Spring stiffness, > 0; ``None`` (default) means the §3.4 design value
        ``m1 g / (0.2 l0)`` (13 080 N/m for the defaults).
    beta : float or None
        N·s/m. Viscous damping, >= 0; ``None`` (default) means the §3.4 design value
        ``2 xi sqrt(m1 k)`` (≈ 1 022.9 N·s/m for the defaults).
    q0 : float
        m. Initial height of the base's centre of mass, >= ``d1`` (no initial penetration).
        Default 0.25 (the base 0.1 m above the ground).
    q1 : float
        m. Initial height of the upper body's centre of mass; the initial spring length
        ``q1 - q0 - d2 - d4`` must be > 0. Default 0.56 (the spring at rest).
    t_end : float
        s. Simulated duration, > 0. Default 1.0.
    """

    d1: float = 0.15
    d2: float = 0.15
    d3: float = 0.09
    d4: float = 0.01
    l0: float = 0.15
    m0: float = 1.0
    m1: float = 40.0
    g: float = 9.81
    eps: float = 0.0
    xi: float = design.DESIGN_DAMPING_RATIO
    k: Optional[float] = None
    beta: Optional[float] = None
    q0: float = 0.25
    q1: float = 0.56
    t_end: float = 1.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is None and f.name in ("k", "beta"):
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"{f.name}: expected a number, got {value!r}")
            check_finite(f.name, value)
            object.__setattr__(self, f.name, float(value))
        for name in ("d1", "d2", "d3", "d4"):
            check_nonnegative(name, getattr(self, name))
        for name in ("l0", "m0", "m1", "g", "t_end"):
            check_positive(name, getattr(self, name))
        if not 0.0 <= self.eps <= 1.0:
            raise ConfigError(f"eps: coefficient of restitution must be in [0, 1], got {self.eps!r}")
        check_nonnegative("xi", self.xi)
        if self.k is not None:
            check_positive("k", self.k)
        if self.beta is not None:
            check_nonnegative("beta", self.beta)
        if self.q0 < self.d1:
            raise ConfigError(
                f"q0: initial base height {self.q0!r} m is below the ground contact height d1 = {self.d1!r} m"
            )
        if self.q1 - self.q0 - self.d2 - self.d4 <= 0.0:
            raise ConfigError(
                f"q1: initial spring length q1 - q0 - d2 - d4 = {self.q1 - self.q0 - self.d2 - self.d4!r} m "
                "must be > 0"
            )

    @property
    def d_m(self) -> float:
        """m. Distance between the two centres of mass with the spring at rest: ``d2 + d4 + l0``."""
        return self.d2 + self.d4 + self.l0

    @property
    def k_value(self) -> float:
        """N/m. The stiffness used: ``k`` if given, else the §3.4 design value ``m1 g / (0.2 l0)``."""
        if self.k is not None:
            return self.k
        return design.spring_stiffness(self.m1, self.l0, self.g)

    @property
    def beta_value(self) -> float:
        """N·s/m. The damping used: ``beta`` if given, else ``2 xi sqrt(m1 k_value)`` (§3.4)."""
        if self.beta is not None:
            return self.beta
        return design.damping_coefficient(self.m1, self.k_value, self.xi)

    @property
    def static_q1(self) -> float:
        """m. Height of the upper body at rest on the ground: ``d1 + d_m - m1 g / k_value``."""
        return self.d1 + self.d_m - self.m1 * self.g / self.k_value

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The parameter names accepted by :meth:`from_overrides` (and the CLI's ``--set``)."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_overrides(cls, overrides: Mapping[str, Any] | None = None) -> DropParams:
        """The paper's defaults with ``{name: value}`` applied and validated.

        An unknown name raises :class:`ConfigError` listing the known ones; values are coerced
        with the project's rules (YAML numbers, ``null`` for ``k``/``beta``) and checked.
        """
        overrides = dict(overrides or {})
        known = set(cls.field_names())
        for key in overrides:
            if key not in known:
                raise ConfigError(
                    f"unknown drop parameter {key!r} (known: {', '.join(cls.field_names())})"
                )
        return apply_mapping(cls(), overrides)
