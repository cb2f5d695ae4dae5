"""Stability of the closed-loop gait: Floquet multipliers of the step-to-step
(Poincaré) map of gaitopt's own rigid model under the replay's controller.

The rigid model is :class:`gaitopt.models.dynamics.PlanarDynamics` built from
the solution's URDF and its drives' reflected rotor inertia: stance with the stance foot pinned (eq. 8), lift-off
when the normal force the pinned foot needs becomes negative (checked from
half the planned stance on), flight, touchdown when the swing foot (a hop's
stance foot) reaches z = 0 going down, the perfectly inelastic impact map (eq. 50), then the leg
swap K (a hop: none) and the shift that puts the new stance foot back at the origin.
Torques come from the same :class:`.controller.Controller` as in MuJoCo
(with the same torque clipping).  Integration: RK4 with a fixed step ``h``;
events are located inside a step by secant iterations on the step fraction,
so that the map is smooth in its argument.  The step is h = 5e-4 s, smaller
where the PD is stiff for the robot's joint inertias (h·max(Kd/I, √(Kp/I)) ≤ 0.2).

**Section coordinates.**  The map acts on the state just after a touchdown,
expressed in the new stance foot's frame.  Of the 2·7 planar coordinates,
four are removed:

- base x and z: fixed by the stance foot at the origin; this removes the
  x-translation invariance (x) and the section condition (z: the landing
  foot is on the ground, the time-like direction of the flow);
- base ẋ and ż: fixed by the pinned stance foot after the impact, J v⁺ = 0.

What remains, ``(pitch, joint angles, pitch rate, joint rates)``, ten
numbers for the five-link biped, is the argument of the map.  Its Jacobian
at the fixed point (found by chord-Newton from the plan's initial state)
comes from forward differences (1e-6), and its eigenvalues are the Floquet
multipliers.  With the default RK4 step h = 5e-4 s the largest multiplier
of the default gait is within about 0.01 of its h → 0 value (h = 1e-3,
5e-4, 2.5e-4 s give 0.81, 0.84, 0.85 for Kp 1500/600 at the plan's state:
the piecewise-linear feedforward torques limit RK4's order).
The gait is stable (locally, for this controller) when all lie inside the
unit circle.

The open-loop map applies τ_ff(t) by the clock restarted at each touchdown;
its multipliers show how unstable the bare optimal gait is.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as cs
import numpy as np

from ..errors import GaitoptError
from ..models.dynamics import planar_dynamics
from ..transcription.jit import Compile, compiler
from .controller import GAIN_SET, Controller, Gains
from .simulate import Plan, other_foot


BLOCK = 16   # RK4 steps per casadi call


class _Bound:
    """A casadi Function called through its buffers: the arrays are bound once (the last
    ``fixed`` inputs, the reference tables, are never copied again); a call copies the other
    inputs in and returns the outputs' arrays (overwritten by the next call)."""

    def __init__(self, fn: cs.Function, fixed: list[np.ndarray]):
        self.fn = fn
        self.ins = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.outs = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        k = fn.n_in() - len(fixed)
        for a, v in zip(self.ins[k:], fixed):
            a[:] = v
        self._buf, self._run = fn.buffer()
        for i, a in enumerate(self.ins):
            self._buf.set_arg(i, memoryview(a))
        for i, a in enumerate(self.outs):
            self._buf.set_res(i, memoryview(a))

    def __call__(self, *args):
        for a, v in zip(self.ins, args):
            a[:] = v
        self._run()
        return self.outs


class StepFailed(GaitoptError):
    """The rigid model did not complete a step (no lift-off or no touchdown)."""


@dataclass
class FloquetResult:
    gains: Gains | None          # None: open loop
    multipliers: np.ndarray      # complex, sorted by decreasing magnitude
    spectral_radius: float
    fixed_point_residual: float  # |P(z*) − z*| at the point linearised about
    newton_iterations: int
    step_time_s: float           # of the fixed-point step

    def as_dict(self) -> dict:
        return {"gains": None if self.gains is None else self.gains.__dict__,
                "label": "open loop" if self.gains is None else self.gains.label(),
                "multipliers": [[float(z.real), float(z.imag)] for z in self.multipliers],
                "multiplier_magnitudes": [float(abs(z)) for z in self.multipliers],
                "spectral_radius": float(self.spectral_radius), "stable": bool(self.spectral_radius < 1),
                "fixed_point_residual": float(self.fixed_point_residual),
                "newton_iterations": self.newton_iterations, "step_time_s": self.step_time_s}


class RigidStepMap:
    """The closed-loop (or open-loop) step map of the rigid model."""

    def __init__(self, plan: Plan, h: float = 5e-4):
        self.plan, self.h = plan, float(h)
        self.stance = plan.stance_foot
        self.swing = plan.landing_foot          # the foot that lands (a hop's: the stance foot)
        self.dyn = planar_dynamics(plan.urdf, tuple(plan.joints), (self.stance, plan.other or other_foot(self.stance)),
                                   plan.gravity, plan.armature, plan.springs)
        self.ref = plan.reference()
        nq = self.nq = self.dyn.nq
        n = len(plan.joints)
        K = np.zeros((nq, nq))          # the leg swap (the identity in a hop: Reference.perm_odd)
        K[:3, :3] = np.eye(3)
        K[3 + np.arange(n), 3 + self.ref.perm_odd] = 1.0
        self.K = K
        self._build_casadi(n)
        self.t_lo = plan.alpha * plan.T

    # ---------------------------------------------------------- coordinates
    def full_state(self, z):
        """Section coordinates → (q, v) with the stance foot at the origin, at rest."""
        z = np.asarray(z, float)
        m = self.nq - 2
        q = np.concatenate([[0.0, 0.0], z[:m]])
        q[:2] = -np.array(self.dyn.point_pos[self.stance](q)).ravel()
        J = np.array(self.dyn.point_jac[self.stance](q))
        v = np.concatenate([[0.0, 0.0], z[m:]])
        v[:2] = -J[:, 2:] @ v[2:]
        return q, v

    def section(self, q, v):
        return np.concatenate([q[2:], v[2:]])

    def plan_point(self):
        q, v = self.plan.initial_state()
        return self.section(q, v)

    # ---------------------------------------------------------- integration
    def _build_casadi(self, n: int) -> None:
        """RK4 steps of the closed loop (stance, flight) as casadi Functions:
        (y, t, h, params, tables…) → (y⁺, guard(y⁺)).  params = [Kp (n), Kd (n),
        phase flag, PD flag, torque scale]; the controller is
        :class:`.controller.Controller` written in casadi (the same tables, read by casadi's
        linear interpolant: their grids and values are inputs, bound once, so the compiled
        code depends on the robot and the tables' sizes only, not on the gait).  Compiled
        (transcription/jit.py: the same numbers as the virtual machine, to the bit) and called
        through casadi's buffers: a block of BLOCK steps 1.7 -> 0.5 ms."""
        nq, ref = self.nq, self.ref
        rows_p, rows_t, cols = ref.tab_p.shape[0], ref.tab_t.shape[0], ref.tab_p.shape[1]
        tp = cs.interpolant("ref_p", "linear", [rows_p], cols)
        tt = cs.interpolant("ref_t", "linear", [rows_t], cols)
        tabs = [cs.MX.sym("grid_p", rows_p), cs.MX.sym("tab_p", rows_p * cols),
                cs.MX.sym("grid_t", rows_t), cs.MX.sym("tab_t", rows_t * cols), cs.MX.sym("ends", 4)]
        self._tables = [np.asarray(ref._pg, float), ref.tab_p.ravel(), np.asarray(ref._tg, float),
                        ref.tab_t.ravel(), np.array([ref.pe0, ref.pe1, ref.te0, ref.te1], float)]
        gp, vp, gt, vt, ends = tabs
        y, t, h = cs.MX.sym("y", 2 * nq), cs.MX.sym("t"), cs.MX.sym("h")
        par = cs.MX.sym("par", 2 * n + 3)
        kp, kd, phase, pd, scale = par[:n], par[n:2 * n], par[2 * n], par[2 * n + 1], par[2 * n + 2]
        lim = np.where(np.isfinite(self.plan.tau_limit), self.plan.tau_limit, 1e12)

        def torque(yy, tc):
            q, v = yy[:nq], yy[nq:]
            rp = tp(cs.fmin(cs.fmax(q[0], ends[0]), ends[1]), gp, vp)
            rt = tt(cs.fmin(cs.fmax(tc, ends[2]), ends[3]), gt, vt)
            row = phase * rp + (1 - phase) * rt
            q_ref, v_ref, ff, vx = row[:n], row[n:2 * n], row[2 * n:3 * n], row[3 * n]
            v_ref = v_ref * (phase * v[0] / vx + (1 - phase))
            u = (ff + pd * (kp * (q_ref - q[3:]) + kd * (v_ref - v[3:]))) * scale
            return cs.fmin(cs.fmax(u, -lim), lim)

        ys, us = cs.SX.sym("y", 2 * nq), cs.SX.sym("u", n)

        def rhs_of(stance):
            """(y, τ) → (ẏ, the pinned foot's normal force): the rigid model, SX."""
            q, v = ys[:nq], ys[nq:]
            rhs = cs.mtimes(self.dyn.B, us) - self.dyn.h(q, v)
            M = self.dyn.M(q)
            if stance:
                J, jdv = self.dyn.point_jac[self.stance](q), self.dyn.point_jdotv[self.stance](q, v)
                KKT = cs.vertcat(cs.horzcat(M, -J.T), cs.horzcat(J, cs.SX.zeros(2, 2)))
                sol = cs.solve(KKT, cs.vertcat(rhs, -jdv))
                return cs.Function("rhs_stance", [ys, us], [cs.vertcat(v, sol[:nq]), sol[nq + 1]])
            return cs.Function("rhs_flight", [ys, us], [cs.vertcat(v, cs.solve(M, rhs)), cs.SX(0)])

        self._torque = cs.Function("torque", [y, t, par, *tabs], [torque(y, t)])
        made = []
        for stance in (True, False):
            rhs = rhs_of(stance)

            def acc(yy, tc, rhs=rhs):
                return rhs(yy, torque(yy, tc))
            k1 = acc(y, t)[0]
            k2 = acc(y + h / 2 * k1, t + h / 2)[0]
            k3 = acc(y + h / 2 * k2, t + h / 2)[0]
            k4 = acc(y + h * k3, t + h)[0]
            y1 = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if stance and not self.plan.walking:
                g = acc(y1, t + h)[1]
            else:       # flight, or a walk's single support: the swing foot's height
                g = self.dyn.point_pos[self.swing](y1[:nq])[1]
            f = cs.Function("rk4_stance" if stance else "rk4_flight", [y, t, h, par, *tabs], [y1, g])
            # BLOCK steps in one call: state and time carried from step to step, the guard after each
            yt = cs.MX.sym("yt", 2 * nq + 1)
            cur, Ys, Gs = yt, [], []
            for _ in range(BLOCK):
                y1b, gb = f(cur[:-1], cur[-1], h, par, *tabs)
                cur = cs.vertcat(y1b, cur[-1] + h)
                Ys.append(cur)
                Gs.append(gb)
            blk = cs.Function("block_stance" if stance else "block_flight", [yt, h, par, *tabs],
                              [cs.horzcat(*Ys), cs.horzcat(*Gs)])
            made += [f, blk]
        if compiler() is not None:
            made = Compile(made, "gaitopt_floquet").result()
        self._rk_s, self._block_s, self._rk_f, self._block_f = (_Bound(f, self._tables) for f in made)

    def clone(self) -> "RigidStepMap":
        """The same map with call buffers of its own, for another thread (a call overwrites its
        buffers; casadi releases the GIL while it computes)."""
        import copy

        other = copy.copy(self)
        other._rk_s, other._block_s, other._rk_f, other._block_f = (
            _Bound(b.fn, self._tables) for b in (self._rk_s, self._block_s, self._rk_f, self._block_f))
        return other

    @staticmethod
    def params(ctrl: Controller) -> np.ndarray:
        phase = 1.0 if ctrl.mode == "phase" else 0.0
        pd = 0.0 if ctrl.mode == "open-loop" else 1.0
        return np.concatenate([ctrl.kp, ctrl.kd, [phase, pd, ctrl.torque_scale]])

    def torque(self, q, v, t, ctrl):
        """The casadi controller's torque (for checking it against Controller)."""
        return np.array(self._torque(np.concatenate([q, v]), t, self.params(ctrl), *self._tables)).ravel()

    def _rk4(self, y, t, h, par, stance):
        y1, g = (self._rk_s if stance else self._rk_f)(y, t, h, par)
        return y1.copy(), float(g[0])

    def _locate(self, y, t, g0, g1, par, stance):
        """State at the fraction θ of a step where the guard is zero (secant/regula falsi)."""
        a, ga, b, gb = 0.0, g0, 1.0, g1
        th = a - ga * (b - a) / (gb - ga)
        for _ in range(40):
            yt, gt = self._rk4(y, t, th * self.h, par, stance)
            if abs(gt) < 1e-13:
                break
            if np.sign(gt) == np.sign(ga):
                a, ga = th, gt
            else:
                b, gb = th, gt
            new = a - ga * (b - a) / (gb - ga)
            if abs(new - th) < 1e-15:
                break
            th = new
        yt, _ = self._rk4(y, t, th * self.h, par, stance)
        return yt, t + th * self.h

    def _phase(self, y, t, g0, par, stance: bool):
        """Integrate until the phase's event; returns (y, t) at the event."""
        blk = self._block_s if stance else self._block_f
        tmax = 3 * self.plan.T
        t_on = 0.5 * self.t_lo
        while True:
            Y, G = blk(np.concatenate([y, [t]]), self.h, par)
            Y, G = Y.reshape(-1, BLOCK, order="F").copy(), G.copy()
            for k in range(BLOCK):
                yk, tk, gk = Y[:-1, k], Y[-1, k], G[k]
                if stance and not self.plan.walking:
                    hit = gk < 0 <= g0 and tk > t_on
                else:       # the swing foot reaching the floor (a walk: from half the step on)
                    hit = gk <= 0 < g0 and (not stance or tk > t_on)
                if hit:
                    return self._locate(y, t, g0, gk, par, stance)
                y, t, g0 = yk, tk, gk
            if t > tmax or not np.all(np.isfinite(y)):
                raise StepFailed("no lift-off in the rigid model" if stance and not self.plan.walking
                                 else "no touchdown in the rigid model")

    def step(self, z, ctrl: Controller):
        """One step from section point z: (z', step time)."""
        par = self.params(ctrl)
        q, v = self.full_state(z)
        y = np.concatenate([q, v])
        nq = self.nq
        # stance: lift-off when the pinned foot would have to pull (f_z < 0), from half the planned stance on
        y, t = self._phase(y, 0.0, float(self._rk_s(y, 0.0, 0.0, par)[1][0]), par, True)
        if not self.plan.walking:
            # flight: touchdown of the swing foot
            y, t = self._phase(y, t, float(self.dyn.point_pos[self.swing](y[:nq])[1]), par, False)
        q, v = y[:nq], y[nq:]
        v_plus, _ = self.dyn.impact(q, v, self.swing)
        foot = np.array(self.dyn.point_pos[self.swing](q)).ravel()
        q2 = self.K @ q
        q2[:2] -= foot
        return self.section(q2, self.K @ v_plus), t

    def jacobian(self, z, ctrl, eps: float = 1e-6, P=None):
        """Forward differences of the step map at z (P = the map at z, if known)."""
        P = self.step(z, ctrl)[0] if P is None else P
        cols = []
        for i in range(len(z)):
            e = np.zeros(len(z))
            e[i] = eps
            cols.append((self.step(z + e, ctrl)[0] - P) / eps)
        return np.array(cols).T

    def analyse(self, ctrl: Controller, newton: int = 12, tol: float = 1e-10) -> FloquetResult:
        """Fixed point by Newton from the plan's state (chord steps with the
        last Jacobian, refreshed when a step does not reduce the residual),
        then the multipliers: the eigenvalues of the Jacobian at that point."""
        z = self.plan_point()
        P, T = self.step(z, ctrl)
        A = self.jacobian(z, ctrl, P=P)
        fresh, it = True, 0
        for it in range(1, newton + 1):
            r = P - z
            if np.linalg.norm(r) < tol:
                break
            try:
                zn = z - np.linalg.solve(A - np.eye(len(z)), r)
                Pn, Tn = self.step(zn, ctrl)
                better = np.linalg.norm(Pn - zn) < np.linalg.norm(r)
            except (StepFailed, np.linalg.LinAlgError):
                better = False
            if better:
                z, P, T, fresh = zn, Pn, Tn, False
            elif fresh:
                break                      # a fresh Jacobian did not help either: stop here
            else:
                A, fresh = self.jacobian(z, ctrl, P=P), True
        if not fresh:
            A = self.jacobian(z, ctrl, P=P)
        mult = np.linalg.eigvals(A)
        mult = mult[np.argsort(-np.abs(mult))]
        return FloquetResult(None if ctrl.mode == "open-loop" else ctrl.gains, mult, float(np.max(np.abs(mult))),
                             float(np.linalg.norm(P - z)), it, float(T))


def floquet(plan: Plan, gain_set=GAIN_SET, h: float = 5e-4, open_loop: bool = True,
            workers: int | None = None) -> dict:
    """Multipliers for each gain set and open loop; the chosen gains (the
    smallest spectral radius), and whether any of them stabilises the gait.  The analyses are
    independent: ``workers`` threads (default: one per core, at most one per analysis) make
    them side by side, each with its own copy of the step map; the results are the same as one
    after the other, to the bit."""
    sm = RigidStepMap(plan, h)
    q0, _ = plan.initial_state()
    diag = np.diag(np.array(sm.dyn.M(q0)))[3:]       # joint inertias at the plan's first state

    def step_for(ctrl) -> float:
        """h, or smaller where the PD is stiff for these inertias: h·max(Kd/I, √(Kp/I)) ≤ 0.2."""
        rate = float(np.max(np.maximum(ctrl.kd / diag, np.sqrt(ctrl.kp / diag))))
        return min(h, 0.2 / rate) if rate > 0 else h

    steps = [step_for(Controller(sm.ref, g, plan.tau_limit, "phase")) for g in gain_set]

    def closed(m, g, hg):
        ctrl = Controller(m.ref, g, plan.tau_limit, "phase")
        m.h = hg
        try:
            return dict(m.analyse(ctrl).as_dict(), h_s=m.h)
        except StepFailed as exc:
            return {"gains": g.__dict__, "label": g.label(), "spectral_radius": float("inf"),
                    "stable": False, "error": str(exc)}

    def opened(m):
        ctrl = Controller(m.ref, gain_set[0], plan.tau_limit, "open-loop")
        m.h = h
        try:
            return m.analyse(ctrl).as_dict()
        except StepFailed as exc:
            return {"label": "open loop", "spectral_radius": float("inf"), "stable": False, "error": str(exc)}

    jobs = [lambda m, g=g, hg=hg: closed(m, g, hg) for g, hg in zip(gain_set, steps)] + ([opened] if open_loop else [])
    # the work of an analysis is about its number of RK4 steps, 1/h: the longest begun first
    work = [1.0 / hg for hg in steps] + ([1.0 / h] if open_loop else [])
    done = _side_by_side(sm, jobs, workers, work)
    results = done[:len(gain_set)]
    best = int(np.argmin([r["spectral_radius"] for r in results]))
    out = {"closed_loop": results, "chosen": best, "chosen_gains": results[best]["gains"],
           "stabilised": bool(results[best]["stable"]), "h_s": h,
           "section": "post-touchdown state in the stance-foot frame: (pitch, joints, pitch rate, joint rates); "
                      "removed: base x (translation), base z (section: landing foot on the ground), "
                      "base x and z rates (pinned stance foot after the impact)"}
    if open_loop:
        out["open_loop"] = done[-1]
    return out


def _side_by_side(sm: RigidStepMap, jobs: list, workers: int | None, work: list) -> list:
    """``[job(map) for job in jobs]``, in threads with a map each (``sm`` and its clones),
    the jobs of most ``work`` first."""
    import threading

    from ..solvers.kkt_split import cores

    n = max(1, min(len(jobs), cores() if workers is None else int(workers)))
    if n == 1:
        return [job(sm) for job in jobs]
    maps = [sm] + [sm.clone() for _ in range(n - 1)]
    out, errors, lock = [None] * len(jobs), [], threading.Lock()
    queue = sorted(range(len(jobs)), key=lambda k: -work[k])

    def take_jobs(m):
        while True:
            with lock:
                if not queue or errors:
                    return
                k = queue.pop(0)
            try:
                out[k] = jobs[k](m)
            except BaseException as exc:  # noqa: BLE001 - handed to the calling thread
                with lock:
                    errors.append(exc)
    threads = [threading.Thread(target=take_jobs, args=(m,), daemon=True, name=f"gaitopt-floquet-{i}")
               for i, m in enumerate(maps)]
    for t in threads:
        t.start()
    try:
        for t in threads:
            t.join()
    except BaseException:          # a Ctrl-C while waiting: the threads take no further analysis
        with lock:
            queue.clear()
        raise
    if errors:
        raise errors[0]
    return out
