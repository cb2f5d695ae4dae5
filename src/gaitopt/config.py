"""Typed, strict configuration (TOML in, JSON-able dict out).

Every table maps onto a frozen dataclass.  Unknown keys, wrong types, NaN and
non-physical values raise :class:`~gaitopt.errors.ConfigError` naming the field
(``robot.thigh.mass``) and what is allowed.  SI units throughout.

Defaults are the paper's numerical study: Table I robot (uniform rods,
COM at mid-length, I = mL²/12), Table II gait (S = 0.5 m, T = 0.5 s).
"""
from __future__ import annotations

import dataclasses
import functools
import math
import re
import tomllib
import typing
from dataclasses import dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any, Literal

from .errors import ConfigError, show

from .costs import COST_NAMES
from .methods import METHOD_NAMES, METHODS  # noqa: F401  (names used in the Literal annotations)

PRESETS = ("default", "paper")


@dataclass(frozen=True)
class Link:
    """One rigid link of the built-in biped.

    ``com`` (m): distance of the link's centre of mass from the joint it hangs
    on, along the link — for the torso from the *hip* joints (its bottom end,
    where both thighs hang) upward, for a thigh from the hip downward, for a
    shin from the knee downward to the foot.  It must lie on the link
    (0 ≤ com ≤ length, else a ConfigError).
    (Kelly's five-link walker measures the torso COM from the shoulders: enter
    length − that.)  ``inertia`` (kg m²): moment of inertia about the pitch
    (y) axis through the COM (not about the joint: the model adds m·com²
    itself).  ``None`` means the uniform-rod values L/2 and mL²/12.  See
    :data:`LINK_MEANING`; :func:`link_warnings` flags implausible values and
    ``gaitopt config`` prints them."""

    length: float                   # m, joint to joint (a shin: knee to foot)
    mass: float                     # kg
    com: float | None = None        # m from the joint it hangs on, along the link (above); unset: length/2
    inertia: float | None = None    # kg m², about the pitch axis through the COM; unset: mass·length²/12

    @property
    def com_offset(self) -> float:
        return self.length / 2 if self.com is None else self.com

    @property
    def pitch_inertia(self) -> float:
        return self.mass * self.length**2 / 12 if self.inertia is None else self.inertia


LINK_MEANING = {
    "torso": "com: metres from the hip joints (the torso's bottom end) up the torso; inertia: about the "
             "pitch axis through the torso's COM",
    "thigh": "com: metres from the hip joint down the thigh; inertia: about the pitch axis through the "
             "thigh's COM",
    "shin": "com: metres from the knee joint down the shin (towards the foot); inertia: about the pitch "
            "axis through the shin's COM",
}


def link_warnings(robot: "Robot") -> list[str]:
    """Implausible but legal link values (a com off the link is an error, see :func:`validate`):

    - a radius of gyration sqrt(I/m) about the COM longer than the link (no rigid
      link of that length has it: an inertia about the joint, or in g cm^2?);
    - ``com`` given without ``inertia``: the inertia is then the uniform rod's
      m L²/12, which belongs to a COM at mid-length."""
    out = []
    if robot.urdf:
        return out
    for name in ("torso", "thigh", "shin"):
        link = getattr(robot, name)
        k = math.sqrt(link.pitch_inertia / link.mass)
        if k > link.length:
            out.append(f"robot.{name}: radius of gyration sqrt(I/m) = {k:.3g} m is longer than the link "
                       f"({link.length:g} m); is inertia about the COM, in kg m^2?")
        if link.com is not None and link.inertia is None and abs(link.com - link.length / 2) > 1e-9:
            out.append(f"robot.{name}: com = {link.com:g} m is set but inertia is not: the uniform rod's "
                       f"m L^2/12 = {link.pitch_inertia:.4g} kg m^2 about the COM is used")
    return out


@dataclass(frozen=True)
class Drive:
    """One joint's drive: a motor, its gear and what happens to braking energy.

    The chain from the battery to the joint, as the ``battery`` cost, the voltage envelope
    and the reports use it (``G`` the gear ratio, ``ω`` the joint speed, ``τ`` the joint torque
    the drive delivers to the link, ``τ_f = c·tanh(ω/ω_c) + b·ω`` its friction):

    - current ``i = (τ + τ_f) / (k_t G)``; copper loss ``R i²``;
    - mechanical power into the gear ``P = ω (τ + τ_f)``; the motor delivers ``P/η`` when the
      gear drives the link and receives ``η P`` when the link drives it back (``η`` the gear
      efficiency; of the two, the direction that costs more is taken when the copper loss
      exceeds the mechanical power, i.e. near standstill: conservative there);
    - electrical power ``P_e = max(P/η + R i², η P + R i²)``; drawn from the battery
      ``max(P_e, η_r P_e)`` with ``η_r`` the regeneration efficiency (0: braking energy is
      wasted, 1: all of it returns);
    - the motor's terminal voltage ``R i + k_t G ω`` stays within ±``voltage`` (the
      torque–speed envelope; inductance neglected, the current's time constant L/R being far
      shorter than a step);
    - the rotor's inertia ``J_m`` appears at the joint as ``G² J_m`` on the diagonal of the
      mass matrix (Pinocchio's *armature*).

    ``torque_constant`` is the motor's (N m/A; in SI also its back-EMF constant, V s/rad).  A
    catalogue entry (``examples/drives.toml``) names its ``source``."""

    torque_constant: float = 0.1                # N m/A at the motor (= back-EMF constant, V s/rad)
    resistance: float = 0.5                     # ohm, winding resistance (terminal to terminal)
    inductance: float = 0.0                     # H, winding inductance (reported; 0: unknown)
    rotor_inertia: float = 0.0                  # kg m² at the motor; G² J_m is added to the joint's inertia
    voltage: float | None = None                # V, supply; unset: no back-EMF (torque–speed) limit
    peak_current: float | None = None           # A; |τ + τ_f| ≤ k_t G i_peak; unset: no limit from the drive
    continuous_current: float | None = None     # A, RMS rating (thermal check in reports); unset: not checked
    mass: float = 0.0                           # kg, motor and gear (reported; the links' masses include it)
    gear_ratio: float = 50.0                    # motor turns per joint turn (G)
    gear_efficiency: float = 1.0                # η in (0, 1]; harmonic drives are about 0.7
    coulomb_friction: float = 0.0               # N m at the joint, c of c·tanh(ω/ω_c)
    viscous_friction: float = 0.0               # N m s/rad at the joint, b of b·ω
    regeneration_efficiency: float = 0.0        # η_r in [0, 1]: share of braking power returned to the supply
    torque_rate_limit: float | None = None      # N m/s, |dτ/dt| at the joint (torque slew); unset: none
    gear_ratio_min: float | None = None         # bounds of G when design.optimize has gear_ratio; unset: G/4
    gear_ratio_max: float | None = None         # unset: 4 G
    source: str = ""                            # datasheet(s) the figures come from

    @property
    def joule_coefficient(self) -> float:
        """W per (N m)² at the joint: R / (k_t G)²."""
        return self.resistance / (self.torque_constant * self.gear_ratio) ** 2

    @property
    def reflected_inertia(self) -> float:
        """kg m² at the joint: G² J_m."""
        return self.gear_ratio ** 2 * self.rotor_inertia

    @property
    def peak_torque(self) -> float:
        """N m at the joint from the peak current (inf: unset)."""
        return math.inf if self.peak_current is None else self.torque_constant * self.gear_ratio * self.peak_current

    @property
    def continuous_torque(self) -> float:
        """N m at the joint from the continuous current (inf: unset)."""
        return (math.inf if self.continuous_current is None
                else self.torque_constant * self.gear_ratio * self.continuous_current)

    @property
    def no_load_speed(self) -> float:
        """rad/s at the joint where the back-EMF alone takes the whole supply (inf: no voltage)."""
        return math.inf if self.voltage is None else self.voltage / (self.torque_constant * self.gear_ratio)


FRICTION_SPEED = 0.05   # rad/s: ω_c of the Coulomb friction's smooth sign tanh(ω/ω_c)

# the Actuator keys that, when set, override its drive's value
DRIVE_OVERRIDES = ("resistance", "torque_constant", "gear_ratio", "torque_rate_limit")


@dataclass(frozen=True)
class Actuator:
    """Limits and drive of one joint type (applied to both legs).

    Angles in rad, torque in N m, speed in rad/s.  ``drive`` names a table of
    ``[robot.drives]`` (motor, gear, regeneration; see :class:`Drive`); unset: the
    placeholder ``Drive()`` (0.5 ohm, 0.1 N m/A, 50:1, ideal gear).  ``resistance``,
    ``torque_constant``, ``gear_ratio`` and ``torque_rate_limit``, when set, override
    the drive's for this joint type.  For a URDF robot, ``lower``, ``upper``,
    ``torque_limit`` and ``speed_limit`` left unset come from the joint's URDF
    ``<limit>``, so one key can be changed without restating the others.
    ``spring_stiffness`` k and ``spring_rest_angle`` θ_0: a parallel elastic element at
    each joint of the type, τ_spring = −k (θ − θ_0) added to the drive's τ on the link
    (the dynamics, the verification and the replay); costs and drive limits are of the
    drive's τ alone."""

    lower: float | None = None               # rad; unset (URDF robots): the joint's URDF limit
    upper: float | None = None               # rad; unset (URDF robots): the joint's URDF limit
    torque_limit: float | None = None        # N m, |τ|; unset (URDF robots): the joint's URDF effort
    speed_limit: float | None = None         # rad/s, |ω|; unset (URDF robots): the joint's URDF velocity
    drive: str | None = None                 # a name in [robot.drives]; unset: the placeholder Drive()
    resistance: float | None = None          # ohm; unset: the drive's
    torque_constant: float | None = None     # N m/A at the motor; unset: the drive's
    gear_ratio: float | None = None          # unset: the drive's
    torque_rate_limit: float | None = None   # N m/s, |dτ/dt|; unset: the drive's, else constraints.max_torque_rate
    # a parallel spring at the joint: the link sees τ − k (θ − θ_0), the drive supplies τ (0: none)
    spring_stiffness: float = 0.0            # N m/rad, k (a design variable of [design] springs)
    spring_rest_angle: float = 0.0           # rad, θ_0: the joint angle at which the spring is relaxed


def effective_drive(robot: "Robot", actuator: Actuator) -> Drive:
    """The drive of ``actuator``: its named ``[robot.drives]`` table (or ``Drive()``) with the
    actuator's own overrides (:data:`DRIVE_OVERRIDES`) laid over it."""
    base = robot.drives[actuator.drive] if actuator.drive is not None else Drive()
    over = {k: getattr(actuator, k) for k in DRIVE_OVERRIDES if getattr(actuator, k) is not None}
    return replace(base, **over) if over else base


# The built-in robot's drive at its hips and knees: a generic brushless motor on a 50:1 harmonic
# drive, figures of that class rather than one product's (examples/drives.toml has real ones).
# Its ratings leave the default gait room (peak current 100 A: 500 N m at the joint, above the
# actuators' 400 N m torque limit, so that limit is the one that binds if any; 96 V: 19 rad/s
# unloaded), so the solution says what the gait needs instead of returning the limits.  The torque
# rate 3000 N m/s (150 N m in 50 ms) is the drive's torque slew: without a bound the knee's torque
# jumps within one interval after touchdown and its peak grows with the mesh; with it the peaks
# converge (docs/drives.md).
BUILTIN_DRIVE = Drive(
    torque_constant=0.1, resistance=0.5, rotor_inertia=1e-5, voltage=96.0, peak_current=100.0,
    continuous_current=20.0, gear_ratio=50.0, gear_efficiency=0.7, torque_rate_limit=3000.0,
    source="generic placeholder: 0.1 N m/A, 0.5 ohm, 100 g cm^2 rotor brushless motor on a 50:1 harmonic "
           "drive (efficiency about 70 %, as the paper quotes)")


@dataclass(frozen=True)
class Sole:
    """A flat foot (``[robot.sole]``): the sole of each foot link, from its heel
    to its toe, as two points (x, z) in the foot link's own frame (the link ``robot.feet`` names; x
    forward, z up).  Both feet share it (they are mirror images).  A foot with a sole in contact is
    pinned flat: the heel in x and z, the toe in z, its ground force a tangential force and two
    normal forces (heel and toe, each ≥ 0), so that the centre of pressure stays on the sole; the
    friction cone bounds the tangential force by μ times their sum.  The heel must lie behind the
    toe and the foot frame's origin between them along x (heel x ≤ 0 ≤ toe x).  With the floating
    base (3-D) the sole is a rectangle ``width`` wide centred on the foot frame, level (heel z = toe
    z), the foot pinned flat by six rows and its ground reaction a wrench with its centre of
    pressure in the rectangle and its yaw torque within ``yaw_friction`` F_z.  Unset: point feet."""

    heel: list[float] | None = None      # [x, z] (m) in the foot link's frame; unset: point feet
    toe: list[float] | None = None       # [x, z] (m) in the foot link's frame; unset: point feet
    # the floating base's (3-D) flat feet only (docs/feet.md, "Flat feet in 3-D"): the sole's width
    # across y (m), centred on the foot frame; required there, unused in the plane
    width: float | None = None
    # 3-D flat feet: the yaw friction torque's bound per newton of normal force, |m_z| <= yaw_friction
    # F_z (m; the moment about the sole point below the foot frame's origin)
    yaw_friction: float = 0.01

    @property
    def flat(self) -> bool:
        return self.heel is not None or self.toe is not None


@dataclass(frozen=True)
class Robot:
    """The built-in planar five-link biped (torso, two thighs, two shins).

    The hips sit at the bottom of the torso, point feet at the shin tips.
    Joint angles are rotations about +y (REP-103: x forward, z up), so a
    positive hip angle swings the leg backward and a positive knee angle
    flexes the knee (the shin folds backward); knee ≥ 0 forbids hyperextension."""

    torso: Link = Link(0.6, 20.0)     # Table I: 0.6 m, 20 kg
    thigh: Link = Link(0.3, 10.0)     # Table I: 0.3 m, 10 kg (each leg)
    shin: Link = Link(0.3, 10.0)      # Table I: 0.3 m, 10 kg (each leg)
    # both hip joints (angle 0: the thigh along the torso; positive swings the leg backward)
    hip: Actuator = Actuator(lower=-2.0, upper=2.0, torque_limit=400.0, speed_limit=25.0, drive="hip")
    # both knee joints (angle 0: straight; positive flexes; lower ≥ 0: no hyperextension)
    knee: Actuator = Actuator(lower=0.0, upper=2.6, torque_limit=400.0, speed_limit=25.0, drive="knee")
    hip_width: float = 0.2                  # m, lateral distance of the hips (no effect in the sagittal plane)
    gravity: float = 9.81                   # m/s², along world −z
    # a robot of your own: its URDF replaces the built-in links and hip/knee above
    urdf: str | None = None                 # path, or "example-robot-data:NAME" (e.g. bolt)
    feet: list[str] | None = None           # [LEFT_FRAME, RIGHT_FRAME] (default: the two *foot* links)
    lock: dict[str, float] = field(default_factory=dict)       # joint → angle (rad), made fixed
    joint_types: dict[str, str] = field(default_factory=dict)  # joint → actuator type (URDF robots)
    actuators: dict[str, Actuator] = field(default_factory=dict)  # type → limits, drive
    # name → motor, gear, regeneration (the built-in robot's: BUILTIN_DRIVE at hips and knees)
    drives: dict[str, Drive] = field(default_factory=lambda: {"hip": BUILTIN_DRIVE, "knee": BUILTIN_DRIVE})
    mirror: dict[str, str] = field(default_factory=dict)       # explicit left→right joint pairs
    # URDF robots: lock every joint off the paths from the root link to the feet (torso, arms, head)
    legs_only: bool = True
    # planar: the sagittal model (base x, z, pitch; the pitch joints actuated, the others locked);
    # floating: the 3-D free-floating base (x, y, z, roll, pitch, yaw) and every leg joint
    base: Literal["planar", "floating"] = "planar"
    # flat feet: the sole of each foot link (heel and toe), docs/feet.md; unset: point feet
    sole: Sole = Sole()
    # with the floating base: free (the 3-D gait), or guided (an ideal guide holds y, roll and yaw
    # at 0 and reports its force and moments; the joints not about the pitch axis locked: the
    # 3-D model's sagittal solution, models/guided.py)
    lateral: Literal["free", "guided"] = "free"

    @property
    def leg_length(self) -> float:
        return self.thigh.length + self.shin.length

    @property
    def total_mass(self) -> float:
        return self.torso.mass + 2 * (self.thigh.mass + self.shin.mass)


@dataclass(frozen=True)
class PhaseSpec:
    """One phase of a gait written as data (``[gait.phases.NAME]``, in the file's order; NAME letters,
    digits and single underscores).  Its duration, a share of the step period T, is fixed
    (``duration``), free within bounds (``duration_min``/``duration_max``: the one timing variable
    α) or, with none of the three, the rest of T.  The rules (problem/schedule.py): the first phase
    pins the robot's first foot, the last one leaves the second foot (which lands at (S, 0)) free,
    a phase pins no contact the phase before it left free, no two phases in a row are without
    contact, at most one phase is free and one takes the rest, and the shares sum to 1."""

    contacts: list[str]                  # the pinned contact frames (the robot's feet); [] for a flight
    duration: float | None = None        # fixed share of T, in (0, 1)
    duration_min: float | None = None    # free: the least share of T
    duration_max: float | None = None    # free: the largest share of T
    intervals: int | None = None         # unset: solver.intervals_stance (one contact), else intervals_flight
    # flat feet (robot.sole, planar): a pinned foot that touches the ground with its heel or its toe
    # only and rotates about it ("heel", "toe"; unset: the whole sole); docs/feet.md, "Foot rotation"
    pivot: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Gait:
    """Table II: step length S (m) and step period T (s); bounds on the
    support ratio α (stance duration αT)."""

    # run: stance + flight (alpha free); walk: single support, alpha = 1; hop: stance + flight landing the
    # same foot (no leg swap); skip: step and hop on one foot, then the other (a touchdown within the step)
    kind: Literal["run", "walk", "hop", "skip"] = "run"
    step_length: float = 0.5               # m, S: from one foothold to the next
    step_period: float = 0.5               # s, T: the duration of one step (speed S/T)
    alpha_min: float = 0.2                 # least support ratio α (running; stance lasts αT)
    alpha_max: float = 0.9                 # largest support ratio α, below 1 (running)
    # fixed: S and T as given; optimal: T is a decision variable in [step_period_min,
    # step_period_max] at the speed v = step_length/step_period (S = v T), started at step_period;
    # the solution reports the solved S and T (docs/sweeps.md)
    stride: Literal["fixed", "optimal"] = "fixed"
    step_period_min: float = 0.2           # s, least step period of an optimal stride
    step_period_max: float = 1.5           # s, largest step period of an optimal stride
    # m, 3-D (robot.base = "floating"): the lateral distance from one foothold to the next;
    # unset: chosen by the optimiser (within 0 and step_width_max)
    step_width: float | None = None
    step_width_max: float = 0.5            # m, the largest free step width
    # walk: begin each step with a double-support phase of (1 − α)T (α, the single-support share, free
    # within [alpha_min, alpha_max]; solver.intervals_flight intervals); off: single support only, α = 1
    double_support: bool = False
    # a phase sequence of your own ([gait.phases.NAME] tables, PhaseSpec), replacing the kind's built-in
    # one (kind then only labels the gait); empty: the kind's (run, walk, walk with double support)
    phases: dict[str, PhaseSpec] = field(default_factory=dict)

    @property
    def speed(self) -> float:
        return self.step_length / self.step_period


@dataclass(frozen=True)
class Cost:
    """What is minimised.  Default: ``electrical`` without regeneration (motor
    Joule losses, negative electrical power wasted); ``battery`` adds each joint's
    drive losses (friction, gear efficiency, regeneration efficiency: :class:`Drive`);
    ``net-work`` is the paper's eq. (9).  ``regeneration`` applies to
    ``electrical``.  ``regularization`` (W per
    (N m)²) adds Σ w τ² to any cost to keep the problem from being singular;
    reported costs never include it."""

    name: Literal[COST_NAMES] = "electrical"          # the names of costs.py's REGISTRY
    regeneration: bool = False        # electrical: negative electrical power is recovered, not wasted
    regularization: float = 1e-4      # W/(N m)², weight w of Σ w τ² in the objective (not in reported costs)


@dataclass(frozen=True)
class Constraints:
    """Physical feasibility the paper omits, each switchable (the ``paper``
    preset turns all of them off).

    Actuators.  ``torque_continuity``: a motor's torque does not jump, so the
    torques are continuous at lift-off and at landing (the last flight torque
    equals the next step's first stance torque, legs swapped by K).
    ``max_torque_rate`` (N m/s, unset: no limit) bounds |dτ/dt| of every joint
    (``robot.<type>.torque_rate_limit`` overrides it per actuator type); it is
    enforced between consecutive knots and, as continuity, across the
    transitions.  With it the peaks converge under mesh refinement instead of
    growing into one-interval spikes.

    Take-off.  ``takeoff_ramp``: the normal force reaches zero at lift-off
    with a bounded rate, F_n(t) ≤ ``max_normal_force_rate``·m g·(t_liftoff − t),
    so the ramp lasts a time, not one interval, and refining the mesh does not
    shorten it.  The default 25 m g/s is a runner's push-off (the vertical
    ground force of human running falls from about 2.5 m g to zero in about
    0.1 s): a fall from 1 m g takes at least 40 ms, five stance intervals of
    the default mesh.  Applies with ``unilateral`` only.

    Posture.  ``pitch_limits``: the base (torso) pitch stays in
    [``pitch_min``, ``pitch_max``] rad, positive leaning forward.  Default
    ±0.35 rad (±20°): a runner's torso leans a few degrees forward; without it
    the energy optimum leans 20–60°.

    Soft landing.  ``soft_landing``: the landing foot's velocity just before
    impact has |forward| ≤ ``touchdown_forward_speed`` and downward ≤
    ``touchdown_down_speed`` (m/s).  Defaults: 2 m/s forward (the swing foot
    moves forward at about twice the body speed at mid-swing and must have
    slowed by touchdown; without the bound optima land at up to 4.9 m/s, and
    1 m/s makes walking solves such as Kelly's walker at 0.71 m/s fail to
    converge), 1 m/s down (the speed of a 5 cm drop; up to 3.2 m/s without it).

    Drives.  ``drive_limits``: each joint's drive (:class:`Drive`) keeps its terminal voltage
    within ±``voltage`` and its current within ±``peak_current``, where those are set
    (transcription/actuation.py states where the rows sit and what holds between points).
    A solve from scratch leaves these rows out of the NLP at first (``solver.screen_drive_limits``).

    The adjoint-cg method enforces none of them and refuses them when on."""

    unilateral: bool = True     # normal force ≥ 0 in stance, landing impulse ≥ 0
    friction: bool = True       # |F_x| ≤ μ F_z, also for the landing impulse
    mu: float = 0.8             # friction coefficient of the ground
    clearance: bool = True      # feet above ground except the stance/landing contact
    swing_height: float = 0.05  # m, least swing-foot height at mid-step (profile 4h·s(1−s), s = t/T; not in a hop)
    joint_limits: bool = True   # joint angles within each actuator's [lower, upper]
    torque_limits: bool = True  # |τ| ≤ each actuator's torque_limit
    speed_limits: bool = True   # |joint speed| ≤ each actuator's speed_limit
    # the speed limits on the whole Hermite–Simpson cubic of each interval (rows on its Bézier control
    # points, transcription/collocation.py: speed_between_rows); false: at the knots and midpoints only
    speed_between_points: bool = True
    # a free foot's clearance on the Hermite interpolant of its margin between the points (rows on its
    # Bézier control points, transcription/clearance.py); false: at the knots and midpoints only
    clearance_between_points: bool = True
    torque_continuity: bool = True          # torques continuous at lift-off and at landing (leg swap K)
    max_torque_rate: float | None = None    # N m/s, |dτ/dt| of every joint; unset: no limit
    takeoff_ramp: bool = True               # F_n ≤ max_normal_force_rate·m g·(t_liftoff − t)
    max_normal_force_rate: float = 25.0     # m g per second
    pitch_limits: bool = True               # base (torso) pitch in [pitch_min, pitch_max]
    pitch_min: float = -0.35                # rad (positive: leaning forward)
    pitch_max: float = 0.35                 # rad
    soft_landing: bool = True               # landing foot's velocity just before impact bounded
    touchdown_forward_speed: float = 2.0    # m/s, |forward velocity| of the landing foot
    touchdown_down_speed: float = 1.0       # m/s, downward velocity of the landing foot
    drive_limits: bool = True               # each drive's voltage envelope and peak current (robot.drives)


@dataclass(frozen=True)
class Solver:
    """Transcription and NLP settings.  ``intervals_*``: intervals per phase
    (Hermite–Simpson intervals for collocation, control intervals for
    adjoint-cg); unset: the method's default (``methods.METHODS``).  ``max_time``:
    wall-clock limit in s for the solve (building the NLP included); a solve
    that reaches it stops with status ``time-limit``.  ``jit`` (on by default):
    compile the collocation NLP's derivative functions to C with the system
    compiler, cached in gaitopt's cache folder (diskcache.py: ``$GAITOPT_CACHE``, else the
    platform's user cache folder): the first solve of a robot and constraint set pays the compile
    (tcc: hundredths of a second), later ones load the library (gcc's optimised build of it when
    ``gaitopt cache build`` has made it: transcription/jit.py); without a compiler, a warning and
    the uncompiled functions (the same numbers, slower).  ``hessian_shift``: "carry" (default)
    starts each IPOPT iteration's inertia correction at half the previous one's Hessian shift,
    "ipopt" unshifted (IPOPT's own; see solvers/ipopt.py:CARRY_DIVISOR).  ``kkt_split`` (off by
    default; opt-in): IPOPT's KKT factorisations on two cores (solvers/kkt_split.py).  It patches
    the whole process: libipopt's GOT entry for ``dmumps_c`` is rewritten to a wrapper, and every
    MUMPS call in the process, from any IPOPT instance or thread, then runs behind one global
    mutex.  It helps a process that runs one solve at a time on a machine with a second core to
    spare (a default solve's factorisations in about half the time); it hinders one that solves in
    several threads at once.  ``starts`` (collocation): where a
    solve from scratch starts, each solved and the cheapest converged kept: "guess" (the built-in
    guess) or a cost's name (that cost's optimum at the same gait); unset: the cost's own
    (costs.py: CostSpec.starts; starts.py).  ``screen_drive_limits`` (on by default): a
    collocation solve (``gaitopt.solve``, the CLI's, ``gaitopt.Solver``'s) is made without the
    drive limits' rows first; if its solution keeps every one of them (checked at the rows' own
    points) it is the answer, the limits inactive there and their multipliers zero, else the NLP
    with the rows is solved from it (a Solver's next warm start from that solution then takes its
    primal values only).  The NLP with design variables (``design.optimize``) holds the rows
    throughout."""

    name: Literal[METHOD_NAMES] = "collocation"       # the names of methods.py's METHODS
    intervals_stance: int | None = None   # intervals of the stance phase; unset: the method's default
    intervals_flight: int | None = None   # intervals of the flight phase (running); unset: the method's default
    max_iter: int = 3000               # iteration limit (adjoint-cg: Gauss–Newton + CG); status "max-iterations"
    max_time: float | None = None      # s of wall clock for the whole solve; unset: no limit ("time-limit")
    tol: float = 1e-8                  # IPOPT's convergence tolerance (tol)
    linear_solver: Literal["mumps", "spral"] = "mumps"   # IPOPT's linear solver (kkt_split needs mumps)
    # IPOPT's inertia correction: "carry" starts it at half the previous iteration's Hessian shift
    # (solvers/ipopt.py); "ipopt" tries each iteration's factorisation unshifted first
    hessian_shift: Literal["ipopt", "carry"] = "carry"
    # opt-in: two cores for IPOPT's KKT factorisations (MUMPS; solvers/kkt_split.py): the time ring's
    # two halves in parallel and a dense Schur complement; needs a C compiler and a second core, and
    # patches libipopt's dmumps_c for the whole process (all MUMPS calls behind one mutex)
    kkt_split: bool = False
    # where a solve from scratch starts (starts.py): "guess" or cost names; unset: the cost's default
    starts: list[str] | None = None
    jit: bool = True                   # compile the NLP's derivative functions (C, cached on disk; collocation)
    # a solve leaves the drive limits' rows (constraints.drive_limits) out, and the speed limits' and
    # feet's clearance rows between the points, checks them on the solution at the same points, and
    # solves again with them only if one breaks (api.py: _screened); false: the rows are in the NLP
    # throughout
    screen_drive_limits: bool = True
    # the collocation mesh's first interval at each end of a phase (a touchdown or lift-off) over an
    # interior one, the next ones 1.5 times longer each (transcription/collocation.py: graded_knots);
    # 1: uniform
    mesh_grading: float = 1.0
    verify_state_tol: float = 1e-3     # m / rad: per-interval re-integration defect (20x for rad/s)
    # m / rad: re-integration over windows of verify_window s, each from the solution's state at
    # its start (multiple shooting; 20x for rad/s).  Until 0.2 it bounded the whole-phase open-loop
    # re-integration, which is now reported for information only (it grows with the instability).
    verify_open_loop_tol: float = 0.01
    verify_window: float = 0.05        # s: length of those windows (whole intervals, at least one)
    verify_power_tol: float = 0.5      # W: energy-balance residual
    verify_cost_gap_tol: float = 0.02  # reported cost vs the solver's quadrature of it, relative


DESIGN_VARIABLES = ("gear_ratio", "springs")


@dataclass(frozen=True)
class Design:
    """What of the robot's design is optimised with the motion (collocation only).

    ``gear_ratio``: each actuator type's gear ratio G (both legs of a type share it) is a
    decision variable within its drive's ``gear_ratio_min`` … ``gear_ratio_max`` (unset:
    G/4 … 4 G), started at its configured value; it enters the reflected inertia G² J_m,
    the Joule coefficient R/(k_t G)² and the drive's voltage and current limits.
    ``springs``: each type of ``spring_types`` gets a parallel spring τ_spring = −k (θ − θ_0)
    at its joints, k in [0, ``spring_stiffness_max``] and θ_0 within the joint's limits both
    decision variables (one pair per type, the same for both legs), started at the type's
    ``spring_stiffness`` and ``spring_rest_angle``.  The solution reports the optimised
    values and the saving against the configured (fixed) design; its config has them
    written in (``robot.<type>.gear_ratio``, ``spring_stiffness``, ``spring_rest_angle``)."""

    optimize: list[Literal[DESIGN_VARIABLES]] = field(default_factory=list)  # design variables; empty: none
    spring_types: list[str] = field(default_factory=lambda: ["knee"])   # actuator types given a spring (springs)
    spring_stiffness_max: float = 1000.0   # N m/rad, the stiffness's upper bound (springs)


@dataclass(frozen=True)
class Config:
    preset: Literal["default", "paper"] = "default"   # the base the other keys override ("paper": the paper's)
    robot: Robot = Robot()
    gait: Gait = Gait()
    cost: Cost = Cost()
    constraints: Constraints = Constraints()
    solver: Solver = Solver()
    design: Design = Design()             # what of the design is optimised with the gait (default: nothing)

    def __post_init__(self):
        # a Config built directly (Config(robot=...)) is checked like one read from TOML
        validate(self)


# --------------------------------------------------------------------------- presets

def preset(name: str) -> Config:
    """``default``: the physically feasible problem.  ``paper``: the paper's
    formulation exactly (net work with regeneration, no contact, clearance or
    limit constraints); only the small τ² regularisation keeps it bounded."""
    if name == "default":
        return Config()
    if name == "paper":
        ideal = Robot()
        ideal = replace(ideal, hip=replace(ideal.hip, drive=None), knee=replace(ideal.knee, drive=None))
        return Config(
            preset="paper",
            robot=ideal,        # ideal actuators: no rotor inertia, no torque-rate limit
            cost=Cost(name="net-work", regeneration=True),
            constraints=Constraints(unilateral=False, friction=False, clearance=False,
                                    joint_limits=False, torque_limits=False, speed_limits=False,
                                    torque_continuity=False, takeoff_ramp=False, pitch_limits=False,
                                    soft_landing=False, drive_limits=False),
        )
    raise ConfigError("preset", f"unknown preset {show(name)}; allowed: {', '.join(PRESETS)}")


# --------------------------------------------------------------------------- loading

def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _coerce(path: str, value: Any, tp: Any) -> Any:
    origin = typing.get_origin(tp)
    if origin is Literal:
        allowed = typing.get_args(tp)
        if value not in allowed:
            raise ConfigError(path, f"got {show(value)}; allowed: {', '.join(map(str, allowed))}")
        return value
    if origin in (typing.Union, getattr(__import__('types'), 'UnionType', None)):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _coerce(path, value, args[0])
    if origin is dict:
        key_tp, val_tp = typing.get_args(tp)
        if not isinstance(value, dict):
            raise ConfigError(path, f"got {show(value)}; expected a table")
        if is_dataclass(val_tp):
            return {str(k): _build_new(val_tp, v, f"{path}.{k}") for k, v in value.items()}
        return {str(k): _coerce(f"{path}.{k}", v, val_tp) for k, v in value.items()}
    if origin is list:
        (item_tp,) = typing.get_args(tp)
        if isinstance(value, str):
            value = [v.strip() for v in value.split(",")]
        if not isinstance(value, (list, tuple)):
            raise ConfigError(path, f"got {show(value)}; expected a list")
        return [_coerce(f"{path}[{i}]", v, item_tp) for i, v in enumerate(value)]
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(path, f"got {show(value)}; expected true or false")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(path, f"got {show(value)}; expected an integer")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(path, f"got {show(value)}; expected a number")
        if not math.isfinite(value):
            raise ConfigError(path, f"got {show(value)}; expected a finite number")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(path, f"got {show(value)}; expected a string")
        return value
    raise TypeError(tp)  # pragma: no cover - programming error


@functools.cache
def _hints(cls: type) -> dict:
    """The resolved field types of a config dataclass, once per class: with string annotations
    (``from __future__ import annotations``) ``typing.get_type_hints`` compiles every one of
    them again at each call, and a Config is validated at every ``replace`` (12 000 calls and
    about 4 s of ``make test``)."""
    return typing.get_type_hints(cls)


def _table_of_tables(tp: Any) -> bool:
    return typing.get_origin(tp) is dict and is_dataclass(typing.get_args(tp)[1])


def _build(cls: Any, data: dict, prefix: str, base: Any) -> Any:
    hints = _hints(cls)
    names = [f.name for f in fields(cls)]
    for key in data:
        if key not in names:
            where = f"{prefix}.{key}" if prefix else key
            raise ConfigError(where, f"unknown key; allowed here: {', '.join(names)}")
    kwargs = {}
    for f in fields(cls):
        if f.name not in data:
            continue
        where = f"{prefix}.{f.name}" if prefix else f.name
        sub_base = getattr(base, f.name)
        if is_dataclass(hints[f.name]):
            if not isinstance(data[f.name], dict):
                raise ConfigError(where, f"expected a table [{where}], got {show(data[f.name])}")
            kwargs[f.name] = _build(hints[f.name], data[f.name], where, sub_base)
        elif _table_of_tables(hints[f.name]) and isinstance(data[f.name], dict) and sub_base:
            # a table of tables (robot.drives): a name the base has keeps what is not given
            cls_ = typing.get_args(hints[f.name])[1]
            merged = dict(sub_base)
            for k, v in data[f.name].items():
                sub = f"{where}.{k}"
                if str(k) in sub_base and isinstance(v, dict):
                    merged[str(k)] = _build(cls_, v, sub, sub_base[str(k)])
                else:
                    merged[str(k)] = _build_new(cls_, v, sub)
            kwargs[f.name] = merged
        else:
            kwargs[f.name] = _coerce(where, data[f.name], hints[f.name])
    return replace(base, **kwargs)


def _build_new(cls: Any, data: Any, path: str) -> Any:
    """A new ``cls`` from a table that must give every field without a default."""
    if not isinstance(data, dict):
        raise ConfigError(path, f"expected a table [{path}], got {show(data)}")
    hints = _hints(cls)
    names = [f.name for f in fields(cls)]
    for key in data:
        if key not in names:
            raise ConfigError(f"{path}.{key}", f"unknown key; allowed here: {', '.join(names)}")
    for f in fields(cls):
        if f.name not in data and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{path}.{f.name}", "missing (required)")
    return cls(**{k: _coerce(f"{path}.{k}", v, hints[k]) for k, v in data.items()})


def with_settings(cfg: Config, settings: dict) -> Config:
    """``cfg`` with ``settings`` (a nested table as in the TOML file) laid over it, validated."""
    if not isinstance(settings, dict):
        raise ConfigError("settings", "expected a table of settings, e.g. {'robot': {'knee': {'torque_limit': 200}}}")

    def merge(a: dict, b: dict) -> dict:
        out = dict(a)
        for k, v in b.items():
            out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
        return out
    return from_dict(merge(to_dict(cfg), settings))


def from_dict(data: dict) -> Config:
    """Build a validated Config from a plain dict (a parsed TOML file).  The
    ``preset`` key picks the base that the other keys override."""
    if not isinstance(data, dict):
        raise ConfigError("config", "expected a table of settings")
    name = data.get("preset", "default")
    if name not in PRESETS:
        raise ConfigError("preset", f"unknown preset {show(name)}; allowed: {', '.join(PRESETS)}")
    return _build(Config, data, "", preset(name))     # Config.__post_init__ validates it


MAX_CONFIG_BYTES = 1_000_000  # a gaitopt configuration is a few kB


def read_toml(path: str | Path) -> dict:
    """The parsed TOML file, or a ConfigError naming what is wrong with it.

    ``-`` reads standard input; pipes and process substitutions
    (``gaitopt solve <(gaitopt config)``) are read like files.  TOML is UTF-8
    whatever the locale."""
    import os
    import stat
    import sys

    name = "standard input" if str(path) == "-" else repr(str(path))
    try:
        if str(path) == "-":
            data = sys.stdin.buffer.read(MAX_CONFIG_BYTES + 1)
        else:
            p = Path(path)
            st = os.stat(p)
            if stat.S_ISDIR(st.st_mode):
                raise ConfigError("config", f"{name} is a directory, not a TOML file")
            if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode):
                raise ConfigError("config", f"{name} is a device, not a TOML file")
            with open(p, "rb") as fh:
                data = fh.read(MAX_CONFIG_BYTES + 1)
    except FileNotFoundError:
        raise ConfigError("config", f"file {name} not found") from None
    except PermissionError:
        raise ConfigError("config", f"file {name} cannot be read (permission denied)") from None
    except OSError as exc:
        raise ConfigError("config", f"file {name} cannot be read ({exc.strerror or exc})") from None
    if len(data) > MAX_CONFIG_BYTES:
        raise ConfigError("config", f"{name} is larger than {MAX_CONFIG_BYTES // 1000} kB: not a gaitopt "
                          "configuration")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError("config", f"{name} is not UTF-8 text (byte {data[exc.start]:#04x} at offset "
                          f"{exc.start}); TOML files are UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("config", f"{name} is not valid TOML ({exc})") from None


def load(path: str | Path | None) -> Config:
    """Read a TOML file (None: the defaults)."""
    if path is None:
        return Config()                                   # validated in __post_init__
    return from_dict(read_toml(path))


def resolved(cfg: Config) -> Config:
    """``cfg`` with every unset derived value filled in (the intervals of the
    chosen method), as used for a solve and written into solution.json."""
    s = cfg.solver
    ns, nf = METHODS[s.name].default_intervals
    return replace(cfg, solver=replace(s, intervals_stance=s.intervals_stance or ns,
                                       intervals_flight=s.intervals_flight or nf))


def to_dict(cfg: Config) -> dict:
    return dataclasses.asdict(cfg)


# --------------------------------------------------------------------------- validation

# What is physically or computationally absurd (the limit is named in the message).  Everything
# inside these ranges is accepted; the solver says honestly when a problem cannot be solved.
LIMITS = {
    "length": (1e-3, 10.0, "m"),
    "mass": (1e-3, 1e4, "kg"),
    "inertia": (0.0, 1e4, "kg m^2"),
    "torque_limit": (0.0, 1e5, "N m"),
    "speed_limit": (0.0, 1e3, "rad/s"),
    "resistance": (0.0, 1e3, "ohm"),
    "torque_constant": (0.0, 1e2, "N m/A"),
    "gear_ratio": (0.0, 1e4, ""),
    "hip_width": (0.0, 10.0, "m"),         # 0 allowed
    "gravity": (0.0, 100.0, "m/s^2"),
    "step_length": (0.0, 20.0, "m"),
    "step_period": (0.02, 10.0, "s"),
    "step_period_min": (0.02, 10.0, "s"),
    "step_period_max": (0.02, 10.0, "s"),
    "mu": (0.0, 10.0, ""),
    "regularization": (0.0, 1e3, "W/(N m)^2"),  # 0 allowed
    "max_time": (0.0, 7 * 24 * 3600.0, "s"),
    "tol": (0.0, 1.0, ""),
    "torque_rate_limit": (0.0, 1e7, "N m/s"),
    "inductance": (0.0, 10.0, "H"),             # 0 allowed (unknown)
    "rotor_inertia": (0.0, 1.0, "kg m^2"),      # 0 allowed
    "coulomb_friction": (0.0, 1e4, "N m"),      # 0 allowed
    "viscous_friction": (0.0, 1e4, "N m s/rad"),  # 0 allowed
    "voltage": (0.0, 1e4, "V"),
    "peak_current": (0.0, 1e4, "A"),
    "continuous_current": (0.0, 1e4, "A"),
    "gear_ratio_min": (0.0, 1e4, ""),
    "gear_ratio_max": (0.0, 1e4, ""),
    "max_torque_rate": (0.0, 1e7, "N m/s"),
    "max_normal_force_rate": (0.0, 1e5, "m g/s"),
    "spring_stiffness": (0.0, 1e6, "N m/rad"),     # 0 allowed (no spring)
    "spring_stiffness_max": (0.0, 1e6, "N m/rad"),
}
MAX_INTERVALS = 1000        # per phase: 60 are the default, 240 are already slow
MAX_ITER = 100_000
JOINT_RANGE = 2 * math.pi   # rad, |lower| and |upper|


def _positive(path: str, value: float) -> None:
    if not value > 0:
        raise ConfigError(path, f"got {show(value)}; must be > 0")


def _bounded(path: str, value: float) -> None:
    """``lo < value <= hi`` with (lo, hi) the LIMITS of the field's last name."""
    lo, hi, unit = LIMITS[path.rsplit(".", 1)[-1]]
    unit = f" {unit}" if unit else ""
    if not value > lo:
        raise ConfigError(path, f"got {show(value)}; must be > {lo:g}{unit}")
    if value > hi:
        raise ConfigError(path, f"got {show(value)}; at most {hi:g}{unit} is accepted "
                          "(larger values are not physical or would run for hours)")


def _check_types(obj: Any, prefix: str) -> None:
    """Every field of a dataclass tree has its declared type (a Config built in Python, not from TOML)."""
    hints = _hints(type(obj))
    for f in fields(obj):
        where = f"{prefix}.{f.name}" if prefix else f.name
        value = getattr(obj, f.name)
        tp = hints[f.name]
        if is_dataclass(tp):
            if not isinstance(value, tp):
                raise ConfigError(where, f"expected a {_type_name(tp)} table, got {show(value)}")
            _check_types(value, where)
        elif typing.get_origin(tp) is dict and is_dataclass(typing.get_args(tp)[1]):
            if not isinstance(value, dict):
                raise ConfigError(where, f"got {show(value)}; expected a table")
            for k, v in value.items():
                if not isinstance(v, typing.get_args(tp)[1]):
                    raise ConfigError(f"{where}.{k}", f"expected a table, got {show(v)}")
                _check_types(v, f"{where}.{k}")
        else:
            _coerce(where, value, tp)


def drive_ratio_bounds(d: Drive) -> tuple[float, float]:
    """The gear ratio's bounds when it is a design variable: the drive's, else G/4 and 4 G."""
    return (d.gear_ratio / 4 if d.gear_ratio_min is None else d.gear_ratio_min,
            d.gear_ratio * 4 if d.gear_ratio_max is None else d.gear_ratio_max)


def validate_drive(d: Drive, where: str) -> None:
    """One drive's figures: positive constants, efficiencies in range, ratings consistent."""
    for key in ("torque_constant", "resistance", "gear_ratio"):
        _bounded(f"{where}.{key}", getattr(d, key))
    for key in ("inductance", "rotor_inertia", "mass", "coulomb_friction", "viscous_friction"):
        v = getattr(d, key)
        lo, hi, unit = (0.0, 1e4, "kg") if key == "mass" else LIMITS[key]
        if not lo <= v <= hi:
            raise ConfigError(f"{where}.{key}", f"got {show(v)}; must be between {lo:g} and {hi:g} {unit}".rstrip())
    for key in ("voltage", "peak_current", "continuous_current", "torque_rate_limit", "gear_ratio_min",
                "gear_ratio_max"):
        if getattr(d, key) is not None:
            _bounded(f"{where}.{key}", getattr(d, key))
    if not 0.0 < d.gear_efficiency <= 1.0:
        raise ConfigError(f"{where}.gear_efficiency", f"got {show(d.gear_efficiency)}; must be in (0, 1]")
    if not 0.0 <= d.regeneration_efficiency <= 1.0:
        raise ConfigError(f"{where}.regeneration_efficiency", f"got {show(d.regeneration_efficiency)}; must be "
                          "in [0, 1] (0: no regeneration)")
    if d.peak_current is not None and d.continuous_current is not None and d.continuous_current > d.peak_current:
        raise ConfigError(f"{where}.continuous_current", f"{d.continuous_current:g} A exceeds peak_current "
                          f"{d.peak_current:g} A")
    lo, hi = drive_ratio_bounds(d)
    if not lo <= d.gear_ratio <= hi:
        bound = "gear_ratio_min" if d.gear_ratio < lo else "gear_ratio_max"
        raise ConfigError(f"{where}.{bound}", f"the bounds [{lo:g}, {hi:g}] exclude the fixed ratio "
                          f"gear_ratio = {d.gear_ratio:g}")


def validate_actuator(a: Actuator, where: str, drives: dict | None = None) -> None:
    """One actuator type's limits and motor constants (a TOML table, or a URDF joint's ``<limit>``
    filled in): the bounds of :data:`LIMITS`; ``drives``: the robot's ``[robot.drives]``."""
    drives = {"hip": BUILTIN_DRIVE, "knee": BUILTIN_DRIVE} if drives is None else drives
    for key in ("lower", "upper"):
        v = getattr(a, key)
        if v is not None and not abs(v) <= JOINT_RANGE:
            raise ConfigError(f"{where}.{key}", f"got {show(v)}; must lie within +-{JOINT_RANGE:.4f} rad (one turn)")
    if a.lower is not None and a.upper is not None and not a.lower < a.upper:
        raise ConfigError(f"{where}.lower", f"lower ({a.lower}) must be below upper ({a.upper})")
    for key in ("torque_limit", "speed_limit", "resistance", "torque_constant", "gear_ratio", "torque_rate_limit"):
        if getattr(a, key) is not None:
            _bounded(f"{where}.{key}", getattr(a, key))
    if a.drive is not None and a.drive not in drives:
        raise ConfigError(f"{where}.drive", f"unknown drive {show(a.drive)}; defined in "
                          f"[robot.drives]: {', '.join(drives) or 'none'}")
    base = drives[a.drive] if a.drive is not None else Drive()
    over = {k: getattr(a, k) for k in DRIVE_OVERRIDES if getattr(a, k) is not None}
    d = replace(base, **over) if over else base
    lo, hi = drive_ratio_bounds(d)
    if not lo <= d.gear_ratio <= hi:
        raise ConfigError(f"{where}.gear_ratio", f"{d.gear_ratio:g} lies outside its drive's bounds "
                          f"[{lo:g}, {hi:g}] (gear_ratio_min, gear_ratio_max)")
    if not 0.0 <= a.spring_stiffness <= LIMITS["spring_stiffness"][1]:
        raise ConfigError(f"{where}.spring_stiffness", f"got {show(a.spring_stiffness)}; must be between "
                          f"0 and {LIMITS['spring_stiffness'][1]:g} N m/rad (0: no spring)")
    if not abs(a.spring_rest_angle) <= JOINT_RANGE:
        raise ConfigError(f"{where}.spring_rest_angle", f"got {show(a.spring_rest_angle)}; must lie "
                          f"within +-{JOINT_RANGE:.4f} rad (one turn)")


# The names a config gives (drives, actuator types, joints, links) and a URDF's link and joint
# names: written into the MJCF, the report's HTML, CSV headers, TOML and file names, so bounded to
# characters that need no escaping anywhere (problem/urdf_model.py checks the URDF's by the same rule)
MAX_NAME = 100
NAME_PATTERN = re.compile(r"[A-Za-z0-9_.\-/]+")
NAME_RULE = f"at most {MAX_NAME} characters of A-Z a-z 0-9 _ . - /"


def check_name(where: str, name: Any) -> None:
    """ConfigError naming ``where`` unless ``name`` follows :data:`NAME_RULE`."""
    if not (isinstance(name, str) and len(name) <= MAX_NAME and NAME_PATTERN.fullmatch(name)):
        raise ConfigError(where, f"name {show(name)}: a name has {NAME_RULE}")


def _check_names(r: "Robot", d: "Design") -> None:
    """Every name the config gives follows :data:`NAME_RULE` (refused here, before it is written)."""
    for name in r.drives:
        check_name("robot.drives", name)
    for name in r.actuators:
        check_name("robot.actuators", name)
    for name, a in [("hip", r.hip), ("knee", r.knee), *r.actuators.items()]:
        if a.drive is not None:
            check_name(f"robot.{'actuators.' if name in r.actuators else ''}{name}.drive", a.drive)
    for joint, kind in r.joint_types.items():
        check_name("robot.joint_types", joint)
        check_name(f"robot.joint_types.{joint}", kind)
    for joint in r.lock:
        check_name("robot.lock", joint)
    for a, b in r.mirror.items():
        check_name("robot.mirror", a)
        check_name(f"robot.mirror.{a}", b)
    for i, foot in enumerate(r.feet or ()):
        check_name(f"robot.feet[{i}]", foot)
    for i, t in enumerate(d.spring_types):
        check_name(f"design.spring_types[{i}]", t)


SOLE_LENGTH = (1e-3, 2.0)   # m: a sole's heel-to-toe distance, least and largest


def _check_sole(r: "Robot") -> None:
    """robot.sole: heel and toe both given, 2 finite numbers each, the heel behind the toe, the
    foot frame's origin between them along x, a planar robot."""
    s = r.sole
    if not s.flat:
        return
    for key in ("heel", "toe"):
        v = getattr(s, key)
        if v is None:
            other = "toe" if key == "heel" else "heel"
            raise ConfigError(f"robot.sole.{key}", f"missing: a sole needs both heel and toe (robot.sole.{other} "
                              "is given); give [x, z] in the foot link's frame, or neither for point feet")
        if len(v) != 2:
            raise ConfigError(f"robot.sole.{key}", f"got {show(v)}; expected [x, z] (m) in the foot link's frame")
    (hx, hz), (tx, tz) = s.heel, s.toe
    length = math.hypot(tx - hx, tz - hz)
    if not hx < tx:
        raise ConfigError("robot.sole.toe", f"toe {show(s.toe)} is not ahead of heel {show(s.heel)} along x "
                          "(the foot link's forward axis): give heel x < toe x")
    if not length >= SOLE_LENGTH[0] or length > SOLE_LENGTH[1]:
        raise ConfigError("robot.sole.toe", f"the sole from heel {show(s.heel)} to toe {show(s.toe)} is "
                          f"{length:g} m long; need {SOLE_LENGTH[0]:g} to {SOLE_LENGTH[1]:g} m")
    if not hx <= 0.0 <= tx:
        raise ConfigError("robot.sole.heel" if hx > 0 else "robot.sole.toe",
                          f"the sole (heel x {hx:g}, toe x {tx:g}) does not contain the foot frame's origin along "
                          "x: need heel x <= 0 <= toe x (points in the foot link's frame)")
    for key, z in (("heel", hz), ("toe", tz)):
        if not abs(z) <= SOLE_LENGTH[1]:
            raise ConfigError(f"robot.sole.{key}", f"z {z:g} m is more than {SOLE_LENGTH[1]:g} m from the foot "
                              "frame")
    if r.base == "floating" and r.lateral == "guided":
        raise ConfigError("robot.sole", "flat feet with robot.lateral = \"guided\" are not modelled: leave "
                          "robot.lateral out (the free 3-D base) or robot.sole out")
    if r.base == "floating":
        if s.width is None:
            raise ConfigError("robot.sole.width", "missing: a flat foot in 3-D (robot.base = \"floating\") needs "
                              "its sole's width across y (m), e.g. width = 0.1")
        if not (isinstance(s.width, (int, float)) and SOLE_LENGTH[0] <= s.width <= SOLE_LENGTH[1]):
            raise ConfigError("robot.sole.width", f"got {show(s.width)}; need {SOLE_LENGTH[0]:g} to "
                              f"{SOLE_LENGTH[1]:g} m")
        if hz != tz:
            raise ConfigError("robot.sole.toe", f"a flat foot in 3-D has a level sole: heel z {hz:g} and toe z "
                              f"{tz:g} differ; give them the same z")
        if not (isinstance(s.yaw_friction, (int, float)) and 0.0 <= s.yaw_friction <= SOLE_LENGTH[1]):
            raise ConfigError("robot.sole.yaw_friction", f"got {show(s.yaw_friction)}; need 0 to "
                              f"{SOLE_LENGTH[1]:g} m (|m_z| <= yaw_friction F_z)")
    elif r.base != "planar":
        raise ConfigError("robot.sole", f"flat feet need robot.base = \"planar\" or \"floating\", not {r.base!r}")


def _check_urdf_keys(r: "Robot") -> None:
    """robot.feet: two different links; robot.lock: finite angles within one turn.  (Names are
    checked against the URDF's own, which problem/urdf_model.py bounds, when it is read.)"""
    if r.feet is not None:
        if len(r.feet) != 2:
            raise ConfigError("robot.feet", f"need two foot links [LEFT, RIGHT], got {len(r.feet)}")
        if r.feet[0] == r.feet[1]:
            raise ConfigError("robot.feet", f"names {r.feet[0]!r} twice; give two different links LEFT, RIGHT")
    for jn, v in r.lock.items():
        if not abs(v) <= JOINT_RANGE:
            raise ConfigError(f"robot.lock.{show(jn)}", f"got {show(v)}; a lock must lie within "
                              f"+-{JOINT_RANGE:.4f} (rad, or m for a prismatic joint)")


def validate(cfg: Config) -> None:
    """Types, physical sanity and computational bounds; raises ConfigError on the first problem."""
    if not isinstance(cfg, Config):
        raise ConfigError("config", f"expected a gaitopt Config, got {show(cfg)}")
    _check_types(cfg, "")
    r = cfg.robot
    _check_names(r, cfg.design)
    for name in ("torso", "thigh", "shin"):
        link: Link = getattr(r, name)
        _bounded(f"robot.{name}.length", link.length)
        _bounded(f"robot.{name}.mass", link.mass)
        if link.inertia is not None:
            _bounded(f"robot.{name}.inertia", link.inertia)
        if link.com is not None and not (0.0 <= link.com <= link.length):
            raise ConfigError(f"robot.{name}.com", f"got {link.com!r}; must lie on the link, "
                              f"between 0 and its length {link.length}")
    for name, d in r.drives.items():
        validate_drive(d, f"robot.drives.{name}")
    for name, a in [("hip", r.hip), ("knee", r.knee)] + [(f"actuators.{k}", v) for k, v in r.actuators.items()]:
        builtin = name in ("hip", "knee")
        for key in ("lower", "upper", "torque_limit", "speed_limit"):
            if getattr(a, key) is None and builtin:
                raise ConfigError(f"robot.{name}.{key}", "missing (required for the built-in robot's joints)")
        validate_actuator(a, f"robot.{name}", r.drives)
    _check_urdf_keys(r)
    _check_sole(r)
    if r.sole.flat and cfg.solver.name != "collocation":
        raise ConfigError("robot.sole", "flat feet are transcribed by the collocation method, not "
                          f"{cfg.solver.name!r}: use solver.name = \"collocation\" or leave robot.sole out")
    if not r.urdf and r.knee.lower < 0 and cfg.constraints.joint_limits:
        raise ConfigError("robot.knee.lower", f"got {r.knee.lower}; must be >= 0 (a knee cannot hyperextend)")
    if not 0 <= r.hip_width <= LIMITS["hip_width"][1]:
        raise ConfigError("robot.hip_width", f"got {r.hip_width}; must be between 0 and "
                          f"{LIMITS['hip_width'][1]:g} m")
    _bounded("robot.gravity", r.gravity)
    g = cfg.gait
    if g.step_width is not None and r.base != "floating":
        raise ConfigError("gait.step_width", "is a 3-D setting: give robot.base = \"floating\" (--base floating) "
                          "or leave it out")
    if r.lateral == "guided" and r.base != "floating":
        raise ConfigError("robot.lateral", "\"guided\" holds the 3-D floating base in its sagittal plane: give "
                          "robot.base = \"floating\" (--base floating) or leave robot.lateral out")
    if r.lateral == "guided" and g.step_width is not None:
        raise ConfigError("gait.step_width", "with robot.lateral = \"guided\" the feet keep their lateral "
                          "positions: leave gait.step_width out")
    if g.step_width is not None and not 0.0 <= g.step_width <= g.step_width_max:
        raise ConfigError("gait.step_width", f"got {show(g.step_width)}; need 0 <= step_width <= "
                          f"gait.step_width_max ({g.step_width_max:g} m)")
    if not 0.0 < g.step_width_max <= 2.0:
        raise ConfigError("gait.step_width_max", f"got {show(g.step_width_max)}; need 0 < step_width_max <= 2 m")
    _bounded("gait.step_period", g.step_period)
    _bounded("gait.step_length", g.step_length)
    _bounded("gait.step_period_min", g.step_period_min)
    _bounded("gait.step_period_max", g.step_period_max)
    if not g.step_period_min < g.step_period_max:
        raise ConfigError("gait.step_period_min", f"step_period_min ({g.step_period_min}) must be below "
                          f"step_period_max ({g.step_period_max})")
    if g.stride == "optimal" and cfg.solver.name != "collocation":
        raise ConfigError("gait.stride", f"\"optimal\" makes T a decision variable of the collocation method, not of "
                          f"{cfg.solver.name!r}: use gait.stride = \"fixed\" or solver.name = \"collocation\"")
    if not 0.0 < g.alpha_min < 1.0:
        raise ConfigError("gait.alpha_min", f"got {g.alpha_min}; need 0 < alpha_min < 1")
    if not 0.0 < g.alpha_max < 1.0:
        raise ConfigError("gait.alpha_max", f"got {g.alpha_max}; need 0 < alpha_max < 1 (1 would leave "
                          "no flight phase)")
    if g.alpha_min > g.alpha_max:
        raise ConfigError("gait.alpha_min", f"alpha_min ({g.alpha_min}) must not exceed alpha_max "
                          f"({g.alpha_max})")
    if g.double_support and g.phases:
        raise ConfigError("gait.double_support", "set either gait.double_support or gait.phases (a phase "
                          "sequence of your own, with its double support written as a phase)")
    if g.double_support and g.kind != "walk":
        raise ConfigError("gait.double_support", f"applies to walks only (gait.kind = \"{g.kind}\"); "
                          "set gait.kind = \"walk\" or remove it")
    reach = 2 * r.leg_length * 0.95
    if not r.urdf and g.kind == "run" and g.alpha_min * g.step_length > reach:
        raise ConfigError("gait.step_length", f"{g.step_length} m cannot be reached: in the shortest "
                          f"stance the hip travels about alpha_min*S = {g.alpha_min * g.step_length:.2f} m "
                          f"but the leg spans at most {reach:.2f} m; use step_length < "
                          f"{reach / g.alpha_min:.2f} or a smaller gait.alpha_min")
    c = cfg.constraints
    _bounded("constraints.mu", c.mu)
    if not 0 <= c.swing_height < (r.leg_length if not r.urdf else math.inf):
        raise ConfigError("constraints.swing_height", f"got {c.swing_height}; must be >= 0 and below "
                          f"the leg length {r.leg_length}")
    if c.max_torque_rate is not None:
        _bounded("constraints.max_torque_rate", c.max_torque_rate)
    _bounded("constraints.max_normal_force_rate", c.max_normal_force_rate)
    for key in ("pitch_min", "pitch_max"):
        if abs(getattr(c, key)) >= math.pi / 2:
            raise ConfigError(f"constraints.{key}", f"got {getattr(c, key)!r}; must lie strictly within "
                              "+-pi/2 rad (the base's own pitch range)")
    if not c.pitch_min < c.pitch_max:
        raise ConfigError("constraints.pitch_min", f"pitch_min ({c.pitch_min}) must be below pitch_max "
                          f"({c.pitch_max})")
    for key in ("touchdown_forward_speed", "touchdown_down_speed"):
        v = getattr(c, key)
        if not 0 <= v <= 100.0:
            raise ConfigError(f"constraints.{key}", f"got {v!r}; must be between 0 and 100 m/s")
    if not 0 <= cfg.cost.regularization <= LIMITS["regularization"][1]:
        raise ConfigError("cost.regularization", f"got {cfg.cost.regularization}; must be between 0 and "
                          f"{LIMITS['regularization'][1]:g} W/(N m)^2")
    s = cfg.solver
    for key in ("intervals_stance", "intervals_flight"):
        n = getattr(s, key)
        if n is not None and n < 4:
            raise ConfigError(f"solver.{key}", f"got {n}; need at least 4 intervals per phase")
        if n is not None and n > MAX_INTERVALS:
            raise ConfigError(f"solver.{key}", f"got {n}; at most {MAX_INTERVALS} intervals per phase are "
                              "accepted (the default is 60 + 12)")
    if s.starts is not None:
        _check_starts(cfg)
    if not 1 <= s.max_iter <= MAX_ITER:
        raise ConfigError("solver.max_iter", f"got {s.max_iter}; must be between 1 and {MAX_ITER}")
    if s.max_time is not None:
        _bounded("solver.max_time", s.max_time)
    _bounded("solver.tol", s.tol)
    if not 0.05 <= s.mesh_grading <= 1.0:
        raise ConfigError("solver.mesh_grading", f"got {s.mesh_grading!r}; must be between 0.05 and 1 (1: a "
                          "uniform mesh)")
    if s.mesh_grading != 1.0 and s.name != "collocation":
        raise ConfigError("solver.mesh_grading", f"grades the collocation mesh, not {s.name!r}'s: remove it or "
                          "use solver.name = \"collocation\"")
    for key in ("verify_state_tol", "verify_open_loop_tol", "verify_power_tol", "verify_window",
                "verify_cost_gap_tol"):
        _positive(f"solver.{key}", getattr(s, key))
    _check_design(cfg)


def _check_design(cfg: Config) -> None:
    """``[design]``: known names once each, the collocation method, spring types of the robot."""
    d = cfg.design
    if len(set(d.optimize)) != len(d.optimize):
        raise ConfigError("design.optimize", f"names a design variable twice ({', '.join(d.optimize)}); each once")
    if d.optimize and cfg.solver.name != "collocation":
        raise ConfigError("design.optimize", f"applies to the collocation method, not {cfg.solver.name!r}: "
                          "remove it or use solver.name = \"collocation\"")
    _bounded("design.spring_stiffness_max", d.spring_stiffness_max)
    if len(set(d.spring_types)) != len(d.spring_types):
        raise ConfigError("design.spring_types", f"names a type twice ({', '.join(d.spring_types)}); each once")
    r = cfg.robot
    if "springs" in d.optimize:
        if not d.spring_types:
            raise ConfigError("design.spring_types", "is empty, and design.optimize has springs: name the "
                              "actuator types that get a spring, e.g. [\"knee\"]")
        # a URDF robot's types are known once its joints are read (transcription/design.py checks them)
        table = r.actuators if r.urdf else {"hip": r.hip, "knee": r.knee}
        for i, t in enumerate(d.spring_types):
            if not r.urdf and t not in table:
                raise ConfigError(f"design.spring_types[{i}]", f"unknown actuator type {show(t)}; the built-in "
                                  f"robot's: {', '.join(table)}")
            a = table.get(t)
            if a is not None and a.spring_stiffness > d.spring_stiffness_max:
                raise ConfigError("design.spring_stiffness_max", f"{d.spring_stiffness_max:g} N m/rad is below "
                                  f"robot {t}'s spring_stiffness {a.spring_stiffness:g}, where the design starts")


def _check_starts(cfg: Config) -> None:
    s, allowed = cfg.solver, ("guess",) + tuple(c for c in COST_NAMES if c != cfg.cost.name)
    if s.name != "collocation":
        raise ConfigError("solver.starts", f"applies to the collocation method, not {s.name!r}: remove it")
    if not s.starts:
        raise ConfigError("solver.starts", "is empty; name at least one start: " + ", ".join(allowed))
    for i, start in enumerate(s.starts):
        if start == cfg.cost.name:
            raise ConfigError(f"solver.starts[{i}]", f"{start!r} is the cost minimised (its optimum is the "
                              f"answer); choose from: {', '.join(allowed)}")
        if start not in allowed:
            raise ConfigError(f"solver.starts[{i}]", f"unknown start {show(start)}; choose from: "
                              f"{', '.join(allowed)}")
    if len(set(s.starts)) != len(s.starts):
        raise ConfigError("solver.starts", f"names a start twice ({', '.join(s.starts)}); each once")


def warnings(cfg: Config) -> list[str]:
    """Settings that are valid but mean nothing here (printed as warnings, never fatal)."""
    out = []
    if cfg.cost.regeneration and cfg.cost.name in ("positive-work", "torque-squared", "battery"):
        out.append(f"cost.regeneration = true has no effect on cost {cfg.cost.name!r} (it applies to "
                   "'electrical'; 'net-work' always regenerates, 'positive-work' never does, 'battery' "
                   "as robot.drives.<name>.regeneration_efficiency says)")
    c = cfg.constraints
    if c.takeoff_ramp and not c.unilateral:
        out.append("constraints.takeoff_ramp = true has no effect with constraints.unilateral = false (the "
                   "normal force need not reach zero at lift-off)")
    return out
