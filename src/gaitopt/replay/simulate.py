"""Replay a solved gait in MuJoCo, step after step, and measure what happened.

The model is written from the solution's ``robot.urdf`` (:mod:`.mjcf`), the
initial state is the solution's first row (just after a landing, stance foot
at the origin), and :class:`.controller.Controller` drives it.  A touchdown
of the landing foot (the swing foot; a hop's stance foot, ``Plan.swaps`` False)
ends a step: its sphere reaches the floor after it has been ``AIRBORNE_HEIGHT``
off it since the step began, past mid-step, at least ``MIN_STEP_FRACTION`` of
the planned step time after the last; the legs swap (but in a hop) and the
phase restarts from the new stance foot.  A skip's stance foot, landing again
within the step (``HOP_HEIGHT`` off the floor first, at least ``HOP_FRACTION``
of the plan's time of that landing into the step), moves the phase's origin to
where it landed less where the plan puts it, and does not end the step.

What is measured (``ReplayResult.metrics``), over the **settled** steps (the
second half of the steps completed) unless said otherwise:

- steps completed before a fall (a non-foot segment end below ``FALL_HEIGHT``,
  i.e. torso or knee on the ground; the base below ``BASE_FRACTION`` of its
  planned lowest height; or the torso pitched more than ``PITCH_TOL`` outside
  the plan's range of pitch) or a stall (no touchdown for ``STALL_STEPS`` step
  periods).  A touchdown ends a step only ``MIN_STEP_FRACTION`` of the planned
  step time or more after the last one: foot chatter is not a step;
- settled speed = base distance / time between the touchdowns that bound the
  settled steps, and the mean step time; whether the settled steps repeat
  every step (``cycle_steps`` 1), every two steps (2, a limp: what a Floquet
  multiplier below −1 leads to) or neither (0);
- joint RMS tracking error q − q_ref(p) over all joints and samples;
- torque clipping: time with any joint at its limit (whole run);
- energy per metre: ∫ Σ integrand dt / base distance, for positive work,
  electrical (the solution's motor constants and regeneration flag) and net
  work, against the plan's mean cost × T / S;
- ground force against the plan's ``grf_x``/``grf_z`` at the same phase
  (RMS outside the 3 ms after each touchdown, a skip's within the step included), the landing impulse in excess
  of the planned stance force over those 3 ms, the largest friction ratio;
- foot slip: the largest tangential displacement of the stance foot's
  contact point over a stance, with rolling of the sphere (radius r) removed.
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..config import FRICTION_SPEED, effective_drive, from_dict
from ..costs import all_costs, drive_losses
from ..errors import ConfigError
from ..views.drives import actuator_table
from .controller import GAIN_SET, Controller, Gains, Reference
from .mjcf import Contact, build_model, coordinate_map

IMPACT_WINDOW = 3e-3      # s after a touchdown counted as the landing
FALL_HEIGHT = 0.02        # m: a torso or knee point this low is on the ground
BASE_FRACTION = 0.75      # the base below this fraction of its planned lowest height: fallen
PITCH_TOL = 0.5           # rad: the torso pitched this far outside the plan's range of pitch: fallen
MIN_STEP_FRACTION = 0.5   # a touchdown this soon (fraction of the planned step time) after the last is chatter
CYCLE_TOL = 0.01          # settled step times within 1 % of T: a one-step (or two-step) cycle
STALL_STEPS = 3           # no touchdown for this many step periods: the gait has stopped
AIRBORNE_HEIGHT = 1e-3    # m: the landing foot this far off the floor since the step began is airborne
HOP_HEIGHT = 1e-4         # m: a skip's stance foot this far off the floor is in its hop (the built-in skip's: 0.3 mm)
HOP_FRACTION = 0.5        # a skip's hop lands no sooner than this fraction of the plan's time of it into the step
ENERGIES = ("positive-work", "electrical", "battery", "net-work")   # energies per metre measured
FELL_BASE = f"base below {BASE_FRACTION:g} of its planned lowest height"
FELL_SEGMENT = "torso or knee on the ground"
FELL_PITCH = f"torso pitched more than {PITCH_TOL:g} rad outside the plan's range"


def other_foot(foot: str) -> str:
    if "left" in foot:
        return foot.replace("left", "right")
    return foot.replace("right", "left")


def stance_slip(foot: np.ndarray, radius: float, sole=None) -> float:
    """The largest tangential displacement (m) over one contiguous stance of a foot whose site's
    world (x, z, pitch) are the rows of ``foot``: a point foot's sphere rolling without slip moves
    its centre by r Δθ, which is not slip.  A flat foot (``sole``: (heel, toe) in the foot frame,
    the site at the heel) may roll on its heel or its toe: at each sample the sole point nearer
    the ground is the one in contact, and the slip is the running sum of that point's own
    displacement (minus its sphere's rolling), so that a foot turning about its toe does not
    count the heel's swing as slip."""
    x, z, th = foot[:, 0], foot[:, 1], foot[:, 2]
    roll = radius * np.diff(th)
    if sole is None:
        return float(np.max(np.abs(np.concatenate([[0.0], np.cumsum(np.diff(x) - roll)]))))
    (hx, hz), (tx, tz) = sole
    dx, dz = tx - hx, tz - hz
    toe_x = x + np.cos(th) * dx + np.sin(th) * dz
    toe_z = z - np.sin(th) * dx + np.cos(th) * dz
    on_toe = (toe_z < z)[1:]                      # the lower point at each step's end
    step = np.where(on_toe, np.diff(toe_x), np.diff(x)) - roll
    return float(np.max(np.abs(np.concatenate([[0.0], np.cumsum(step)]))))


@dataclass
class Plan:
    """What the replay needs from a solution directory (a views.data.Run)."""

    urdf: str
    traj: dict
    joints: list
    mirror: dict
    stance_foot: str
    S: float
    T: float
    alpha: float
    mu: float
    gravity: float
    tau_limit: np.ndarray
    joule: tuple
    regeneration: bool
    costs: dict            # cost name → mean over the step (W), from solution.json
    landing_impulse: float
    other: str = ""        # the landing (swing) foot: the stance foot's mirror
    joint_types: tuple = ()   # actuator type per joint ("hip", "knee", ...): picks the gains
    armature: tuple = ()      # kg m² per joint: the drive's reflected rotor inertia G² J_m (empty: none)
    losses: tuple = ()        # costs.DriveLosses per joint (the battery cost's drive constants)
    springs: tuple = ()       # per joint (k N m/rad, θ_0 rad): the actuator's parallel spring (empty: none)
    joint_limits: tuple = ()  # per joint (lower, upper) rad: the URDF's range (the MJCF's; ±inf: none)
    # per joint (k_t G, R, V, i_peak, c, b, ω_c) of its drive (V, i_peak inf: unset): the speed-dependent
    # torque envelope the replay's controller clips at (Controller.limits)
    drive_envelope: tuple = ()
    walking: bool = False     # no flight: support for the whole step, then the touchdown
    double_support: bool = False   # a walk that begins on both feet (the rear one lifts off), then single support
    sole: tuple | None = None      # ((heel x, z), (toe x, z)) in the foot frame: flat feet (None: point feet)
    swaps: bool = True        # the next step stands on the other foot (views.data.Run.swaps: not a hop's)
    hop_time: float | None = None   # a skip: the plan's time (s) of the stance foot's touchdown within the step
    flights: tuple = ()       # a skip: (start, end) s of each phase without contact

    @classmethod
    def from_run(cls, run, three_d: bool = False) -> "Plan":
        """The plan of ``run``; a 3-D one (floating base) only with ``three_d`` (floating_replay.py)."""
        try:
            cfg = from_dict(run.solution["config"])
        except ConfigError as exc:
            raise ConfigError("DIR", f"solution.json config is not valid ({exc})") from None
        sol = run.solution
        base = sol.get("base", ["x", "z", "pitch"])
        if list(base) != (["x", "y", "z", "roll", "pitch", "yaw"] if three_d else ["x", "z", "pitch"]):
            raise ConfigError("DIR", f"the replay needs a planar base (x, z, pitch); this solution's base is {base}")
        phases = sol.get("phases") or [{"contacts": [run.stance_foot]}, {"contacts": []}]
        pinned = []               # the phases' contact sets, a foot's rotation phases (pivots) as one
        for p in phases:
            if not pinned or sorted(p.get("contacts", [])) != sorted(pinned[-1]):
                pinned.append(list(p.get("contacts", [])))
        gait = sol.get("gait", "run")
        running = gait in ("run", "hop") and len(pinned) == 2 and pinned[0] == [run.stance_foot] and not pinned[1]
        other = run.other_foot(run.stance_foot) if hasattr(run, "other_foot") else other_foot(run.stance_foot)
        if other == run.stance_foot:
            other = other_foot(run.stance_foot)
        skipping = gait == "skip" and pinned == [[run.stance_foot], [], [run.stance_foot], []]
        single = gait == "walk" and pinned == [[run.stance_foot]]
        double = gait == "walk" and len(pinned) == 2 and sorted(pinned[0]) == sorted([run.stance_foot, other]) \
            and pinned[1] == [run.stance_foot]
        if not (running or single or double or skipping):
            raise ConfigError("DIR", "the replay runs running and hopping gaits (stance on one foot, then flight), "
                              "skips (stance, flight, stance on the same foot, flight) and walking gaits (single "
                              "support, or double support then single support, then the touchdown); this solution "
                              f"is a {gait} gait with phases {[p.get('name') for p in phases]}")
        hop_time, flights = None, ()
        if skipping:     # the stance foot lands again where the first contact-less phase ends
            bare = [p for p in phases if not p.get("contacts")]
            flights = tuple((float(p["start_s"]), float(p["start_s"]) + float(p["duration_s"])) for p in bare)
            hop_time = flights[0][1]
        r = cfg.robot
        given = dict(sol.get("joint_types") or {})
        types = tuple(given.get(j, "knee" if "knee" in j else "hip") for j in run.joints)
        table = actuator_table(run, cfg, set(types))
        missing = [t for t in types if t not in table]
        if missing:
            raise ConfigError("DIR", f"solution.json names actuator type {missing[0]!r}, which its config does not "
                              "define")
        acts = [table[t] for t in types]
        drives = [effective_drive(r, a) for a in acts]
        # the drive saturates where the hardware does, whether or not the solve was held to it:
        # the actuator's torque limit and the drive's peak-current torque k_t G i_peak
        tau_limit = np.array([min(np.inf if a.torque_limit is None else a.torque_limit, d.peak_torque)
                              for a, d in zip(acts, drives)])
        from .mjcf import joint_limits

        lims = joint_limits(run.urdf)
        costs = {k: float(v["value"] if isinstance(v, dict) else v) for k, v in run.solution.get("costs", {}).items()}
        ver = run.solution.get("verification", {})
        return cls(run.urdf, run.traj, run.joints, run.mirror, run.stance_foot, run.step_length, run.step_period,
                   run.alpha, cfg.constraints.mu, r.gravity, tau_limit,
                   tuple(d.joule_coefficient for d in drives),
                   cfg.cost.regeneration, costs, float(ver.get("landing_impulse_normal_Ns", float("nan"))),
                   other, types, tuple(d.reflected_inertia for d in drives), drive_losses(drives, FRICTION_SPEED),
                   tuple((a.spring_stiffness, a.spring_rest_angle) for a in acts),
                   tuple(lims.get(j, (-np.inf, np.inf)) for j in run.joints),
                   tuple((d.torque_constant * d.gear_ratio, d.resistance,
                          np.inf if d.voltage is None else float(d.voltage),
                          np.inf if d.peak_current is None else float(d.peak_current),
                          d.coulomb_friction, d.viscous_friction, FRICTION_SPEED) for d in drives),
                   single or double, double,
                   (tuple(map(float, r.sole.heel)), tuple(map(float, r.sole.toe))) if r.sole.flat else None,
                   run.swaps, hop_time, flights)

    @property
    def landing_foot(self) -> str:
        """The foot that touches down at the step's end: the other foot, or in a hop the stance foot."""
        return (self.other or other_foot(self.stance_foot)) if self.swaps else self.stance_foot

    def reference(self) -> Reference:
        """The reference tables of this plan, made once (0.1 s) and shared by the landing check,
        the Floquet analysis, the replay and its trace (nothing writes to them)."""
        mirror = self.mirror if self.swaps else {}      # a hop's next step is not mirrored
        key = (id(self.traj), tuple(self.joints), tuple(sorted(mirror.items())), self.S, self.T,
               tuple(self.joint_types))
        made = self.__dict__.get("_reference")
        if made is None or made[0] != key:
            made = self.__dict__["_reference"] = (key, Reference(self.traj, self.joints, mirror, self.S, self.T,
                                                                 types=self.joint_types or None))
        return made[1]

    def initial_state(self):
        tr = self.traj
        q = np.array([tr["base_x"][0], tr["base_z"][0], tr["base_pitch"][0]] + [tr[f"q_{j}"][0] for j in self.joints])
        v = np.array([tr["v_base_x"][0], tr["v_base_z"][0], tr["v_base_pitch"][0]]
                     + [tr[f"v_{j}"][0] for j in self.joints])
        return q, v

    def joint_armature(self) -> dict:
        """Joint → armature (kg m²), for the MuJoCo model (mjcf.build_model)."""
        return dict(zip(self.joints, self.armature))

    def joint_springs(self) -> dict:
        """Joint → (stiffness, rest angle) of its parallel spring, for the MuJoCo model."""
        return dict(zip(self.joints, self.springs))

    def energy_per_metre_plan(self) -> dict:
        """Plan's J/m: mean power over the step × T / S (battery where the solution has it)."""
        return {k: self.costs[k] * self.T / self.S for k in ENERGIES if k in self.costs}

    def pitch_at_phases(self, p) -> np.ndarray:
        """The plan's torso pitch at phases p (held beyond the step's ends)."""
        x, pitch = np.asarray(self.traj["base_x"], float), np.asarray(self.traj["base_pitch"], float)
        keep = np.concatenate([[True], np.diff(x) > 0])
        return np.interp(p, x[keep], pitch[keep])

    def joint_range_violation(self) -> tuple[float, str]:
        """(largest distance of the plan's joint angles past their limits in rad, which joint and
        bound); (0, "") when none.  Every joint and its mirror run the whole step's range."""
        worst, where = 0.0, ""
        for j, (lo, hi) in zip(self.joints, self.joint_limits):
            q = np.asarray(self.traj[f"q_{j}"], float)
            for d, bound, name in ((lo - q.min(), lo, "lower"), (q.max() - hi, hi, "upper")):
                if d > worst:
                    worst, where = float(d), f"{j} {q.min() if name == 'lower' else q.max():.4g} rad, " \
                                             f"{1e3 * d:.3g} mrad past its {name} limit {bound:.4g} rad"
        return worst, where

    def in_flight(self, ref: Reference, p) -> np.ndarray:
        """Is the plan in flight at phases p?  A walk never is (its α, where it has one, is the
        single-support share of a step that begins in double support)."""
        p = np.asarray(p, float)
        if self.walking:
            return np.zeros(p.shape, bool)
        if self.flights:            # a skip: its two flights (the last one held past the step's end)
            a0, a1, b0 = ref.phase_of_time(np.array([*self.flights[0], self.flights[-1][0]]))
            return ((p > a0) & (p <= a1)) | (p > b0)
        return p > ref.phase_of_time(self.alpha * self.T)

    def friction_use_plan(self) -> float:
        """The plan's largest |grf_x| / grf_z over its stance (grf_z > 1 N)."""
        fx, fz = np.asarray(self.traj["grf_x"], float), np.asarray(self.traj["grf_z"], float)
        on = fz > 1.0
        return float(np.max(np.abs(fx[on]) / fz[on])) if np.any(on) else 0.0


@dataclass
class ReplayResult:
    metrics: dict
    log: dict = field(repr=False)
    touchdowns: list = field(repr=False)


class _Video:
    def __init__(self, model, path, fps: float, width: int = 480, height: int = 320, azimuth: float = 90.0,
                 elevation: float = -8.0, distance: float = 2.6, look_z: float = 0.55):
        import mujoco

        self.path, self.fps = path, fps
        self.renderer = mujoco.Renderer(model, height=height, width=width)
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.cam.distance, self.cam.azimuth, self.cam.elevation = distance, azimuth, elevation
        self.look_z = look_z
        self.frames = []
        self.next_t = 0.0

    def maybe(self, data, t):
        if t + 1e-12 < self.next_t:
            return
        self.next_t += 1.0 / self.fps
        self.cam.lookat[:] = [data.qpos[0], 0.0, self.look_z]
        self.renderer.update_scene(data, camera=self.cam)
        self.frames.append(self.renderer.render().copy())

    def write(self):
        """Written whole or not at all: to a temporary file beside it (with the same suffix, which
        imageio's writers need), then os.replace."""
        import contextlib
        import os
        import tempfile
        from pathlib import Path

        import imageio.v2 as imageio

        from ..fileio import fsync_path, umask

        self.renderer.close()
        path = Path(self.path)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".partial{path.suffix}", dir=path.parent)
        os.close(fd)
        try:
            if path.suffix.lower() == ".gif":
                imageio.mimsave(tmp, self.frames, duration=1.0 / self.fps, loop=0)
            else:
                imageio.mimsave(tmp, self.frames, fps=self.fps, macro_block_size=1)
            fsync_path(Path(tmp))
            os.chmod(tmp, 0o644 & ~umask())
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise


def replay(plan: Plan, steps: int = 20, gains: Gains = GAIN_SET[1], contact: Contact | None = None,
           mode: str = "phase", torque_scale: float = 1.0, model_urdf: str | None = None,
           push: tuple | None = None, video: str | None = None, fps: float = 30.0,
           max_time: float | None = None, angle_noise: float = 0.0, seed: int = 0,
           control_rate: float | None = None, latency: float = 0.0, initial: tuple | None = None) -> ReplayResult:
    """Run ``steps`` steps (or until a fall) and measure them.

    ``model_urdf`` replaces the robot the simulator uses (a model error; the
    controller keeps the plan).  ``push = (t0, duration, force_x)`` applies a
    horizontal force on the torso.  ``angle_noise`` (rad, standard deviation)
    is added to the joint angles the controller measures, fresh each step.
    ``control_rate`` (Hz; None: every physics step) computes the torque at that rate and holds it
    (zero-order hold); ``latency`` (s) applies each command that long after the state it was
    computed from (the torque computed at t = 0 is applied until the first delayed one arrives).
    Both are rounded to whole physics steps and run the Python loop.  ``initial = (q, v)``
    starts from that state (gaitopt's layout, the plan's stance foot taking the first step)
    instead of the plan's first row."""
    import mujoco

    contact = contact or Contact(mu=plan.mu)
    feet = (plan.stance_foot, plan.other or other_foot(plan.stance_foot))
    model = build_model(model_urdf or plan.urdf, feet, contact, plan.gravity,
                        torque_limits=dict(zip(plan.joints, plan.tau_limit)), armature=plan.joint_armature(),
                        springs=plan.joint_springs(), sole=plan.sole)
    cmap = coordinate_map(model, plan.joints)
    data = mujoco.MjData(model)
    ref = plan.reference()
    ctrl = Controller(ref, gains, plan.tau_limit, mode, torque_scale, envelope=plan.drive_envelope)
    q0, v0 = plan.initial_state() if initial is None else (np.asarray(initial[0], float), np.asarray(initial[1], float))
    data.qpos[cmap.qpos] = q0
    data.qvel[cmap.qvel] = v0
    mujoco.mj_forward(model, data)

    site = {f: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f) for f in feet}
    foot_body = [model.site_bodyid[site[f]] for f in feet]
    seg_sites = np.array([s for s in range(model.nsite)
                          if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, s) not in feet
                          and not _at_foot(model, s, foot_body)], dtype=int)
    torso_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, model.body(1).name)
    base_low = BASE_FRACTION * float(np.min(plan.traj["base_z"]))
    pitch_lo = float(np.min(plan.traj["base_pitch"])) - PITCH_TOL
    pitch_hi = float(np.max(plan.traj["base_pitch"])) + PITCH_TOL
    min_step = MIN_STEP_FRACTION * plan.T

    dt = model.opt.timestep
    t_end = max_time if max_time is not None else steps * plan.T * 2.0 + 1.0
    nmax = int(t_end / dt) + 2
    n = len(plan.joints)
    L = {"t": np.empty(nmax), "q": np.empty((nmax, 3 + n)), "v": np.empty((nmax, 3 + n)),
         "v_next": np.empty((nmax, 3 + n)), "tau": np.empty((nmax, n)), "raw": np.empty((nmax, n)),
         "p": np.empty(nmax), "q_ref": np.empty((nmax, n)), "step": np.empty(nmax, int),
         "fw": np.empty((nmax, 2, 6)), "foot_pos": np.empty((nmax, 2, 3)), "foot_rot": np.empty((nmax, 2, 2))}
    Lt, Lq, Lv, Lvn, Ltau, Lraw, Lp, Lqr, Lstep, Lfw, Lfp, Lfr = (
        L[k] for k in ("t", "q", "v", "v_next", "tau", "raw", "p", "q_ref", "step", "fw", "foot_pos", "foot_rot"))
    qa, va, aa = cmap.qpos, cmap.qvel, cmap.actuator
    ident = np.array_equal(qa, np.arange(3 + n)) and np.array_equal(va, np.arange(3 + n))
    fsites = np.array([site[f] for f in feet])
    fbodies = np.array(foot_body)
    rot_idx = np.ix_(fsites, [0, 2])
    odd = False
    stance_x = float(data.site_xpos[site[feet[0]], 0])
    swaps = plan.swaps
    swing = plan.landing_foot      # the foot whose touchdown ends the step (a hop's: the stance foot)
    swing_site = site[swing]
    aloft = False                  # has it been AIRBORNE_HEIGHT off the floor since the step began?
    # a skip: the stance foot lands again within the step; the phase is then measured from where it
    # landed less where the plan puts it (hop_x), so that it goes on as the plan's base x
    hop_on = plan.hop_time is not None
    hop_x = foothold_x(plan, model, cmap, site[feet[0]]) if hop_on else 0.0
    hop_due, hop_aloft, hops = hop_on, False, []     # hops: the times of those landings
    hop_min = HOP_FRACTION * plan.hop_time if hop_on else 0.0
    stance_site = site[feet[0]]
    k = 0
    t_step0 = 0.0
    touchdowns = [(0.0, float(q0[0]), 0)]
    fell, why, stalled = False, "", False
    vid = _Video(model, video, fps) if video else None
    rng = np.random.default_rng(seed)
    torque = ctrl.torque
    T, p_mid, phase_mode = plan.T, ref.p_mid, mode == "phase"
    push_on = push is not None
    i = 0
    from . import cloop

    every, lag = control_steps(control_rate, latency, dt)
    sampled = every > 1 or lag > 0
    compiled = cloop.library() if n <= cloop.MAX_JOINTS and not sampled else None
    queue: list = []        # (physics step from which it applies, τ, raw τ, q_ref) of commands in flight
    held = None
    wall0 = _time.perf_counter()
    if compiled is not None:
        # the same loop in C (loop.c): the same numbers to the bit, a tenth of the time
        noise = rng.normal(0.0, angle_noise, (nmax, n)) if angle_noise else None
        loop = cloop.Loop(compiled, model, data, ctrl=ctrl, qa=qa, va=va, aa=aa, T=T, p_mid=p_mid,
                          stall_time=STALL_STEPS * T, fall_height=FALL_HEIGHT, base_low=base_low, noise=noise,
                          pitch_lo=pitch_lo, pitch_hi=pitch_hi, min_step=min_step,
                          push=push, torso=torso_id, fsites=fsites, fbodies=fbodies, seg_sites=seg_sites,
                          steps=steps, nmax=nmax, logs=L, stance_x=stance_x, td_cap=steps + 1,
                          swaps=swaps, airborne=AIRBORNE_HEIGHT, hop_x=hop_x if hop_on else None,
                          hop_height=HOP_HEIGHT, hop_min=hop_min)
        while True:
            code = loop.run(vid.next_t if vid else np.inf)
            if code == "pause":
                vid.maybe(data, data.time)
            elif code != "chunk":
                break
        i = loop.i
        hops = loop.hops()
        touchdowns += loop.touchdowns()
        stalled = code == "stalled"
        fell = code.startswith("fell")
        why = {"fell-base": FELL_BASE, "fell-segment": FELL_SEGMENT, "fell-pitch": FELL_PITCH}.get(code, "")
    else:
        while i < nmax - 1:
            t = data.time
            if ident:
                q, v = data.qpos.copy(), data.qvel.copy()
            else:
                q, v = data.qpos[qa], data.qvel[va]
            p = q[0] - stance_x
            if phase_mode:
                tc, odd_c = t - t_step0, odd
            else:   # the clock alone: the step index, the leg swap and the time in the step come from t
                kc = int((t + 1e-9) // T)
                tc, odd_c = t - kc * T, bool(kc % 2) and swaps
            if sampled and i % every:
                pass                # between updates: the held command (below)
            elif angle_noise:
                qm = q.copy()
                qm[3:] += rng.normal(0.0, angle_noise, n)
                tau, raw, q_ref = torque(qm, v, p, tc, odd_c)
            else:
                tau, raw, q_ref = torque(q, v, p, tc, odd_c)
            if sampled:
                if i % every == 0:
                    queue.append((i + lag, tau, raw, q_ref))
                while queue and queue[0][0] <= i:
                    held = queue.pop(0)[1:]
                if held is None:       # before the first delayed command arrives: the one of t = 0
                    held = queue[0][1:]
                tau, raw = held[:2]
                q_ref = ctrl.reference(p, tc, odd_c)[0]     # tracking is judged against the reference now
            data.ctrl[aa] = tau
            if push_on:
                data.xfrc_applied[torso_id, 0] = push[2] if push[0] <= t < push[0] + push[1] else 0.0
            Lt[i], Lq[i], Lv[i], Ltau[i], Lraw[i], Lp[i], Lqr[i], Lstep[i] = t, q, v, tau, raw, p, q_ref, k
            if vid:
                vid.maybe(data, t)
            mujoco.mj_step(model, data)
            # after the step: kinematics and contact forces are those of time t (the start of the step),
            # qpos/qvel those of t + dt
            mujoco.mj_rnePostConstraint(model, data)
            Lfw[i] = data.cfrc_ext[fbodies]
            Lfp[i] = data.site_xpos[fsites]
            Lfr[i] = data.site_xmat[rot_idx]
            Lvn[i] = data.qvel if ident else data.qvel[va]
            i += 1
            # touchdown of the landing foot, airborne since the step began, past mid-step, not too soon
            # after the last: the legs swap (but in a hop)
            if hop_due:                 # a skip's stance foot landing again: the phase's new origin
                z_stance = data.site_xpos[stance_site, 2]
                if z_stance > HOP_HEIGHT:
                    hop_aloft = True
                elif hop_aloft and z_stance <= 0.0 and Lt[i - 1] - t_step0 >= hop_min:
                    stance_x = float(data.site_xpos[stance_site, 0]) - hop_x
                    hop_due = False
                    hops.append(float(Lt[i - 1]))
            z_swing = data.site_xpos[swing_site, 2]
            if z_swing > AIRBORNE_HEIGHT:
                aloft = True
            elif aloft and z_swing <= 0.0 and (data.qpos[qa[0]] - stance_x) > p_mid \
                    and Lt[i - 1] - t_step0 >= min_step:
                k += 1
                aloft = False
                stance_x = float(data.site_xpos[swing_site, 0])
                hop_due, hop_aloft = hop_on, False
                if swaps:
                    odd = not odd
                    stance_site = swing_site
                    swing = feet[0] if swing == feet[1] else feet[1]
                    swing_site = site[swing]
                # the contact began at the start of the step just taken (row i − 1)
                t_step0 = float(Lt[i - 1])
                touchdowns.append((t_step0, float(Lq[i - 1, 0]), i - 1))
                if k >= steps:
                    break
            if i % 10 == 0:
                if data.time - t_step0 > STALL_STEPS * T:
                    stalled = True
                    break
                zb, pb = data.qpos[qa[1]], data.qpos[qa[2]]
                zmin = data.site_xpos[seg_sites, 2].min() if len(seg_sites) else np.inf
                if zmin < FALL_HEIGHT or zb < base_low or not np.isfinite(zb):
                    fell = True
                    why = FELL_BASE if zb < base_low else FELL_SEGMENT
                    break
                if not pitch_lo <= pb <= pitch_hi:
                    fell, why = True, FELL_PITCH
                    break
    wall = _time.perf_counter() - wall0
    if vid:
        vid.write()
    log = {key: val[:i] for key, val in L.items()}
    # ground force on each foot (world x, z): the force part of cfrc_ext (MuJoCo's [torque, force])
    log["f"] = log["fw"][:, :, [3, 5]]
    log["foot"] = np.concatenate([log["foot_pos"][:, :, [0, 2]],
                                  np.arctan2(log["foot_rot"][:, :, 1], log["foot_rot"][:, :, 0])[:, :, None]], axis=2)
    log["clip"] = np.any(log["raw"] != log["tau"], axis=1)
    feet_idx = {f: fi for fi, f in enumerate(feet)}
    m = _metrics(plan, ref, log, touchdowns, dt, contact, feet_idx, odd_first=False, landings=hops)
    if hop_on:      # a skip's landings of the stance foot within its steps (one a step)
        m["within_step_touchdowns"] = len(hops)
    m.update(steps_requested=steps, steps_completed=len(touchdowns) - 1, fell=fell, fall_reason=why,
             stalled=stalled, push=list(push) if push else None, angle_noise_rad=angle_noise,
             physics_steps=i, wall_time_s=wall, physics_loop="python" if compiled is None else "compiled",
             control_rate_hz=control_rate, latency_s=latency, control_every_steps=every, latency_steps=lag,
             physics_loop_why="" if compiled is not None else
             "a controller rate or latency" if sampled else
             (cloop.problem() or f"more than {cloop.MAX_JOINTS} joints"),
             simulated_time_s=float(data.time), controller=mode,
             gains=gains.__dict__, torque_scale=torque_scale, model_changed=model_urdf is not None,
             contact=dict(contact.__dict__, solimp=list(contact.solimp)), video=str(video) if video else None)
    return ReplayResult(m, log, touchdowns)


def foothold_x(plan: Plan, model, cmap, stance_site: int) -> float:
    """The plan's x (m) of its stance foot after a skip's hop: its site at the plan's row where
    that landing is (the foot is pinned there for the rest of the stance)."""
    import mujoco

    tr = plan.traj
    i = int(np.searchsorted(np.asarray(tr["t"], float), plan.hop_time + 1e-12))
    i = min(i, len(tr["t"]) - 1)
    data = mujoco.MjData(model)
    data.qpos[cmap.qpos] = [tr["base_x"][i], tr["base_z"][i], tr["base_pitch"][i]] + \
        [tr[f"q_{j}"][i] for j in plan.joints]
    mujoco.mj_kinematics(model, data)
    return float(data.site_xpos[stance_site, 0])


def control_steps(rate: float | None, latency: float, dt: float) -> tuple[int, int]:
    """(physics steps per control update, physics steps of latency) for a controller rate in Hz
    (None: every physics step) and a latency in s; ConfigError when the rate is above the
    physics rate 1/dt or either is not a positive (latency: non-negative) number."""
    every = 1
    if rate is not None:
        if not (np.isfinite(rate) and rate > 0):
            raise ConfigError("--control-rate", f"got {rate!r}; must be a positive number of Hz")
        if rate > 1.0 / dt * (1 + 1e-9):
            raise ConfigError("--control-rate", f"got {rate:g} Hz, above the physics rate {1.0 / dt:g} Hz "
                              f"(--timestep {dt:g} s); lower it or the time step")
        every = max(1, int(round(1.0 / (rate * dt))))
    if not (np.isfinite(latency) and latency >= 0):
        raise ConfigError("--latency", f"got {latency!r}; must be >= 0 s")
    return every, int(round(latency / dt))


def _at_foot(model, s, foot_body) -> bool:
    """Is site s at a foot frame (the shin's lower segment end)?"""
    b = model.site_bodyid[s]
    for fb in foot_body:
        if model.body_parentid[fb] == b and np.allclose(model.site_pos[s], model.body_pos[fb], atol=1e-6):
            return True
    return False


def _metrics(plan: Plan, ref: Reference, log: dict, touchdowns: list, dt: float, contact: Contact, feet_idx,
             odd_first=False, landings=()) -> dict:
    """The replay's figures (the module's docstring); ``landings``: the times of a skip's
    touchdowns within its steps, whose impacts the ground force's RMS leaves out as it does the
    steps'."""
    nan = float("nan")
    done = len(touchdowns) - 1
    out = {"settled_steps": 0}
    # torque clipping over the whole run
    out["torque_clipping_time_s"] = float(np.sum(log["clip"]) * dt)
    out["torque_clipping_fraction"] = float(np.mean(log["clip"])) if len(log["clip"]) else nan
    # joint angles past the URDF's range (MuJoCo's limits are soft: a stop pressed hard gives way a little)
    past = 0.0
    if plan.joint_limits and len(log["q"]):
        lo, hi = np.array(plan.joint_limits, float).T
        q = log["q"][:, 3:]
        past = float(max(0.0, np.max(lo - q), np.max(q - hi)))
    out["joint_limit_excess_rad"] = past
    if done < 2:
        keys = ("settled_speed_m_s", "settled_step_time_s", "joint_rms_error_rad", "max_friction_ratio",
                "pitch_rms_error_rad", "pitch_max_error_rad", "torque_clipping_fraction_settled",
                "max_foot_slip_m", "grf_rms_error_x_N", "grf_rms_error_z_N", "landing_impulse_excess_Ns")
        out.update({k: nan for k in keys})
        out["energy_per_metre"] = {}
        return out
    a = done // 2
    ta, xa, ia = touchdowns[a]
    tb, xb, ib = touchdowns[done]
    sl = slice(ia, ib)
    out["settled_steps"] = done - a
    out["settled_from_step"] = a
    dist = xb - xa
    out["settled_speed_m_s"] = dist / (tb - ta)
    out["settled_step_time_s"] = (tb - ta) / (done - a)
    out["settled_step_length_m"] = dist / (done - a)
    step_times = np.diff([td[0] for td in touchdowns])
    out["step_times_s"] = [float(s) for s in step_times]
    st = step_times[a:done]
    tol = CYCLE_TOL * plan.T
    d1 = np.abs(np.diff(st)).max() if len(st) > 1 else np.inf
    d2 = np.abs(st[2:] - st[:-2]).max() if len(st) > 2 else np.inf
    out["settled_step_time_range_s"] = float(st.max() - st.min())
    # the settled motion repeats every step (1), every two steps (2: a limp), or neither (0)
    out["cycle_steps"] = 1 if d1 < tol else 2 if d2 < tol else 0
    err = log["q"][sl, 3:] - log["q_ref"][sl]
    out["joint_rms_error_rad"] = float(np.sqrt(np.mean(err**2)))
    out["joint_rms_error_per_joint_rad"] = {j: float(np.sqrt(np.mean(err[:, c] ** 2)))
                                            for c, j in enumerate(plan.joints)}
    # posture: the torso's pitch against the plan's at the same phase
    perr = log["q"][sl, 2] - plan.pitch_at_phases(log["p"][sl])
    out["pitch_rms_error_rad"] = float(np.sqrt(np.mean(perr**2)))
    out["pitch_max_error_rad"] = float(np.max(np.abs(perr)))
    # torque saturation over the settled steps
    out["torque_clipping_fraction_settled"] = float(np.mean(log["clip"][sl]))
    # energy per metre over the settled steps
    # joint power over physics step k: the held torque times the mean of the velocities at both ends
    # (closes MuJoCo's energy balance in flight far better than either end alone)
    tau, om = log["tau"][sl].T, 0.5 * (log["v"][sl, 3:] + log["v_next"][sl, 3:]).T
    costs = all_costs(plan.joule, plan.regeneration, plan.losses)
    planned = plan.energy_per_metre_plan()
    e = {}
    for name in ENERGIES:
        if name not in planned or (name == "battery" and len(plan.losses) != len(plan.joints)):
            continue            # (battery: where the solution has the drives' losses)
        sim = float(np.sum(costs[name].integrand(tau, om)) * dt / dist)
        pl = planned.get(name, nan)
        e[name] = {"sim_J_per_m": sim, "plan_J_per_m": pl, "ratio": sim / pl if pl else nan}
    out["energy_per_metre"] = e
    # ground force: total on both feet vs the plan at the same phase
    ftot = log["f"][sl].sum(axis=1)          # (N, 2): fx, fz
    t = log["t"][sl]
    tds = np.sort(np.array([td[0] for td in touchdowns[a:done + 1]]
                           + [h for h in landings if touchdowns[a][0] <= h < touchdowns[done][0]]))
    since = t - tds[np.clip(np.searchsorted(tds, t, side="right") - 1, 0, len(tds) - 1)]
    rows = ref.at_phases(log["p"][sl])
    pfx, pfz = rows[:, -2], rows[:, -1]
    flight_plan = plan.in_flight(ref, log["p"][sl])
    pfx = np.where(flight_plan, 0.0, pfx)
    pfz = np.where(flight_plan, 0.0, pfz)
    away = since > IMPACT_WINDOW
    out["grf_rms_error_x_N"] = float(np.sqrt(np.mean((ftot[away, 0] - pfx[away]) ** 2)))
    out["grf_rms_error_z_N"] = float(np.sqrt(np.mean((ftot[away, 1] - pfz[away]) ** 2)))
    out["grf_peak_z_N"] = {"sim": float(ftot[away, 1].max()), "plan": float(pfz.max())}
    imp = []
    for k in range(a + 1, done + 1):
        i0 = touchdowns[k][2]
        w = slice(max(i0 - 1, 0), i0 + int(IMPACT_WINDOW / dt))
        rr = ref.at_phases(log["p"][w])
        imp.append(float(np.sum(log["f"][w].sum(axis=1)[:, 1] - rr[:, -1]) * dt))
    out["landing_impulse_excess_Ns"] = float(np.mean(imp)) if imp else nan
    out["landing_impulse_plan_Ns"] = plan.landing_impulse
    # friction ratio and slip per foot, in contact
    fr, slip = 0.0, 0.0
    r = contact.foot_radius
    for fi in feet_idx.values():
        f = log["f"][sl, fi]
        inc = f[:, 1] > 1.0
        if np.any(inc):
            fr = max(fr, float(np.max(np.abs(f[inc, 0]) / f[inc, 1])))
        # contiguous stance intervals of this foot
        c = log["f"][sl, fi, 1] > 0
        edges = np.flatnonzero(np.diff(np.concatenate([[0], c.astype(int), [0]])))
        for s0, s1 in zip(edges[::2], edges[1::2]):
            if s1 - s0 < 10:
                continue
            fx = log["foot"][sl][s0:s1, fi]
            slip = max(slip, stance_slip(fx, r, plan.sole))
    out["max_friction_ratio"] = fr
    out["max_friction_ratio_plan"] = plan.friction_use_plan()
    out["mu"] = plan.mu
    out["max_foot_slip_m"] = slip
    return out
