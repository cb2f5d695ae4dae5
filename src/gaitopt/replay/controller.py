"""Feedforward plus joint PD tracking of a solved step, as a robot could run it.

The reference is the solved step of ``trajectory.csv``, indexed by a **phase
variable** rather than by time (the default, ``mode="phase"``)::

    p = base_x − x of the current stance foot       (plan: p(t) = base_x(t), foot at 0)
    t*(p) = the plan's time at which base_x = p     (base_x is monotonic in the plan)
    τ = τ_ff(t*) + Kp (q_ref(t*) − q) + Kd (v_ref(t*)·ẋ/ẋ_ref(t*) − v)

The legs swap at the actual touchdown (the simulator tells the controller);
on odd steps every joint follows its mirror joint's reference (a hop has no
odd steps: it lands the foot it stood on).  The velocity
reference is scaled by the actual over the planned forward speed, so a gait
that runs a bit slower is not braked by the D term.  Beyond the plan's last
phase (a late touchdown) the reference continues linearly for 10 % of the
step (so that the step map is smooth at the orbit, whose touchdown is
exactly at the last phase), then holds.

Negative controls use the same tables: ``mode="clock"`` indexes them by time
(t mod T, legs swapped every T), ``mode="open-loop"`` applies τ_ff(t) only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

MODES = ("phase", "clock", "open-loop")
EXTEND = 0.1   # the reference continues linearly for 10 % of the step beyond both ends, then holds


def _hermite(tq, t, y, dy):
    """Cubic Hermite interpolation of samples (t, y, dy/dt) at tq (inside [t0, t1])."""
    i = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, len(t) - 2)
    h = t[i + 1] - t[i]
    s = (tq - t[i]) / h
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * y[i] + h10 * h * dy[i] + h01 * y[i + 1] + h11 * h * dy[i + 1]


def _channel(tq, t, y, dy):
    """A reference channel at times tq: Hermite with its derivative dy (linear if None),
    continued linearly (with the end derivative) outside [t0, t1]."""
    inside = np.clip(tq, t[0], t[-1])
    if dy is None:
        out = np.interp(inside, t, y)
        d0, d1 = (y[1] - y[0]) / (t[1] - t[0]), (y[-1] - y[-2]) / (t[-1] - t[-2])
    else:
        out = _hermite(inside, t, y, dy)
        d0, d1 = dy[0], dy[-1]
    out = out + np.where(tq < t[0], (tq - t[0]) * d0, 0.0) + np.where(tq > t[-1], (tq - t[-1]) * d1, 0.0)
    return out


def _extrap(xq, x, y):
    """np.interp with linear extrapolation from the end intervals."""
    out = np.interp(xq, x, y)
    lo, hi = xq < x[0], xq > x[-1]
    out[lo] = y[0] + (xq[lo] - x[0]) * (y[1] - y[0]) / (x[1] - x[0])
    out[hi] = y[-1] + (xq[hi] - x[-1]) * (y[-1] - y[-2]) / (x[-1] - x[-2])
    return out


@dataclass(frozen=True)
class Gains:
    """Joint PD gains: N m/rad and N m s/rad, hips and knees."""

    kp_hip: float
    kp_knee: float
    kd_hip: float
    kd_knee: float

    def label(self) -> str:
        return f"Kp {self.kp_hip:g}/{self.kp_knee:g}, Kd {self.kd_hip:g}/{self.kd_knee:g}"

    def arrays(self, joints, types=None) -> tuple[np.ndarray, np.ndarray]:
        """Per joint Kp, Kd: knee gains for an actuator type that names a knee or an ankle ("knee",
        "left_knee", "right_ankle", ...; without types, a joint so named), hip gains for every
        other joint.  An ankle carries a light foot: the hip's gains on its small inertia would
        be stiffer than the physics step integrates."""
        knee = np.array([("knee" in t or "ankle" in t) for t in (types if types else joints)])
        kp = np.where(knee, self.kp_knee, self.kp_hip).astype(float)
        kd = np.where(knee, self.kd_knee, self.kd_hip).astype(float)
        return kp, kd


# the small set the replay chooses from (smallest closed-loop spectral radius);
# the middle one is the study's recipe for the default gait
GAIN_SET = (
    Gains(600.0, 300.0, 24.0, 12.0),
    Gains(1500.0, 600.0, 60.0, 25.0),
    Gains(3000.0, 1500.0, 120.0, 60.0),
)


# the set is sized for the Table I robot (60 kg, 0.6 m legs); other robots get it scaled by
# m ℓ² / (60 kg · (0.6 m)²), their mass times the square of their leg length (1 for Table I)
REFERENCE_MASS_KG, REFERENCE_LEG_M = 60.0, 0.6


def gain_scale(total_mass: float, leg_length: float) -> float:
    return float(total_mass * leg_length**2 / (REFERENCE_MASS_KG * REFERENCE_LEG_M**2))


def scaled_gain_set(scale: float, gain_set=None) -> tuple:
    gs = GAIN_SET if gain_set is None else gain_set
    if abs(scale - 1.0) < 1e-9:
        return tuple(gs)
    return tuple(Gains(*(float(f"{scale * x:.3g}") for x in (g.kp_hip, g.kp_knee, g.kd_hip, g.kd_knee)))
                 for g in gs)


class Reference:
    """The solved step as lookup tables in phase p and in time t.

    Columns of a table row: q_ref (n), v_ref (n), τ_ff (n), ẋ_ref, grf_x, grf_z
    (joints in the solution's order, for the solution's stance foot)."""

    def __init__(self, traj: dict, joints, mirror: dict, step_length: float, step_period: float,
                 samples: int = 20000, types=None):
        self.joints = list(joints)
        self.types = list(types) if types else None
        n = self.n = len(self.joints)
        self.S, self.T = float(step_length), float(step_period)
        t = np.asarray(traj["t"], float)
        keep = np.concatenate([[True], np.diff(t) > 0])   # drop the duplicated phase-boundary rows
        t = t[keep]
        cols = ([traj[f"q_{j}"] for j in self.joints] + [traj[f"v_{j}"] for j in self.joints]
                + [traj[f"tau_{j}"] for j in self.joints]
                + [traj["v_base_x"], traj["grf_x"], traj["grf_z"]])
        data = np.array([np.asarray(c, float)[keep] for c in cols]).T
        x = np.asarray(traj["base_x"], float)[keep]
        if np.any(np.diff(x) <= 0):
            back = np.flatnonzero(np.diff(x) <= 0)
            lo, hi = int(back[0]), int(back[-1]) + 1
            raise ConfigError("trajectory.csv", "base_x is not increasing over the step, so it cannot index the "
                              "reference (phase-based tracking needs forward motion): it moves back "
                              f"{1e3 * float(np.max(np.maximum.accumulate(x) - x)):.3g} mm between t = {t[lo]:.4g} "
                              f"and {t[hi]:.4g} s")
        self.t_plan, self.x_plan, self.data_plan = t, x, data
        self.p0, self.p1 = float(x[0]), float(x[-1])
        self.t1 = float(t[-1])
        # Smooth (C¹) reference: cubic Hermite through the samples with the plan's own derivatives
        # (q with v, v with a, base x with its speed), torques and ground force linear (the plan's
        # torques are piecewise linear).  A reference with a kink at every sample makes PD torques
        # with a kink at every sample, which spoils the integration of the rigid model.
        # Both ends are extended linearly by EXTEND of the step: touchdown on the orbit is exactly
        # at the plan's last phase, and a reference held constant there would put a kink in the
        # step map right on the orbit.  Tables are uniform and fine, read by linear interpolation.
        deriv = ([traj.get(f"v_{j}") for j in self.joints] + [traj.get(f"a_{j}") for j in self.joints]
                 + [None] * n + [traj.get("a_base_x"), None, None])
        dv = [None if d is None else np.asarray(d, float)[keep] for d in deriv]
        vx = np.asarray(traj["v_base_x"], float)[keep]
        mp, mt = EXTEND * (self.p1 - self.p0), EXTEND * self.t1
        self.pe0, self.pe1, self.te0, self.te1 = self.p0 - mp, self.p1 + mp, -mt, self.t1 + mt
        tf = np.linspace(0.0, self.t1, 8 * samples + 1)
        xf = _hermite(tf, t, x, vx)
        self._pg = np.linspace(self.pe0, self.pe1, samples)
        tp = _extrap(self._pg, xf, tf)        # the plan's time at each phase (extrapolated linearly)
        self._tg = np.linspace(self.te0, self.te1, samples)
        self.tab_p = np.array([_channel(tp, t, data[:, c], dv[c]) for c in range(data.shape[1])]).T.copy()
        self.tab_t = np.array([_channel(self._tg, t, data[:, c], dv[c]) for c in range(data.shape[1])]).T.copy()
        self._dp = (self.pe1 - self.pe0) / (samples - 1)
        self._dt = (self.te1 - self.te0) / (samples - 1)
        self._nm1 = samples - 1
        # mirror permutation: on odd steps joint i follows plan column perm[i]
        idx = {j: i for i, j in enumerate(self.joints)}
        self.perm_odd = np.array([idx[mirror.get(j, j)] for j in self.joints])
        self.perm_even = np.arange(n)
        self.p_mid = 0.5 * (self.p0 + self.p1)

    @staticmethod
    def _lookup(tab, u, nm1):
        if u <= 0.0:
            return tab[0]
        if u >= nm1:
            return tab[nm1]
        i = int(u)
        f = u - i
        return tab[i] * (1.0 - f) + tab[i + 1] * f

    def at_phase(self, p: float) -> np.ndarray:
        return self._lookup(self.tab_p, (p - self.pe0) / self._dp, self._nm1)

    def at_phases(self, p) -> np.ndarray:
        """:meth:`at_phase` of each of ``p`` (rows; the same numbers, vectorised); a NaN phase
        gives a row of NaN."""
        u = (np.asarray(p, float).ravel() - self.pe0) / self._dp
        tab, nm1 = self.tab_p, self._nm1
        out = np.full((len(u), tab.shape[1]), np.nan)
        lo, hi = u <= 0.0, u >= nm1
        out[lo], out[hi] = tab[0], tab[nm1]
        mid = ~(lo | hi | np.isnan(u))
        i = u[mid].astype(np.int64)
        f = (u[mid] - i)[:, None]
        out[mid] = tab[i] * (1.0 - f) + tab[i + 1] * f
        return out

    def at_time(self, t: float) -> np.ndarray:
        return self._lookup(self.tab_t, (t - self.te0) / self._dt, self._nm1)

    def phase_of_time(self, t) -> np.ndarray:
        return np.interp(t, self.t_plan, self.x_plan)

    def time_of_phase(self, p) -> np.ndarray:
        return np.interp(p, self.x_plan, self.t_plan)


class Controller:
    """τ for the current state.  ``q``, ``v`` in gaitopt's layout
    ``[x, z, pitch, joints…]``; ``odd`` is True on steps whose stance foot is
    the mirror of the solution's; ``p`` the phase (base x − stance-foot x),
    ``t`` the time since the start of the step by the clock (for ``clock``
    and ``open-loop`` modes)."""

    def __init__(self, ref: Reference, gains: Gains, tau_limit, mode: str = "phase", torque_scale: float = 1.0,
                 envelope=None):
        if mode not in MODES:
            raise ConfigError("--controller", f"got {mode!r}; allowed: {', '.join(MODES)}")
        self.ref, self.gains, self.mode = ref, gains, mode
        self.kp, self.kd = gains.arrays(ref.joints, ref.types)
        self.tau_limit = np.asarray(tau_limit, float)
        self.torque_scale = float(torque_scale)
        n = ref.n
        self._sq, self._sv, self._st = slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n)
        self._ivx = 3 * n

        # per leg assignment, the tables with the joint columns already permuted (no fancy
        # indexing in the inner loop); rows are then read as views
        cols = np.arange(ref.tab_p.shape[1])
        odd_cols = cols.copy()
        for blk in range(3):
            odd_cols[blk * n:(blk + 1) * n] = blk * n + ref.perm_odd
        src = ref.tab_p if mode == "phase" else ref.tab_t
        self._tabs = (np.ascontiguousarray(src), np.ascontiguousarray(src[:, odd_cols]))
        if mode == "phase":
            self._x0, self._dx = ref.pe0, ref._dp
        else:
            self._x0, self._dx = ref.te0, ref._dt
        self._nm1 = ref._nm1
        self._lo, self._hi = -self.tau_limit, self.tau_limit
        self._kp_s, self._kd_s = self.kp * self.torque_scale, self.kd * self.torque_scale
        # the drive's envelope at joint speed ω (Plan.drive_envelope): the current through the motor,
        # (τ + τ_f(ω)) / (k_t G), within ±i_peak, and its terminal voltage R i + k_t G ω within ±V
        self.envelope = None
        if envelope is not None and len(envelope):
            kg, R, V, ip, c, b, wc = (np.array(col, float) for col in zip(*envelope))
            if np.isfinite(V).any() or np.isfinite(ip).any():
                self.envelope = dict(kg=kg, R=R, vr=kg * V / R, pk=kg * ip, c=c, b=b, wc=wc,
                                     friction=bool(np.any(c != 0)))

    def limits(self, w):
        """(lower, upper) torque bounds at joint speeds w: the static limit and the drive's envelope.
        Where the back-EMF exceeds the supply the two cross (lower > upper), and the clip in
        :meth:`torque` applies the upper one: the braking torque the drive cannot avoid."""
        e = self.envelope
        if e is None:
            return self._lo, self._hi
        if e["friction"]:     # libm's tanh, as the compiled loop's (loop.c)
            tf = e["c"] * np.array([math.tanh(x) for x in w / e["wc"]]) + e["b"] * w
        else:
            tf = e["b"] * w
        base = e["kg"] * (e["kg"] * w) / e["R"]
        hi = np.minimum(e["vr"] - base, e["pk"]) - tf
        lo = np.maximum(-e["vr"] - base, -e["pk"]) - tf
        return np.maximum(self._lo, lo), np.minimum(self._hi, hi)

    def _row(self, p: float, t: float, odd: bool):
        tab = self._tabs[1 if odd else 0]
        u = ((p if self.mode == "phase" else t) - self._x0) / self._dx
        if u <= 0.0:
            return tab[0]
        if u >= self._nm1:
            return tab[self._nm1]
        i = int(u)
        f = u - i
        return tab[i] * (1.0 - f) + tab[i + 1] * f

    def reference(self, p: float, t: float, odd: bool):
        """(q_ref, v_ref (not speed-scaled), τ_ff, ẋ_ref) for the actual joints."""
        row = self._row(p, t, odd)
        return row[self._sq], row[self._sv], row[self._st], row[self._ivx]

    def torque(self, q, v, p: float, t: float, odd: bool):
        """(τ applied (clipped at the static limit and the drive's envelope), τ before clipping, q_ref)."""
        row = self._row(p, t, odd)
        q_ref, tau_ff = row[self._sq], row[self._st]
        if self.mode == "open-loop":
            tau = tau_ff * self.torque_scale
        else:
            v_ref = row[self._sv]
            if self.mode == "phase":
                v_ref = v_ref * (v[0] / row[self._ivx])
            tau = tau_ff * self.torque_scale + self._kp_s * (q_ref - q[3:]) + self._kd_s * (v_ref - v[3:])
        lo, hi = self.limits(v[3:]) if self.envelope is not None else (self._lo, self._hi)
        return np.minimum(np.maximum(tau, lo), hi), tau, q_ref
