"""The one table of verification figures and their checks.

Each row: the figure's key in ``Solution.verification``, a label, a unit, and
— for a check — its bound as a function of the config (``bound``, with
``kind`` "max" (figure ≤ bound), "min" (figure ≥ bound) or "abs" (|figure| ≤
bound)) and when it applies (``applies``).  Rows without a bound are reported
only.  Read by :func:`failed_checks`, the CLI summary, solution.json (and so
the report) and the tests.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ..config import effective_drive
from ..transcription.actuation import coulomb_allowance
from ..transcription.clearance import SLACK as CLEARANCE_SLACK

# The least foot clearance and swing-height margin over the verification's samples: the rows hold
# the Hermite interpolant of the margin on each half interval above −CLEARANCE_SLACK (10 µm) on
# every sampled interval but a lift-off and the touchdown interval, which the verification leaves
# out too (transcription/clearance.py); the sampled height z(q(t)) differs from that interpolant by
# an O(h⁴) gap, measured (48 samples per half interval): default run 0.05 µm, walk 0.17, double-
# support walk 0.04, Kelly's flat-footed walker 0.03 µm.  20 µm more covers it with margin.  (With
# the rows at the points only, the default 60-interval walk dipped 64 µm below its profile between
# them.)
CLEARANCE_TOL = CLEARANCE_SLACK + 2e-5
# constraints.clearance_between_points = false: the clearance held at the knots and midpoints only,
# the interpolant allowed 1 mm below between them
POINTS_ONLY_CLEARANCE_TOL = 1e-3


def _clearance_tol(cfg) -> float:
    return CLEARANCE_TOL if _c(cfg).clearance_between_points else POINTS_ONLY_CLEARANCE_TOL


def _always(cfg) -> bool:
    return True


@dataclass(frozen=True)
class Figure:
    key: str
    label: str
    unit: str
    kind: str | None = None                      # "max" | "min" | "abs" | None (reported only)
    bound: Callable | None = None                # cfg → float
    applies: Callable = _always                  # cfg → bool
    why: str = ""

    @property
    def is_check(self) -> bool:
        return self.kind is not None

    def tolerance(self, cfg) -> str:
        if not self.is_check:
            return ""
        op = {"max": "<=", "min": ">=", "abs": "|x| <="}[self.kind]
        return f"{op} {self.bound(cfg):.3g}"

    def ok(self, value: float, cfg) -> bool:
        b = self.bound(cfg)
        if self.kind == "max":
            return value <= b
        if self.kind == "min":
            return value >= b
        return abs(value) <= b


def _s(cfg):
    return cfg.solver


def _c(cfg):
    return cfg.constraints


def _continuous(cfg) -> bool:
    """Torque continuity asked for, or implied by a torque-rate limit."""
    r = cfg.robot
    types = [r.hip, r.knee] if not r.urdf else list(r.actuators.values())
    return (_c(cfg).torque_continuity or _c(cfg).max_torque_rate is not None
            or any(effective_drive(r, a).torque_rate_limit is not None for a in types))


def _drive_bound(kind: str):
    """cfg → the bound of the largest voltage ("voltage") or current ("current") ratio: 1 + 1e-6
    + the drives' largest :func:`coulomb_allowance` (0 without Coulomb friction)."""
    def bound(cfg) -> float:
        r = cfg.robot
        types = [r.hip, r.knee] if not r.urdf else list(r.actuators.values())
        drives = [effective_drive(r, a) for a in types]
        limit = "voltage" if kind == "voltage" else "peak_current"
        return 1 + 1e-6 + max([coulomb_allowance(d, kind) for d in drives if getattr(d, limit) is not None],
                              default=0.0)
    return bound


FIGURES: tuple[Figure, ...] = (
    Figure("interval_position_defect", "re-integration defect per interval, position", "m | rad",
           "max", lambda c: _s(c).verify_state_tol),
    Figure("interval_velocity_defect", "re-integration defect per interval, velocity", "m/s | rad/s",
           "max", lambda c: 20 * _s(c).verify_state_tol),
    # multiple shooting over windows of solver.verify_window s: accuracy over a fixed short time
    Figure("window_position_defect", "re-integration defect per window, position", "m | rad",
           "max", lambda c: _s(c).verify_open_loop_tol),
    Figure("window_velocity_defect", "re-integration defect per window, velocity", "m/s | rad/s",
           "max", lambda c: 20 * _s(c).verify_open_loop_tol),
    # the whole phase open loop: grows like the phase's instability, so reported only
    Figure("reintegration_position_defect", "whole-phase open loop, position (info only)", "m | rad"),
    Figure("reintegration_velocity_defect", "whole-phase open loop, velocity (info only)", "m/s | rad/s"),
    Figure("actuator_work_W", "actuator net work per step / T", "W"),
    Figure("impact_loss_W", "impact energy loss / T", "W"),
    Figure("energy_change_W", "energy change over the step / T", "W"),
    Figure("energy_balance_residual_W", "energy balance residual", "W", "abs", lambda c: _s(c).verify_power_tol),
    # reported cost − (objective − regularisation): the NLP's quadrature against the dense one
    Figure("cost_quadrature_gap", "reported cost - solver's quadrature of it", "W | (N m)^2"),
    # relative to max(cost, verify_power_tol / verify_cost_gap_tol): |gap| <= max(tol x cost, power tol)
    Figure("cost_quadrature_gap_rel", "  the same / max(cost, power tol / gap tol)", "–", "abs",
           lambda c: _s(c).verify_cost_gap_tol),
    Figure("periodicity_q", "periodicity residual, q", "m | rad", "max", lambda c: 1e-6),
    Figure("periodicity_v", "periodicity residual, v", "m/s | rad/s", "max", lambda c: 1e-5),
    Figure("stance_foot_drift", "drift of the pinned foot", "m", "max", lambda c: _s(c).verify_state_tol),
    Figure("min_normal_force_N", "least normal force", "N", "min", lambda c: -1e-3,
           lambda c: _c(c).unilateral),
    # a flat foot (robot.sole): its centre of pressure's distance to the nearer end of the sole, over
    # every sample where the foot bears F_z >= 1 mN (negative: outside the sole)
    Figure("min_cop_margin_m", "centre of pressure inside the sole by (flat feet, F_z >= 1 mN)", "m", "min",
           lambda c: -1e-4, lambda c: _c(c).unilateral),
    # a 3-D flat foot's wrench (transcription/wrench.py): its centre of pressure's least distance to
    # the sole's heel or toe edge and to its side edges, and |m_z| / (yaw_friction F_z), F_z >= 1 mN
    Figure("min_cop_margin_x_m", "  along the foot, to the heel or toe edge (3-D flat feet)", "m", "min",
           lambda c: -1e-4, lambda c: _c(c).unilateral),
    Figure("min_cop_margin_y_m", "  across the foot, to a side edge (3-D flat feet)", "m", "min",
           lambda c: -1e-4, lambda c: _c(c).unilateral),
    Figure("max_yaw_friction_ratio", "largest yaw torque ratio |m_z|/(yaw_friction F_z) (3-D flat feet)", "–",
           "max", lambda c: 1.0 + 1e-3, lambda c: _c(c).unilateral),
    Figure("max_friction_ratio", "largest friction ratio |F_x|/F_z (pinned foot, F_z >= 1 mN)", "–", "max",
           lambda c: _c(c).mu + 1e-3, lambda c: _c(c).friction),
    # |F_x| − μ F_z over every sample, where F_z is zero too (results/verify.py: FORCE_RESOLUTION)
    Figure("friction_cone_excess_N", "friction force beyond the cone, |F_t| - mu F_z", "N", "max",
           lambda c: 1e-3, lambda c: _c(c).friction),
    Figure("landing_impulse_normal_Ns", "landing impulse, normal", "N s", "min", lambda c: -1e-6,
           lambda c: _c(c).unilateral),
    Figure("landing_friction_ratio", "landing friction ratio", "–", "max", lambda c: _c(c).mu + 1e-6,
           lambda c: _c(c).friction),
    Figure("within_step_impact_v", "touchdown within the step: velocity against the impact map", "m/s | rad/s",
           "max", lambda c: 1e-5),
    Figure("within_step_impulse_normal_Ns", "  its impulse, normal", "N s", "min", lambda c: -1e-6,
           lambda c: _c(c).unilateral),
    Figure("within_step_friction_ratio", "  its friction ratio (normal impulse >= 1e-6 N s)", "–", "max",
           lambda c: _c(c).mu + 1e-6, lambda c: _c(c).friction),
    Figure("within_step_impulse_cone_excess_Ns", "  its impulse beyond the cone, |L_t| - mu L_n", "N s", "max",
           lambda c: 1e-6, lambda c: _c(c).friction),
    Figure("kept_impulse_normal_Ns", "impulse on the foot staying down at touchdown, normal", "N s", "min",
           lambda c: -1e-6, lambda c: _c(c).unilateral),
    # the ratio where the normal impulse reaches 1e-6 N s, the excess |Λ_t| − μ Λ_n everywhere
    # (results/verify.py: IMPULSE_RESOLUTION)
    Figure("kept_impulse_friction_ratio", "  its friction ratio (normal impulse >= 1e-6 N s)", "–", "max",
           lambda c: _c(c).mu + 1e-6, lambda c: _c(c).friction),
    Figure("kept_impulse_cone_excess_Ns", "  its impulse beyond the cone, |L_t| - mu L_n", "N s", "max",
           lambda c: 1e-6, lambda c: _c(c).friction),
    Figure("min_release_speed_m_s", "upward speed of the foot released at touchdown", "m/s", "min",
           lambda c: -1e-6, lambda c: _c(c).unilateral),
    Figure("release_speed_over_profile_m_s", "  above its swing profile's initial slope by", "m/s", "min",
           lambda c: -1e-6, lambda c: _c(c).unilateral and _c(c).clearance),
    Figure("min_foot_clearance_m", "least foot clearance", "m", "min", lambda c: -_clearance_tol(c),
           lambda c: _c(c).clearance),
    Figure("min_swing_height_margin_m", "swing foot above its required height by", "m", "min",
           lambda c: -_clearance_tol(c), lambda c: _c(c).clearance),
    Figure("max_torque_ratio", "largest |torque| / limit", "–", "max", lambda c: 1 + 1e-6,
           lambda c: _c(c).torque_limits),
    Figure("max_speed_ratio", "largest |joint speed| / limit", "–", "max", lambda c: 1 + 1e-3,
           lambda c: _c(c).speed_limits),
    # limits hold exactly at collocation points; the cubic interpolant may overshoot between them
    Figure("max_joint_limit_violation_rad", "largest joint-limit violation", "rad", "max", lambda c: 1e-2,
           lambda c: _c(c).joint_limits),
    # actuators, take-off, posture, touchdown (results/feasibility.py)
    Figure("liftoff_torque_jump_Nm", "largest torque jump at lift-off", "N m", "max", lambda c: 1e-3,
           _continuous),
    Figure("landing_torque_jump_Nm", "largest torque jump at landing (legs swapped, but in a hop)", "N m", "max",
           lambda c: 1e-3, _continuous),
    Figure("peak_torque_rate_Nm_s", "largest |d torque/dt|", "N m/s"),
    # reported only where a rate limit is set
    Figure("max_torque_rate_ratio", "largest |d torque/dt| / its limit", "–", "max", lambda c: 1 + 1e-6),
    Figure("takeoff_ramp_s", "take-off ramp: normal force from 1 m g to zero in", "s"),
    Figure("takeoff_ramp_excess_mg", "normal force above its take-off ramp by", "m g", "max", lambda c: 1e-2,
           lambda c: _c(c).takeoff_ramp and _c(c).unilateral,
           why="the force is quadratic between collocation points, the ramp bound holds at the points"),
    Figure("lateral_guide_force_N", "lateral guide's largest force (y)", "N"),
    Figure("lateral_guide_roll_moment_Nm", "lateral guide's largest roll moment", "N m"),
    Figure("lateral_guide_yaw_moment_Nm", "lateral guide's largest yaw moment", "N m"),
    Figure("min_pitch_rad", "least base (torso) pitch", "rad"),
    Figure("max_pitch_rad", "largest base (torso) pitch", "rad"),
    Figure("pitch_limit_violation_rad", "largest pitch-range violation", "rad", "max", lambda c: 1e-2,
           lambda c: _c(c).pitch_limits),
    Figure("touchdown_forward_velocity_m_s", "landing foot's forward velocity before impact", "m/s", "abs",
           lambda c: _c(c).touchdown_forward_speed + 1e-6, lambda c: _c(c).soft_landing),
    Figure("touchdown_down_speed_m_s", "landing foot's downward speed before impact", "m/s", "max",
           lambda c: _c(c).touchdown_down_speed + 1e-6, lambda c: _c(c).soft_landing),
    # drives (results/feasibility.py; reported where a drive sets the rating, checked with drive_limits)
    Figure("max_voltage_ratio", "largest |terminal voltage| / supply voltage", "–", "max",
           _drive_bound("voltage"), lambda c: _c(c).drive_limits,
           why="the rows bound the Bézier control points of each interval's voltage curve: the whole "
               "curve without Coulomb friction; its tanh may add 2 R c/(k_t G V) between them"),
    Figure("max_current_ratio", "largest |drive current| / peak current", "–", "max",
           _drive_bound("current"), lambda c: _c(c).drive_limits,
           why="as the voltage: Coulomb friction may add 2 c/(k_t G i_peak) between the rows' points"),
)
BY_KEY = {f.key: f for f in FIGURES}
# one figure per joint whose drive sets continuous_current (reported only): key prefix → figure
PER_JOINT = {"rms_current_ratio_": Figure("rms_current_ratio_", "RMS current over a stride / continuous current,",
                                          "–")}


def figure(key: str) -> Figure:
    """The table's row of ``key`` (a per-joint key: its prefix's, labelled with the joint)."""
    if key in BY_KEY:
        return BY_KEY[key]
    for prefix, f in PER_JOINT.items():
        if key.startswith(prefix):
            return Figure(key, f"{f.label} {key[len(prefix):]}", f.unit)
    return Figure(key, key, "")


def failed_checks(cfg, fig: dict) -> list[str]:
    """Keys of the verification figures outside their tolerances (checks that
    apply to ``cfg`` and whose figure this solution has)."""
    return [f.key for f in FIGURES if f.is_check and f.key in fig and f.applies(cfg) and not f.ok(fig[f.key], cfg)]


def check_rows(cfg, fig: dict) -> list[dict]:
    """Every figure of ``fig`` with label, unit, tolerance and verdict (None: reported only or not applicable)."""
    rows = []
    for key, value in fig.items():
        f = figure(key)
        active = f.is_check and f.applies(cfg)
        rows.append({"figure": key, "label": f.label, "unit": f.unit, "value": value,
                     "tolerance": f.tolerance(cfg) if active else "",
                     "ok": (f.ok(value, cfg) if active else None)})
    return rows
