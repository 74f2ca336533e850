"""The patient: a 10-coordinate planar biped with an above-knee prosthesis on the right side.

Built from :class:`BipedConfig` (YAML ``prosthesis_env/configs/patient/default.yaml``, dotted overrides such as
``patient.mass_kg=95``) into the one :class:`~prosthesis_env.model.multibody.MultibodyModel`.

Generalized coordinates (docs/model.md §2, eq. 9); index = joint = body:

=====  ===========  =====================================================  ======
index  name         meaning                                                unit
=====  ===========  =====================================================  ======
0      base_x       hip-frame x in the world                               m
1      base_y       hip-frame height                                       m
2      pelvis       pelvis/trunk pitch from upright (CCW +, forward lean -) rad
3      hip_r        right hip (stump) flexion +                            rad
4      pylon        prosthesis spring length, stump to prosthesis (q2)     m
5      knee_r       prosthetic knee, flexion -                             rad
6      ankle_r      prosthetic ankle, dorsiflexion +                       rad
7      hip_l        sound hip, flexion +                                   rad
8      knee_l       sound knee, flexion -                                  rad
9      ankle_l      sound ankle, dorsiflexion +                            rad
=====  ===========  =====================================================  ======

Masses and lengths: Winter's anthropometric tables (docs/model.md §6) for the biological segments of a
``mass_kg`` / ``height_m`` person; the right thigh is a residual limb (the stump, with the socket)
of ``stump_length_fraction`` of the thigh, followed by the prosthesis: the spring–damper (q2), a
light lower-thigh link, the prosthetic shank and foot at their own masses.  The prosthesis link
lengths are chosen so that the legs are of equal length with the spring at its nominal static
compression.  The spring's k and β default to the paper's design (§3.4): k = m1 g / (0.2 l0),
β = 2 ξ sqrt(m1 k), with m1 = ``design_mass_fraction`` × body mass (40 kg for the default patient,
as in the paper).
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field
from typing import Optional

from ..config import ConfigError, check_nonnegative, check_positive, check_range, load_config
from ..devices import design
from ..devices.powered_knee_ankle import ImpedanceFSM
from .multibody import Body, ContactVertex, Joint, MultibodyModel
from .terrain import parse as parse_terrain

COORDINATES = (
    "base_x", "base_y", "pelvis", "hip_r", "pylon", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l",
)
ACTUATED = COORDINATES[3:]  # B = [0_{3x7}; I_7]: the base is not actuated
VERTICES = ("heel_r", "toe_r", "heel_l", "toe_l")
#: The patient ranges that hold: the walker can be built and walks at the design impedance under
#: the default gait config (scripts/patient_ranges.py; the table in docs/walking.md, "Patient
#: ranges").  The patient config and the walk env's ``randomize`` accept these and nothing else.
MASS_RANGE_KG = (40.0, 200.0)
HEIGHT_RANGE_M = (1.5, 2.2)
FRICTION_RANGE = (0.5, 1.2)
IDX = {name: i for i, name in enumerate(COORDINATES)}
PYLON = IDX["pylon"]


@contextlib.contextmanager
def ranges_lifted():
    """Patients outside the validated ranges can be built inside this block (the scripts that walk
    a wider population: scripts/population.py, scripts/patient_ranges.py); yields the validated
    ranges (mass, height, friction)."""
    global MASS_RANGE_KG, HEIGHT_RANGE_M, FRICTION_RANGE
    documented = MASS_RANGE_KG, HEIGHT_RANGE_M, FRICTION_RANGE
    MASS_RANGE_KG = HEIGHT_RANGE_M = FRICTION_RANGE = (0.0, float("inf"))
    try:
        yield documented
    finally:
        MASS_RANGE_KG, HEIGHT_RANGE_M, FRICTION_RANGE = documented


@dataclass(frozen=True)
class SegmentFractions:
    """Winter (Table 4.1): mass fraction of body mass, segment length fraction of height, centre of
    mass from the proximal end and radius of gyration about it as fractions of segment length."""

    hat_mass: float = 0.678
    thigh_mass: float = 0.100
    shank_mass: float = 0.0465
    foot_mass: float = 0.0145
    hat_length: float = 0.288  # hip to shoulder
    thigh_length: float = 0.245
    shank_length: float = 0.246
    foot_length: float = 0.152
    foot_height: float = 0.039  # ankle above the sole
    hat_com: float = 0.626
    thigh_com: float = 0.433
    shank_com: float = 0.433
    foot_com: float = 0.50
    hat_gyration: float = 0.496
    thigh_gyration: float = 0.323
    shank_gyration: float = 0.302
    foot_gyration: float = 0.475
    heel_fraction: float = 0.25  # ankle's distance in front of the heel, fraction of foot length

    def __post_init__(self):
        for name in self.__dataclass_fields__:
            check_positive(name, getattr(self, name))


@dataclass(frozen=True)
class PatientParams:
    """The person: body mass (kg, as if intact: Winter's fractions apply to it), height (m)."""

    mass_kg: float = 75.0
    height_m: float = 1.75
    stump_length_fraction: float = 0.55  # residual limb, fraction of thigh length
    stump_mass_fraction: float = 0.65  # fraction of the intact thigh's mass left in the stump
    segments: SegmentFractions = field(default_factory=SegmentFractions)
    # the standing deviation of a band-limited noise torque at each of the patient's joints, in
    # units of m·g·L (gait/motor_noise.py): stride-to-stride variability; 0: none
    motor_noise: float = 0.0

    def __post_init__(self):
        check_range("mass_kg", self.mass_kg, *MASS_RANGE_KG, unit="kg")
        check_range("motor_noise", self.motor_noise, 0.0, 0.1)
        check_range("height_m", self.height_m, *HEIGHT_RANGE_M, unit="m")
        if not (0.1 <= self.stump_length_fraction <= 0.8):
            raise ConfigError(f"stump_length_fraction: must be in [0.1, 0.8], got {self.stump_length_fraction!r}")
        if not (0.0 < self.stump_mass_fraction <= 1.0):
            raise ConfigError(f"stump_mass_fraction: must be in (0, 1], got {self.stump_mass_fraction!r}")


#: what drives the prosthetic knee and ankle (ProsthesisParams.kind)
PROSTHESIS_KINDS = ("ideal", "powered", "semi_active")

#: the patient the semi-active knee's settings are given for (the default patient)
REFERENCE_MASS_KG = 75.0
REFERENCE_HEIGHT_M = 1.75


def knee_fit_factors(mass_kg: float, height_m: float) -> tuple[float, float]:
    """(damping factor, spring factor) that fit the semi-active knee's settings, given for the
    reference patient (75 kg, 1.75 m), to a patient of ``mass_kg`` and ``height_m``, as a
    prosthetist fits a microprocessor knee to its user (docs/physics.md, "The semi-active
    prosthesis").  Dynamic similarity (Hof 1996, *Gait & Posture* 4:222): joint moments scale as
    m·g·L, angular rates as √(g/L), so a damping (moment / rate) as m·√g·L^1.5 and a rotational
    spring (moment / angle) as m·g·L, with every length L ∝ height.  Both are exactly 1 for the
    reference patient."""
    m = mass_kg / REFERENCE_MASS_KG
    h = height_m / REFERENCE_HEIGHT_M
    return m * h ** 1.5, m * h


@dataclass(frozen=True)
class ProsthesisParams:
    """The above-knee prosthesis. Spring–damper along the thigh between stump and prosthesis (q2).

    stiffness_n_m / damping_n_s_m: None = the paper's design (§3.4) for m1 = design_mass_fraction ×
    body mass.  Limits: the spring bottoms out (rigid end stop) at ``bottom_out_fraction`` compression
    and tops out at its rest length.
    """

    rest_length_m: float = 0.15
    stiffness_n_m: Optional[float] = None
    damping_n_s_m: Optional[float] = None
    design_mass_fraction: float = 40.0 / 75.0
    design_compression: float = 0.2
    design_damping_ratio: float = math.sqrt(2.0) / 2.0
    nominal_compression: float = 0.2  # leg lengths are equal at this static compression
    bottom_out_fraction: float = 0.4
    socket_mass_kg: float = 1.0  # carried by the stump
    link_mass_kg: float = 0.6  # damper body and knee adapter below the spring
    shank_mass_kg: float = 1.4  # knee mechanism and pylon
    shank_com_fraction: float = 0.30  # from the knee (the knee mechanism is heavy)
    shank_gyration_fraction: float = 0.30
    foot_mass_kg: float = 0.7
    # what drives the prosthetic knee and ankle (docs/physics.md, "The semi-active prosthesis"):
    # "ideal" (the paper's §4 model: the gait controller's PD loops drive them, as the sound leg's),
    # "powered" (a powered knee-ankle under its own per-phase impedance controller, ``fsm``:
    # devices/powered_knee_ankle.py) or "semi_active" (an MR-damper knee, tau = -b(t)·dtheta/dt,
    # over a passive spring-damper foot)
    kind: str = "ideal"
    fsm: ImpedanceFSM = field(default_factory=ImpedanceFSM)
    knee_damping_min: float = 0.5  # N·m·s/rad, the MR knee's field-off damping
    knee_damping_max: float = 40.0  # N·m·s/rad, saturated
    knee_damper_tau_s: float = 0.01  # the MR knee's first-order lag (s)
    knee_extension_assist_n_m_rad: float = 10.0  # extension-assist spring about full extension (0: none)
    # the spring above is given for the reference patient (75 kg, 1.75 m); True: fitted to the patient
    # as m·g·L (knee_fit_factors); False: the same spring for everyone
    knee_fit_to_patient: bool = True
    foot_stiffness_n_m_rad_kg: float = 5.7  # the passive foot's ankle stiffness, per kg of body mass
    foot_damping_n_m_s_rad: float = 2.0  # its damping (the keel and heel bumper's hysteresis)

    def __post_init__(self):
        check_positive("rest_length_m", self.rest_length_m)
        if self.kind not in PROSTHESIS_KINDS:
            raise ConfigError(f"kind: must be one of {', '.join(PROSTHESIS_KINDS)}, got {self.kind!r}")
        for name in ("knee_damping_min", "knee_damping_max", "foot_stiffness_n_m_rad_kg"):
            check_positive(name, getattr(self, name))
        for name in ("knee_damper_tau_s", "knee_extension_assist_n_m_rad", "foot_damping_n_m_s_rad"):
            check_nonnegative(name, getattr(self, name))
        if self.knee_damping_min >= self.knee_damping_max:
            raise ConfigError("knee_damping_min: must be below knee_damping_max")
        for name in ("socket_mass_kg", "link_mass_kg", "shank_mass_kg", "foot_mass_kg",
                     "design_mass_fraction", "design_compression", "design_damping_ratio",
                     "shank_com_fraction", "shank_gyration_fraction"):
            check_positive(name, getattr(self, name))
        check_nonnegative("nominal_compression", self.nominal_compression)
        if self.stiffness_n_m is not None:
            check_positive("stiffness_n_m", self.stiffness_n_m)
        if self.damping_n_s_m is not None:
            check_nonnegative("damping_n_s_m", self.damping_n_s_m)
        if not (0.0 < self.bottom_out_fraction < 1.0):
            raise ConfigError(f"bottom_out_fraction: must be in (0, 1), got {self.bottom_out_fraction!r}")
        if self.nominal_compression >= self.bottom_out_fraction:
            raise ConfigError("nominal_compression: must be below bottom_out_fraction")


@dataclass(frozen=True)
class JointLimits:
    """Joint limits (rad), enforced by the stepper as unilateral constraints."""

    knee_min: float = -2.4
    knee_max: float = 0.0  # no hyperextension
    ankle_min: float = -0.8
    ankle_max: float = 0.7
    hip_min: float = -1.2
    hip_max: float = 2.0

    def __post_init__(self):
        for lo, hi in (("knee_min", "knee_max"), ("ankle_min", "ankle_max"), ("hip_min", "hip_max")):
            if not (math.isfinite(getattr(self, lo)) and math.isfinite(getattr(self, hi))):
                raise ConfigError(f"{lo}/{hi}: must be finite")
            if getattr(self, lo) >= getattr(self, hi):
                raise ConfigError(f"{lo}: must be below {hi}")


@dataclass(frozen=True)
class ContactParams:
    """Ground contact of the foot vertices (heel, toe): Coulomb friction μ and the compliance of
    the heel pad and shoe under each vertex, a Kelvin–Voigt element (docs/physics.md, "Compliant
    contact"):

    * stiffness k = body weight / ``deflection_m``: one body weight on one vertex compresses it by
      ``deflection_m`` (1 cm: the ground contact of Geyer & Herr 2010, after Gerritsen et al. 1995;
      the shod heel pad's in-vivo compression in walking, Wearing et al. 2009);
    * damping c = 2 ``damping_ratio`` sqrt(k m_leg), with m_leg the mass of one leg (what the heel
      pad stops at heel strike): ζ = 0.11 dissipates half the impact energy of that mass, the heel
      pad's 47–62 % in impact tests (Aerts et al. 1995).

    ``deflection_m = 0`` makes the vertices rigid; only then does Newton's ``restitution`` apply.
    """

    mu: float = 0.8
    restitution: float = 0.0
    deflection_m: float = 0.01
    damping_ratio: float = 0.11

    def __post_init__(self):
        check_range("mu", self.mu, *FRICTION_RANGE)
        if not (0.0 <= self.restitution <= 1.0):
            raise ConfigError(f"restitution: must be in [0, 1], got {self.restitution!r}")
        check_nonnegative("deflection_m", self.deflection_m)
        check_nonnegative("damping_ratio", self.damping_ratio)
        if self.deflection_m > 0.1:
            raise ConfigError(f"deflection_m: a heel pad compresses by millimetres, got {self.deflection_m!r} m")


@dataclass(frozen=True)
class BipedConfig:
    """Root of the patient configuration (YAML: the keys below, each a mapping)."""

    patient: PatientParams = field(default_factory=PatientParams)
    prosthesis: ProsthesisParams = field(default_factory=ProsthesisParams)
    limits: JointLimits = field(default_factory=JointLimits)
    contact: ContactParams = field(default_factory=ContactParams)
    gravity: float = 9.81
    #: the ground: a spec of model/terrain.py (``ramp:+5``, ``rough:0.02``, ``stairs:down``, ``course:3``)
    terrain: str = "flat"

    def __post_init__(self):
        check_positive("gravity", self.gravity)
        parse_terrain(self.terrain)  # a bad spec is named here, at load

    @classmethod
    def load(cls, path=None, overrides=None) -> BipedConfig:
        """Defaults, then the YAML file ``path`` (if given), then dotted ``overrides``."""
        return load_config(cls, path, overrides)

    # ---- derived quantities -------------------------------------------------------------
    @property
    def design_load_kg(self) -> float:
        return self.prosthesis.design_mass_fraction * self.patient.mass_kg

    @property
    def spring_stiffness(self) -> float:
        p = self.prosthesis
        if p.stiffness_n_m is not None:
            return p.stiffness_n_m
        return design.spring_stiffness(self.design_load_kg, p.rest_length_m, self.gravity, p.design_compression)

    @property
    def spring_damping(self) -> float:
        p = self.prosthesis
        if p.damping_n_s_m is not None:
            return p.damping_n_s_m
        return design.damping_coefficient(self.design_load_kg, self.spring_stiffness, p.design_damping_ratio)

    def build(self) -> MultibodyModel:
        return build_biped(self)


def _gyr_inertia(mass: float, length: float, fraction: float) -> float:
    return mass * (fraction * length) ** 2


def build_biped(cfg: BipedConfig) -> MultibodyModel:
    """The default patient's model description from its configuration."""
    P, S, R, L = cfg.patient, cfg.patient.segments, cfg.prosthesis, cfg.limits
    H, M = P.height_m, P.mass_kg
    l_hat, l_th, l_sh = S.hat_length * H, S.thigh_length * H, S.shank_length * H
    l_ft, h_ft = S.foot_length * H, S.foot_height * H
    heel_x, toe_x = -S.heel_fraction * l_ft, (1.0 - S.heel_fraction) * l_ft

    m_hat, m_th, m_sh, m_ft = S.hat_mass * M, S.thigh_mass * M, S.shank_mass * M, S.foot_mass * M
    l_stump = P.stump_length_fraction * l_th
    q2_nominal = R.rest_length_m * (1.0 - R.nominal_compression)
    l_link = l_th - l_stump - q2_nominal
    if l_link <= 0.01:
        raise ConfigError(
            f"prosthesis.rest_length_m: {R.rest_length_m} m leaves no room below the stump "
            f"(thigh {l_th:.3f} m, stump {l_stump:.3f} m)"
        )
    m_stump = P.stump_mass_fraction * m_th + R.socket_mass_kg
    # stump com: the residual limb's own com (Winter's fraction of its length) and the socket's near
    # the distal end, mass-weighted
    c_stump = (P.stump_mass_fraction * m_th * S.thigh_com * l_stump + R.socket_mass_kg * 0.8 * l_stump) / m_stump

    def foot_body(name, mass):
        return Body(
            name, mass, (heel_x + S.foot_com * l_ft, -0.5 * h_ft),
            _gyr_inertia(mass, l_ft, S.foot_gyration), ((heel_x, -h_ft), (toe_x, -h_ft)),
        )

    down = lambda l: ((0.0, 0.0), (0.0, -l))  # noqa: E731 - segment drawn from joint down
    bodies = (
        Body("base_x_slider", 0.0, (0.0, 0.0), 0.0),
        Body("base_y_slider", 0.0, (0.0, 0.0), 0.0),
        Body("pelvis", m_hat, (0.0, S.hat_com * l_hat), _gyr_inertia(m_hat, l_hat, S.hat_gyration),
             ((0.0, 0.0), (0.0, l_hat))),
        Body("stump", m_stump, (0.0, -c_stump), _gyr_inertia(m_stump, l_stump, S.thigh_gyration), down(l_stump)),
        Body("prosthesis_link", R.link_mass_kg, (0.0, -0.5 * l_link),
             _gyr_inertia(R.link_mass_kg, l_link, 0.3), down(l_link)),
        Body("prosthetic_shank", R.shank_mass_kg, (0.0, -R.shank_com_fraction * l_sh),
             _gyr_inertia(R.shank_mass_kg, l_sh, R.shank_gyration_fraction), down(l_sh)),
        foot_body("prosthetic_foot", R.foot_mass_kg),
        Body("thigh_l", m_th, (0.0, -S.thigh_com * l_th), _gyr_inertia(m_th, l_th, S.thigh_gyration), down(l_th)),
        Body("shank_l", m_sh, (0.0, -S.shank_com * l_sh), _gyr_inertia(m_sh, l_sh, S.shank_gyration), down(l_sh)),
        foot_body("foot_l", m_ft),
    )
    q2_min = R.rest_length_m * (1.0 - R.bottom_out_fraction)
    joints = (
        Joint("base_x", "prismatic", -1, (0.0, 0.0), (1.0, 0.0)),
        Joint("base_y", "prismatic", 0, (0.0, 0.0), (0.0, 1.0)),
        Joint("pelvis", "revolute", 1),
        Joint("hip_r", "revolute", 2, lower=L.hip_min, upper=L.hip_max),
        Joint("pylon", "prismatic", 3, (0.0, -l_stump), (0.0, -1.0), lower=q2_min, upper=R.rest_length_m),
        Joint("knee_r", "revolute", 4, (0.0, -l_link), lower=L.knee_min, upper=L.knee_max),
        Joint("ankle_r", "revolute", 5, (0.0, -l_sh), lower=L.ankle_min, upper=L.ankle_max),
        Joint("hip_l", "revolute", 2, lower=L.hip_min, upper=L.hip_max),
        Joint("knee_l", "revolute", 7, (0.0, -l_th), lower=L.knee_min, upper=L.knee_max),
        Joint("ankle_l", "revolute", 8, (0.0, -l_sh), lower=L.ankle_min, upper=L.ankle_max),
    )
    C = cfg.contact
    kc = M * cfg.gravity / C.deflection_m if C.deflection_m > 0 else 0.0
    cc = 2.0 * C.damping_ratio * math.sqrt(kc * (m_th + m_sh + m_ft))
    vertices = tuple(
        ContactVertex(name, body, (x, -h_ft), kc, cc)
        for name, body, x in (("heel_r", 6, heel_x), ("toe_r", 6, toe_x), ("heel_l", 9, heel_x), ("toe_l", 9, toe_x))
    )
    k, beta = cfg.spring_stiffness, cfg.spring_damping
    return MultibodyModel(
        name="biped_above_knee",
        bodies=bodies,
        joints=joints,
        vertices=vertices,
        gravity=cfg.gravity,
        mu=cfg.contact.mu,
        restitution=cfg.contact.restitution,
        passive=((PYLON, k, beta, R.rest_length_m),),
        terrain=None if cfg.terrain == "flat" else parse_terrain(cfg.terrain),
        meta={
            "leg_length_m": l_th + l_sh,
            "foot_height_m": h_ft,
            "foot_length_m": l_ft,
            "q2_nominal_m": q2_nominal,
            "stump_length_m": l_stump,
            "spring_stiffness_n_m": k,
            "spring_damping_n_s_m": beta,
            "contact_stiffness_n_m": kc,
            "contact_damping_n_s_m": cc,
            "body_mass_kg": M,
            "height_m": H,
        },
    )
