"""Built-in initial guess: a kinematic running cycle, no user tuning.

The hip moves forward at the mean speed S/T at constant height; the stance
foot stays at the origin; the swing foot travels from behind to its landing
point (S, 0) on a raised arc; the lifted-off foot drifts back and up in
flight.  Joint angles come from two-link inverse kinematics (knee flexed
forward), velocities and accelerations from the closed-form time derivatives
(by finite differences of the smooth curves), torques and contact forces from
a least-squares inverse-dynamics fit.
"""
from __future__ import annotations

import numpy as np

from ..problem.gait import GaitProblem


def _smoothstep(s):
    return s * s * (3 - 2 * s)


def leg_ik(rel: np.ndarray, l1: float, l2: float, pitch: float = 0.0,
           knee_sign: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Hip and knee angles (about +y) putting the foot at ``rel`` = (dx, dz)
    from the hip (rows 0/1, any number of columns), for a leg hanging straight
    down at zero angles.  ``knee_sign`` +1: the shin folds backward (knee > 0),
    −1: forward."""
    dx, dz = rel
    r = np.clip(np.hypot(dx, dz), abs(l1 - l2) + 1e-6, 0.995 * (l1 + l2))
    knee = knee_sign * np.arccos(np.clip((r**2 - l1**2 - l2**2) / (2 * l1 * l2), -1, 1))
    beta = np.arctan2(-dx, -dz)
    gamma = np.arctan2(l2 * np.sin(knee), l1 + l2 * np.cos(knee))
    return beta - gamma - pitch, knee


def _xyz(el) -> tuple[np.ndarray, np.ndarray]:
    o = el.find("origin")
    xyz = np.array([float(v) for v in (o.get("xyz") if o is not None and o.get("xyz") else "0 0 0").split()])
    rpy = np.array([float(v) for v in (o.get("rpy") if o is not None and o.get("rpy") else "0 0 0").split()])
    return xyz, rpy


def two_link_legs(problem: GaitProblem) -> dict | None:
    """Per foot (hip index, knee index, hip offset (x, z) from the base origin,
    l1, l2, axis signs) where every leg is two pitch joints hanging straight
    down at zero angles (no rotated frames); None otherwise."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(problem.urdf)
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    lo, hi = problem.q_bounds
    out = {}
    for foot in problem.contacts:
        chain, link = [], foot
        while link in by_child:
            j = by_child[link]
            chain.append(j)
            link = j.find("parent").get("link")
        chain.reverse()
        act = [i for i, j in enumerate(chain) if j.get("name") in problem.joints]
        if len(act) != 2:
            return None
        offsets, axes = [], []
        for j in chain:
            xyz, rpy = _xyz(j)
            if np.any(np.abs(rpy) > 1e-12):
                return None
            offsets.append(xyz)
        for i in act:
            ax = chain[i].find("axis")
            a = np.array([float(v) for v in (ax.get("xyz") if ax is not None else "1 0 0").split()])
            if abs(abs(a[1]) - 1) > 1e-12 or abs(a[0]) > 1e-12 or abs(a[2]) > 1e-12:
                return None
            axes.append(float(np.sign(a[1])))
        hip = sum(offsets[: act[0] + 1])
        d1 = sum(offsets[act[0] + 1: act[1] + 1])
        d2 = sum(offsets[act[1] + 1:])
        if abs(d1[0]) > 1e-12 or abs(d2[0]) > 1e-12 or d1[2] >= 0 or d2[2] >= 0:
            return None
        ih, ik = (problem.joints.index(chain[i].get("name")) for i in act)
        knee_sign = 1.0 if hi[ik] * axes[1] > 0 or lo[ik] * axes[1] >= 0 else -1.0
        out[foot] = (ih, ik, np.array([hip[0], hip[2]]), -float(d1[2]), -float(d2[2]), axes, knee_sign)
    return out


class TwoLinkIK:
    """Closed-form inverse kinematics of two-link legs (see two_link_legs)."""

    def __init__(self, problem: GaitProblem, legs: dict):
        self.n, self.legs = problem.n_joints, legs

    def __call__(self, base: np.ndarray, targets: dict[str, np.ndarray]) -> np.ndarray:
        th = np.zeros((self.n, base.shape[1]))
        for foot, (ih, ik, hip, l1, l2, axes, ks) in self.legs.items():
            rel = targets[foot] if not hip.any() else targets[foot] - hip[:, None]
            h, k = leg_ik(rel, l1, l2, knee_sign=ks)
            th[ih], th[ik] = axes[0] * h, axes[1] * k
        return th


class FeetIK:
    """Joint angles putting the robot's feet at given offsets (x, z) from the
    base origin, for a given base pose: damped Gauss–Newton on the model's own
    foot kinematics, warm-started along the trajectory (no joint layout
    assumed).  The first solve starts from the middle of the joint limits,
    which picks the knee branch the limits allow (flat feet: from the zero posture, where the feet
    are flat; each step is kept within the joint limits).  A robot model may bring a
    closed form instead (:class:`TwoLinkIK`)."""

    def __init__(self, problem: GaitProblem):
        self.p = problem
        lo, hi = problem.q_bounds
        self.lo, self.hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
        self.seed = 0.5 * (self.lo + self.hi)
        if problem.dyn.soles:     # flat feet: from the zero posture (legs straight, feet flat), within the limits
            self.seed = np.clip(np.zeros_like(self.lo), self.lo, self.hi)
        self.last = None

    def _one(self, base: np.ndarray, targets: dict[str, np.ndarray]) -> np.ndarray:
        if self.last is not None:
            th, _ = self._solve(base, targets, self.last)
        else:                     # the first: from the seed (flat feet: also the limits' middle; the better)
            seeds = [self.seed] + ([0.5 * (self.lo + self.hi)] if self.p.dyn.soles else [])
            th, _ = min((self._solve(base, targets, s) for s in seeds), key=lambda tr: tr[1])
        self.last = th
        return th

    def _solve(self, base: np.ndarray, targets: dict[str, np.ndarray], th0: np.ndarray) -> tuple[np.ndarray, float]:
        """Gauss–Newton from ``th0``: the joint angles and the largest residual left (m)."""
        dyn, nb = self.p.dyn, self.p.nb
        th = th0.copy()
        # a contact's rows from the base origin: its tangential rows (x) from base x, its normal
        # rows (z; a flat foot's heel and toe) from base z
        origin = np.array([base[1] if r in dyn.layout.normal else base[self.p.base.forward]
                           for r in range(dyn.contact_dim)])

        def residual(th):
            q = np.concatenate([base, th])
            return q, np.concatenate([np.array(dyn.contact_pos[f](q)).ravel() - origin - targets[f] for f in targets])
        for _ in range(1000 if self.p.dyn.soles else 100):
            q, r = residual(th)
            if np.max(np.abs(r)) < 1e-13:
                break
            J = np.vstack([np.array(dyn.contact_jac[f](q))[:, nb:] for f in targets])
            if dyn.soles:             # a flat foot's toe height weighs less than its heel's place: a foot the
                w = np.tile([1.0, 1.0, 0.3], len(targets))   # ankle's limits cannot hold flat gets near it
                r, J = w * r, w[:, None] * J
            step = np.linalg.solve(J.T @ J + 1e-10 * np.eye(len(th)), -J.T @ r)
            if self.p.dyn.soles:      # flat feet: steps of at most 0.2 rad, within the joint limits
                step *= min(1.0, 0.2 / max(float(np.max(np.abs(step))), 1e-300))
                th = np.clip(th + step, self.lo, self.hi)
            else:
                th = th + step
        return th, float(np.max(np.abs(residual(th)[1])))

    def __call__(self, base: np.ndarray, targets: dict[str, np.ndarray]) -> np.ndarray:
        """base (nb, n), targets foot → (2, n) offsets (x, z) of its contact from the base origin (a
        flat foot's heel, its toe at the heel's height); returns (n_joints, n)."""
        dim = self.p.dyn.contact_dim
        if dim == 3:          # a flat foot: the toe's z row the heel's
            targets = {f: np.vstack([v[0], v[1], v[1]]) for f, v in targets.items()}
        return np.column_stack([self._one(base[:, j], {f: v[:, j] for f, v in targets.items()})
                                for j in range(base.shape[1])])


def _reach(problem: GaitProblem) -> tuple[float, float]:
    """Leg length (base to foot, straight legs; a flat foot's: to its heel) and the foot's x offset at
    zero joint angles."""
    q = np.zeros(problem.nq)
    p = np.array(problem.dyn.contact_pos[problem.stance_foot](q)).ravel()
    return float(-p[1]), float(p[0])


def initial_guess(problem: GaitProblem, alpha: float | None = None, mesh: dict | None = None) -> dict:
    """Guess for every phase on its collocation points (2N+1 per phase; on
    ``mesh[phase]``'s knots and interval centres where given, else uniform).

    Returns ``{"alpha": α, "impulse": Λ, PHASE: {...}, ...}`` with per phase
    arrays ``t, q, v, a, tau, f`` (columns = points).  A 3-D problem starts from its sagittal
    problem's guess (:func:`embedded_guess`)."""
    if problem.three_d:
        return embedded_guess(problem, alpha, mesh)
    cfg = problem.config
    g = cfg.gait
    sched = problem.schedule
    S, T = g.step_length, g.step_period
    if sched.alpha_fixed is not None:
        alpha = sched.alpha_fixed
    elif alpha is None:
        # a run's stance half the step; a walk's double support a fifth of it
        alpha = float(np.clip(0.8 if sched.kind == "walk" else 0.5, *sched.alpha_bounds))
    reach_alpha = 1.0 if sched.kind == "walk" else alpha    # a walk's stance foot is down the whole step
    L, _ = _reach(problem)
    speed = S / T
    half = 0.5 * reach_alpha * S                # hip–foot offset at touchdown
    footholds = None
    if not sched.mirrors or sched.touchdown_transitions():   # a hop, a skip: feet from their footholds
        footholds = Footholds(sched, alpha, S, T)
        half = 0.5 * speed * footholds.first_stance_duration
    height = np.sqrt(max(L**2 * 0.92**2 - half**2, (0.5 * L) ** 2))
    back = half + 0.5 * (1 - reach_alpha) * S   # how far behind the hip the free foot ends
    stance, swing = problem.stance_foot, problem.swing_foot
    tc = reach_alpha * T                        # end of the first stance
    t_lo = sched.swing_start(alpha) * T         # the landing foot's lift-off (after a double support)
    x_lo = -back - speed * t_lo                 # its offset from the hip there

    def hip(t):
        return -half + speed * t

    out = {"alpha": alpha}
    legs = two_link_legs(problem) if not problem.dyn.soles else None   # flat feet: FeetIK holds them flat
    ik = TwoLinkIK(problem, legs) if legs else FeetIK(problem)
    starts = sched.starts(alpha)
    for ip, ph in enumerate(problem.phases):
        t0 = starts[ip] * T
        m = None if mesh is None else np.asarray(mesh[ph.name], float)
        uniform = m is None or np.allclose(np.diff(m), 1.0 / (len(m) - 1), rtol=0, atol=1e-14)
        n = 2 * (ph.intervals if m is None else len(m) - 1) + 1
        if uniform:
            t = np.linspace(t0, t0 + ph.fraction(alpha) * T, n)
        else:
            frac = np.empty(n)
            frac[0::2], frac[1::2] = m, (m[:-1] + m[1:]) / 2
            t = t0 + frac * ph.fraction(alpha) * T
        hx = hip(t)
        if footholds is not None:
            first, second = (footholds.target(foot, t, hip, height, back) for foot in (stance, swing))
        else:
            # first stance foot (offsets from the hip): pinned at 0 while in contact, then drifts back and up
            if stance in ph.contacts:
                first = np.vstack([-hx, -height * np.ones(n)])
            else:
                s = (t - tc) / (T - tc)
                first = np.vstack([-half - (back - half) * _smoothstep(s),
                                   -height + 0.04 * np.sin(0.5 * np.pi * s)])
            # landing foot: from `back` behind the hip (at its lift-off) to `half` ahead, over a raised
            # arc; pinned at (−S, 0) in a double support
            if swing in ph.contacts:
                second = np.vstack([-S - hx, -height * np.ones(n)])
            else:
                s = (t - t_lo) / (T - t_lo)
                second = np.vstack([x_lo + (half - x_lo) * _smoothstep(s),
                                    -height + 0.04 + 0.12 * np.sin(np.pi * s) - 0.04 * s])
        base = np.zeros((problem.nb, n))
        base[problem.base.forward] = hx
        base[1] = height * np.ones(n)
        q = np.vstack([base, ik(base, {stance: first, swing: second})])
        dt = t[1] - t[0] if uniform else t       # spacing, or the point times of a graded mesh
        v = np.gradient(q, dt, axis=1, edge_order=2)
        a = np.gradient(v, dt, axis=1, edge_order=2)
        tau, f = _fit_torques(problem, q, v, a, ph.contacts)
        out[ph.name] = {"t": t, "q": q, "v": v, "a": a, "tau": tau, "f": f}
    if footholds is not None:         # each phase's state continuous; a touchdown's velocity jump is the solver's
        for prev, ph in zip(problem.phases, problem.phases[1:]):
            out[ph.name]["q"][:, 0] = out[prev.name]["q"][:, -1]
    lay = problem.dyn.layout
    imp = np.zeros(lay.dim)
    imp[list(lay.normal)] = problem.dyn.total_mass * 0.5 / len(lay.normal)
    out["impulse"] = imp
    return out


class Footholds:
    """Where each foot is over a step with touchdowns of its own (a hop, a skip): pinned at a
    foothold while a phase pins it (the first stance foot at the origin, a foot kept from the last
    touchdown at (−S, 0), a foot landing within the step below the hip's mean position while it is
    down), between two footholds on a raised arc, before the step's touchdown on its way to (S, 0),
    after its last lift-off drifting back behind the hip, and a foot never down (a hop's other leg)
    carried under the hip."""

    def __init__(self, sched, alpha: float, S: float, T: float):
        starts = [a * T for a in sched.starts(alpha)] + [T]
        self.T, self.speed = T, S / T
        self.runs: dict[str, list[list[float]]] = {}       # foot → [t_down, t_up, x] (x None: set below)
        for ip, ph in enumerate(sched.phases):
            for foot in ph.contacts:
                runs = self.runs.setdefault(foot, [])
                if runs and runs[-1][1] == starts[ip]:
                    runs[-1][1] = starts[ip + 1]
                else:
                    runs.append([starts[ip], starts[ip + 1], None])
        stance = sched.phases[0].contacts[0]
        self.first_stance_duration = self.runs[stance][0][1]
        self.S, self.stance, self.landing = S, stance, sched.landing
        self.runs.setdefault(sched.landing, []).append([T, T, S])       # the step's touchdown at (S, 0)

    def _x(self, foot: str, run: list, hip) -> float:
        if run[2] is None:
            run[2] = 0.0 if run[0] == 0 and foot == self.stance else -self.S if run[0] == 0 else \
                float(hip(0.5 * (run[0] + run[1])))
        return run[2]

    def target(self, foot: str, t: np.ndarray, hip, height: float, back: float) -> np.ndarray:
        """The foot's offset (x, z) from the hip at times ``t`` (one array)."""
        hx = hip(t)
        out = np.vstack([np.zeros_like(t), -height * np.ones_like(t)])
        runs = self.runs.get(foot, [])
        for j, t_ in enumerate(t):
            down = [r for r in runs if r[0] <= t_ <= r[1] and r[0] < r[1]]
            if down:
                out[0, j] = self._x(foot, down[0], hip) - hx[j]
                continue
            before = [r for r in runs if r[1] <= t_ and r[0] < r[1]]
            after = [r for r in runs if r[0] >= t_]
            if before and after:              # between two footholds
                a, b = before[-1], after[0]
                u = (t_ - a[1]) / max(b[0] - a[1], 1e-9)
                x = self._x(foot, a, hip) + (self._x(foot, b, hip) - self._x(foot, a, hip)) * _smoothstep(u)
                out[:, j] = [x - hx[j], -height + (0.12 if b[0] == self.T else 0.08) * np.sin(np.pi * u)]
            elif before:                      # after its last lift-off: drifts back and up
                a = before[-1]
                u = (t_ - a[1]) / max(self.T - a[1], 1e-9)
                x0 = self._x(foot, a, hip) - float(hip(a[1]))
                out[:, j] = [x0 + (-back - x0) * _smoothstep(u), -height + 0.04 * np.sin(0.5 * np.pi * u)]
            elif after:                       # free from the start: from behind the hip
                b = after[0]
                u = t_ / max(b[0], 1e-9)
                x0 = float(hip(0.0)) - back
                x = x0 + (self._x(foot, b, hip) - x0) * _smoothstep(u)
                out[:, j] = [x - hx[j], -height + 0.04 + 0.12 * np.sin(np.pi * u) - 0.04 * u]
            else:                             # never down: carried under the hip
                out[:, j] = [0.0, -0.75 * height]
        return out


def _fit_torques(problem: GaitProblem, q, v, a, contacts):
    """Least-squares τ (and contact forces, contact_dim rows per pinned contact) for M a + h = B τ + Jᵀ f."""
    dyn = problem.dyn
    contacts = (contacts,) if isinstance(contacts, str) else tuple(contacts or ())
    n, nq, N = dyn.n_joints, q.shape[0], q.shape[1]
    tau = np.zeros((n, N))
    f = np.zeros((dyn.contact_dim * max(len(contacts), 1), N))
    # M, h and J at every point in one call each (mapped: the same numbers as point by point)
    Ms = np.array(dyn.M.map(N)(q))
    hs = np.array(dyn.h.map(N)(q, v))
    Js = [np.array(dyn.contact_jac[c].map(N)(q)) for c in contacts]
    for j in range(N):
        lhs = np.ascontiguousarray(Ms[:, j * nq:(j + 1) * nq]) @ a[:, j] + hs[:, j]
        A = np.hstack([dyn.B] + [np.ascontiguousarray(J[:, j * nq:(j + 1) * nq]).T for J in Js])
        sol = np.linalg.lstsq(A, lhs, rcond=None)[0]
        tau[:, j] = sol[:n]
        if contacts:
            f[:, j] = sol[n:]
    lim = problem.tau_limit
    tau = np.clip(tau, -0.9 * lim[:, None], 0.9 * lim[:, None])
    for r in dyn.layout.normal:           # each normal row at least 1 N
        f[r::dyn.contact_dim] = np.maximum(f[r::dyn.contact_dim], 1.0)
    return tau, f


def sagittal_problem(problem: GaitProblem) -> GaitProblem:
    """The planar problem of a 3-D one: the same robot, gait and limits with ``robot.base`` planar
    (its pitch joints actuated, every other joint locked at 0)."""
    import dataclasses

    from ..problem.robot import pitch_joints

    cfg, rb = problem.config, problem.robot
    robot = dataclasses.replace(cfg.robot, base="planar")
    if cfg.robot.urdf:
        pitch = set(pitch_joints(rb.urdf, rb.joints))
        robot = dataclasses.replace(
            robot, lock={**cfg.robot.lock, **{j: 0.0 for j in rb.joints if j not in pitch}},
            joint_types={j: t for j, t in cfg.robot.joint_types.items() if j in pitch})
    gait = dataclasses.replace(cfg.gait, step_width=None)
    return GaitProblem(dataclasses.replace(cfg, robot=robot, gait=gait), problem.base_dir)


def embed(problem: GaitProblem, planar: GaitProblem, raw: dict) -> dict:
    """A planar guess or solution ``raw`` of ``planar`` as one of the 3-D ``problem``: the base's
    x, z, pitch and the pitch joints by name, y so that the stance foot is at the origin
    (lateral 0), roll, yaw and the other joints 0; the torques and contact forces refitted to
    the 3-D dynamics (least squares), the impulse (x, 0, z), the step width the feet's at the
    zero posture."""
    from . import lateral

    rows = {f"base_{c}": i for i, c in enumerate(problem.base.coordinates)}
    rows.update({j: problem.nb + i for i, j in enumerate(problem.joints)})
    source = [f"base_{c}" for c in planar.base.coordinates] + list(planar.joints)
    y0 = -float(np.array(problem.dyn.point_pos[problem.stance_foot](np.zeros(problem.nq))).ravel()[1])
    out = {k: v for k, v in raw.items() if not isinstance(v, dict)}
    for ph in problem.phases:
        src = raw[ph.name]
        n = np.asarray(src["q"]).shape[1]
        q, v, a = (np.zeros((problem.nq, n)) for _ in range(3))
        for i, name in enumerate(source):
            q[rows[name]], v[rows[name]], a[rows[name]] = (np.asarray(src[k], float)[i] for k in ("q", "v", "a"))
        q[rows["base_y"]] = y0
        tau, f = _fit_torques(problem, q, v, a, ph.contacts)
        out[ph.name] = {"t": np.asarray(src["t"], float), "q": q, "v": v, "a": a, "tau": tau, "f": f}
    imp = np.asarray(raw["impulse"], float).ravel()
    pl, lay = planar.dyn.layout, problem.dyn.layout
    out["impulse"] = np.zeros(lay.dim)       # its tangential x and its normal total; y and any moments 0
    out["impulse"][lay.tangent[0]] = imp[pl.tangent[0]]
    out["impulse"][lay.normal[0]] = sum(imp[r] for r in pl.normal)
    out["step_width"] = lateral.natural_width(problem)
    return out


def embedded_guess(problem: GaitProblem, alpha: float | None = None, mesh: dict | None = None) -> dict:
    """The 3-D problem's guess: its sagittal problem's (:func:`sagittal_problem`), embedded."""
    planar = sagittal_problem(problem)
    return embed(problem, planar, initial_guess(planar, alpha, mesh))
