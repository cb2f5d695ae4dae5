"""The periodic running-gait problem (paper Sections II–III), independent of
how it is transcribed.

One step is an ordered list of phases with explicit transitions::

    stance (left foot pinned, αT)  →  lift-off  →  flight ((1−α)T)
        →  impact of the right foot at (S, 0) (eq. 50)  →  leg swap K (eq. 13)
        and shift by −S (eqs. 10–12)  →  start of the next step

The problem owns the dynamics, the phases, the transition maps, the limits,
the constraints to enforce and the cost; transcriptions (collocation, the
paper's adjoint method) only read it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from ..config import FRICTION_SPEED, Config, resolved
from ..errors import ConfigError
from ..costs import EnergyCost, all_costs, drive_losses
from ..models.dynamics import PlanarDynamics, planar_dynamics
from ..models.floating import floating_dynamics
from ..models.guided import guided_dynamics
from .mirror_check import check_mirror_symmetry
from .robot import RobotDescriptor, describe
from .schedule import Phase, schedule_of

__all__ = ["GaitProblem", "Phase"]


def swing_profile(s, height, from_rest: bool = False):
    """The least swing-foot height at swing fraction s ∈ [0, 1]: ``h·4s(1−s)`` (top h at mid-swing)
    for a foot released at touchdown with an upward speed; ``h·(27/4)s²(1−s)`` (top h at s = 2/3,
    zero slope at lift-off) for one lifted off a double support at rest, which cannot rise with
    a speed at once.  Floats, arrays or casadi expressions."""
    if from_rest:
        return height * 6.75 * s * s * (1 - s)
    return height * 4 * s * (1 - s)


def swing_from_rest(problem) -> bool:
    """Whether the swing-height profile starts with zero slope (:func:`swing_profile`'s
    ``from_rest``): for a foot lifted off a double support at rest, and for a flat foot released
    at touchdown.  The profile holds from the release on, z(t) ≥ p(t) with z(0) = p(0) = 0, so a
    continuous motion meets it only if the foot leaves with ż(0⁺) ≥ p'(0) (at every normal row:
    a flat foot's heel and toe).  A flat foot lifting off flat at the other foot's touchdown
    leaves with the speed the impact gives it (Kelly's walker with flat feet: 0.128 m/s, below
    the slope 4h/T = 0.286 m/s of h·4s(1−s)); with that profile the continuous problem has no
    solution (adding the row ż(0⁺) ≥ 4h/T, IPOPT reports it infeasible), and the collocation met
    the profile at its first point after touchdown by a whip of the free foot's ankle inside the
    first interval, whose torque and power grew without bound as the mesh was refined."""
    return problem.schedule.swing_from_rest() or bool(getattr(problem.dyn, "soles", ()))


def release_speed_least(problem, height, period):
    """The least upward speed (m/s) of a foot released at touchdown at each of its contact's
    normal rows, for the swing-height profile it starts under to hold from the release on
    (:func:`swing_from_rest`): the slope 4h/T of h·4s(1−s) at s = 0, or 0 where the profile
    starts at rest.  ``height`` and ``period`` floats or casadi."""
    if swing_from_rest(problem):
        return 0 * height
    return 4 * height / period


def check_pivots(problem) -> None:
    """A phase's ``pivot`` needs flat feet (``[robot.sole]``) on the planar base: ConfigError
    naming the first phase that has one otherwise."""
    for ph in problem.phases:
        if not any(ph.pivots):
            continue
        where = f"gait.phases.{ph.name}.pivot"
        if not problem.robot.soles:
            raise ConfigError(where, "a foot pivots on its heel or toe only with flat feet: give "
                              "[robot.sole] heel and toe, or remove the pivot")
        if problem.base.name == "floating" or problem.config.robot.lateral == "guided":
            raise ConfigError(where, "foot rotation is planar: remove the pivot, or set robot.base = \"planar\"")


def check_touchdowns(problem) -> None:
    """A hop (no leg swap) and a touchdown within the step are planar: ConfigError naming
    ``gait.kind`` (or the phase that lands a foot) on a floating or guided base."""
    sched = problem.schedule
    if problem.base.name != "floating" and problem.config.robot.lateral != "guided":
        return
    if not sched.mirrors:
        raise ConfigError("gait.kind", "a hop is planar: set robot.base = \"planar\", or gait.kind = \"run\"")
    for i in sched.touchdown_transitions():
        where = f"gait.phases.{problem.phases[i + 1].name}.contacts" if problem.config.gait.phases else "gait.kind"
        raise ConfigError(where, "a touchdown within the step is planar: set robot.base = \"planar\", or land "
                          "feet only at the end of the step")


@dataclass
class GaitProblem:
    """The problem descriptor: ``robot`` (joints, contacts, base, mirror,
    actuators), ``schedule`` (phases and transitions), dynamics, limits, cost."""

    config: Config
    base_dir: Path | None = None
    urdf: str = field(init=False)
    dyn: PlanarDynamics = field(init=False)

    def __post_init__(self):
        self.config = resolved(self.config)
        self.robot: RobotDescriptor = describe(self.config.robot, self.base_dir)
        rb = self.robot
        self.urdf = rb.urdf
        self.joints = rb.joints
        self.base = rb.base
        self.base_link = rb.base_link
        self.contacts = rb.contacts
        self.stance_foot = rb.contacts[0]
        self.swing_foot = rb.swing_contact
        s = self.config.solver
        self.schedule = schedule_of(self.config.gait, (self.stance_foot, self.swing_foot),
                                    (s.intervals_stance, s.intervals_flight))
        self.phases = self.schedule.phases
        check_pivots(self)
        check_touchdowns(self)
        # the drives' reflected rotor inertia G² J_m on the joints' diagonal of M (config.Drive),
        # the actuators' parallel springs in h and the potential energy (config.Actuator)
        model = (floating_dynamics if rb.base.name == "floating"
                 else guided_dynamics if self.config.robot.lateral == "guided" else planar_dynamics)
        self.dyn = model(self.urdf, tuple(rb.joints), tuple(rb.contacts), rb.gravity,
                                   tuple(d.reflected_inertia for d in rb.drives),
                                   tuple((a.spring_stiffness, a.spring_rest_angle) for a in rb.actuators),
                                   **({"soles": rb.soles} if rb.soles else {}))
        check_mirror_symmetry(self.dyn, rb)

    def with_gait(self, step_length: float | None = None, step_period: float | None = None) -> "GaitProblem":
        """The same robot, schedule and limits at another step length and period
        (the dynamics are shared, not rebuilt)."""
        import copy
        import dataclasses

        g = self.config.gait
        gait = dataclasses.replace(g, step_length=g.step_length if step_length is None else float(step_length),
                                   step_period=g.step_period if step_period is None else float(step_period))
        other = copy.copy(self)
        other.config = dataclasses.replace(self.config, gait=gait)     # validated by Config
        return other

    def with_cost(self, name: str, intervals: tuple[int, int] | None = None) -> "GaitProblem":
        """The same robot, gait, limits and mesh with cost ``name`` minimised, from the
        cost's own default starts (the dynamics are shared, not rebuilt).  ``intervals``:
        (stance, flight) intervals per phase instead of the config's."""
        import copy
        import dataclasses

        c = self.config
        other = copy.copy(self)
        solver = dataclasses.replace(c.solver, starts=None)
        if intervals is not None:
            solver = dataclasses.replace(solver, intervals_stance=int(intervals[0]),
                                         intervals_flight=int(intervals[1]))
            other.schedule = schedule_of(c.gait, (self.stance_foot, self.swing_foot), tuple(intervals))
            other.phases = other.schedule.phases
        other.config = dataclasses.replace(c, cost=dataclasses.replace(c.cost, name=name), solver=solver)
        return other

    # ----------------------------------------------------------- geometry
    @property
    def nq(self) -> int:
        return self.dyn.nq

    @property
    def n_joints(self) -> int:
        return self.dyn.n_joints

    @property
    def coordinate_names(self) -> list[str]:
        return self.robot.coordinate_names

    @property
    def nb(self) -> int:
        """Number of base coordinates at the head of q."""
        return self.base.n

    @cached_property
    def mirror(self) -> dict[str, str]:
        """Leg-swap map of eq. (13): joint → joint."""
        return dict(self.robot.joint_mirror)

    @cached_property
    def K(self) -> np.ndarray:
        """Leg-swap matrix on planar q (and v): the robot's signed permutation (the identity for a
        hop, which lands the foot it stood on)."""
        if not self.schedule.mirrors:
            return np.eye(len(self.robot.mirror_matrix))
        return self.robot.mirror_matrix

    @property
    def three_d(self) -> bool:
        """Whether the base floats in 3-D (models/floating.py)."""
        return self.base.name == "floating"

    @cached_property
    def landing_side(self) -> float:
        """3-D: the sign of the landing foot's lateral offset from the stance foot (−1 when the
        first stance foot is the left one, REP-103 y left), from the feet at the zero posture."""
        q = np.zeros(self.nq)
        y = [float(np.array(self.dyn.point_pos[f](q)).ravel()[1]) for f in (self.stance_foot, self.swing_foot)]
        return -1.0 if y[0] > y[1] else 1.0

    @property
    def step_vector(self) -> np.ndarray:
        """Shift of q over one step (eq. 12): S along x (:meth:`step_shift` at width 0)."""
        return self.step_shift(0.0)

    @property
    def landing_point(self) -> np.ndarray:
        """Where the landing foot touches down at width 0 (:meth:`landing_at`)."""
        return self.landing_at(0.0)

    def step_shift(self, width: float = 0.0) -> np.ndarray:
        """Shift of q over one step (eq. 12): S along x and, in 3-D, the landing foot's lateral
        offset ``landing_side · width`` along y."""
        e = np.zeros(self.nq)
        e[self.base.forward] = self.config.gait.step_length
        if self.three_d:
            e[self.base.coordinates.index("y")] = self.landing_side * width
        return e

    def landing_at(self, width: float = 0.0) -> np.ndarray:
        """Where the landing foot touches down: (S, 0), in 3-D (S, landing_side · width, 0)."""
        if self.three_d:
            return np.array([self.config.gait.step_length, self.landing_side * width, 0.0])
        return np.array([self.config.gait.step_length, 0.0])

    def swing_height_profile(self, t, alpha=None):
        """Least height of the swing foot at time t of the step: with s = (t − t_lo)/(T − t_lo)
        (t_lo the swing's start, Schedule.swing_start at support ratio ``alpha``: 0 but after a
        double support) :func:`swing_profile` of s, zero at lift-off and at touchdown and
        ``constraints.swing_height`` at its top.  Works for floats, arrays and casadi expressions."""
        T = self.config.gait.step_period
        t_lo = self.schedule.swing_start(self.schedule.alpha_fixed if alpha is None else alpha) * T
        return swing_profile((t - t_lo) / (T - t_lo), self.config.constraints.swing_height,
                             swing_from_rest(self))

    def next_step_start(self, q_end, v_plus, width: float = 0.0):
        """Eqs. (10)–(12) with (24)–(25): the state after landing, expressed as the start of
        the next step (shifted back to the landing foot, legs swapped): K (q − shift), K v⁺.
        (In the plane K leaves x alone, so this is K q − S e_x.)"""
        return self.K @ (np.asarray(q_end, float) - self.step_shift(width)), self.K @ v_plus

    # ------------------------------------------------------------- limits
    def phase_duration(self, ph: Phase, alpha):
        return ph.fraction(alpha) * self.config.gait.step_period

    def phase_start(self, ph: Phase, alpha):
        return self.schedule.starts(alpha)[self.phases.index(ph)] * self.config.gait.step_period

    @cached_property
    def joint_actuators(self):
        """One actuator per joint, from the robot's explicit table."""
        return self.robot.actuators

    @cached_property
    def joint_drives(self):
        """One drive per joint (config.Drive: motor, gear, regeneration)."""
        return self.robot.drives

    @property
    def q_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        on = self.config.constraints.joint_limits
        lo = np.array([a.lower if on else -np.pi for a in self.joint_actuators])
        hi = np.array([a.upper if on else np.pi for a in self.joint_actuators])
        return lo, hi

    @property
    def tau_limit(self) -> np.ndarray:
        on = self.config.constraints.torque_limits
        return np.array([a.torque_limit if on else np.inf for a in self.joint_actuators])

    @property
    def speed_limit(self) -> np.ndarray:
        on = self.config.constraints.speed_limits
        return np.array([a.speed_limit if on else np.inf for a in self.joint_actuators])

    # --------------------------------------------------------------- cost
    @cached_property
    def costs(self) -> dict[str, EnergyCost]:
        joule = tuple(d.joule_coefficient for d in self.joint_drives)
        return all_costs(joule, self.config.cost.regeneration, drive_losses(self.joint_drives, FRICTION_SPEED))

    @property
    def cost(self) -> EnergyCost:
        return self.costs[self.config.cost.name]
