"""The closed-loop step-to-step (Poincaré) map measured in MuJoCo itself, and its multipliers.

The section is the landing: the swing foot's sphere reaching the floor (its centre at z = 0),
just before the contact acts.  A section point is the state there in the landing foot's frame,
without base x (the translation invariance) and base z (fixed by the landing foot's height):

    z = (pitch, joint angles, base ẋ, ż, pitch rate, joint rates)

for the plan's stance foot landing (odd steps are mirrored onto it with the mirror map K).  One
application of the map starts MuJoCo at that state, runs the replay's controller (the compiled
loop of simulate.py) through the stance and the flight, and reads the next landing's state,
interpolated between the two physics steps that bracket the swing foot reaching z = 0 (the
motion between them is free flight, so the interpolation error is O(a·dt²), far below the
finite differences' step).

The point linearised about is the map's fixed point: approached from the replay's own last even
landing by iterations of the map while they contract, then by Newton steps with a fitted
Jacobian.  Its residual |P(z) − z| is reported; a point whose residual stays above
``RESIDUAL_TOL`` is no fixed point (``at_fixed_point`` false), and the map is then not called
stable, its multipliers there not being those of a period-one orbit.  The Jacobian is a
least-squares fit over antithetic pairs of random perturbations (a central difference in every
direction at once), made ``FITS`` times on independent perturbations; its eigenvalues are the
multipliers, and the spread of the fits' spectral radii is the estimate's uncertainty.
MuJoCo's map is not smooth at the scale of a physics step (the stance foot chatters on the floor
for about 40 ms before lift-off, tens of contacts of one to three physics steps each), so single
finite differences of small steps give eigenvalues that change with the step; the fit over
perturbations of 1e-3 rad and 1e-2 rad/s averages that out.  The pre-impact section has two
more coordinates than the rigid model's post-impact one (ẋ, ż before the impact), so two
multipliers are about zero (the impact removes those directions); the others are to be compared
with the rigid model's.
"""
from __future__ import annotations

import numpy as np

from .controller import Gains
from .mjcf import Contact, build_model, coordinate_map
from .simulate import Plan, other_foot, replay

EPS_ANGLE = 1e-3     # rad: standard deviation of the perturbations of the angles
EPS_RATE = 1e-2      # rad/s or m/s: of the rates
ITERATIONS = 8       # plain iterations of the map towards its fixed point
FITS = 4             # independent least-squares fits: the median spectral radius and the range
NEWTON = 3           # Newton steps where the iterations do not reach the fixed point
RESIDUAL_TOL = 0.05  # |P(z) − z| up to this (the map's noise is about 0.01): z is the fixed point


class MujocoStepMap:
    def __init__(self, plan: Plan, gains: Gains, contact: Contact | None = None):
        import mujoco

        self.plan, self.gains = plan, gains
        self.contact = contact or Contact(mu=plan.mu)
        self.feet = (plan.stance_foot, plan.other or other_foot(plan.stance_foot))
        self.model = build_model(plan.urdf, self.feet, self.contact, plan.gravity)
        self.cmap = coordinate_map(self.model, plan.joints)
        self.data = mujoco.MjData(self.model)
        self.site = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, f) for f in self.feet]
        n = self.n = len(plan.joints)
        self.perm = plan.reference().perm_odd           # the leg swap (the identity in a hop)
        self.land = 1 if plan.swaps else 0              # the landing foot's index in feet
        self.dim = 2 + 2 * n + 2
        self.eps = np.array([EPS_ANGLE] * (1 + n) + [EPS_RATE] * (3 + n))
        self.evaluations = 0

    # ------------------------------------------------------------ coordinates
    def full_state(self, z):
        """Section point → (q, v), the plan's stance foot at the origin on the floor."""
        import mujoco

        n = self.n
        z = np.asarray(z, float)
        q = np.concatenate([[0.0, 0.0], z[:1 + n]])
        v = z[1 + n:].copy()
        d = self.data
        d.qpos[self.cmap.qpos] = q
        mujoco.mj_kinematics(self.model, d)
        foot = d.site_xpos[self.site[0]]
        q[0], q[1] = -foot[0], -foot[2]
        return q, v

    def _section(self, log, row, foot: int):
        """The section point of the landing of ``feet[foot]`` whose contact starts at ``row``
        (rows row − 1 and row bracket its sphere reaching the floor)."""
        a, b = row - 1, row
        za, zb = log["foot_pos"][a, foot, 2], log["foot_pos"][b, foot, 2]
        th = za / (za - zb) if za != zb else 1.0
        q = (1 - th) * log["q"][a] + th * log["q"][b]
        v = (1 - th) * log["v"][a] + th * log["v"][b]
        if foot == 1:       # the mirror foot landed: mirror the joints onto the plan's stance foot
            q = np.concatenate([q[:3], q[3:][self.perm]])
            v = np.concatenate([v[:3], v[3:][self.perm]])
        return np.concatenate([q[2:], v])

    def step(self, z) -> tuple[np.ndarray, float]:
        """(the next section point, the step time) from section point z."""
        q, v = self.full_state(z)
        r = replay(self.plan, 1, self.gains, self.contact, initial=(q, v), max_time=3.0 * self.plan.T)
        self.evaluations += 1
        td = r.touchdowns
        if len(td) < 2 or r.metrics["fell"] or not 1 <= td[1][2] < len(r.log["t"]):
            raise RuntimeError("MuJoCo did not complete the step from this section point")
        row = td[1][2]
        zf = r.log["foot_pos"][row - 1, self.land, 2]
        ta, tb = r.log["t"][row - 1], r.log["t"][row]
        zb = r.log["foot_pos"][row, self.land, 2]
        t_land = ta + (tb - ta) * (zf / (zf - zb) if zf != zb else 1.0)
        return self._section(r.log, row, self.land), float(t_land)

    def fit(self, z, pairs: int, seed: int = 0):
        """The map's Jacobian at z by least squares over ``pairs`` antithetic pairs of random
        perturbations z ± δ (δ_i ~ N(0, eps_i²)): the central difference in every direction at once,
        averaged, which the foot's chatter on the floor at lift-off (a non-smooth map at the scale
        of a physics step) calls for.  Returns (A, the fit's residual RMS over the RMS response)."""
        rng = np.random.default_rng(seed)
        D = rng.normal(size=(pairs, self.dim)) * self.eps
        R = np.array([(self.step(z + d)[0] - self.step(z - d)[0]) / 2 for d in D])
        X, *_ = np.linalg.lstsq(D, R, rcond=None)          # R ≈ D Aᵀ
        resid = R - D @ X
        return X.T, float(np.sqrt(np.mean(resid**2)) / max(np.sqrt(np.mean(R**2)), 1e-300))

    def analyse(self, z0, pairs: int | None = None, fits: int = FITS) -> dict:
        """The multipliers at the map's fixed point, fitted ``fits`` times on independent
        perturbations: the first fit's multipliers, and the spectral radius of each fit (their
        spread is the estimate's uncertainty)."""
        pairs = pairs or 3 * self.dim
        z = np.asarray(z0, float)
        P, T = self.step(z)
        # this map starts each step with the landing foot exactly on the floor; the replay's landings
        # begin up to one physics step's travel into it, so its fixed point is a little off the
        # replay's landing: iterations of the map towards it while they contract
        for _ in range(ITERATIONS):
            Pn, Tn = self.step(P)
            if np.linalg.norm(Pn - P) >= np.linalg.norm(P - z):
                break
            z, P, T = P, Pn, Tn
        # where the iterations do not get there (an unstable or period-doubled orbit): Newton steps
        # with a fitted Jacobian, each kept only when it reduces the residual
        for k in range(NEWTON):
            if np.linalg.norm(P - z) <= RESIDUAL_TOL:
                break
            A, _ = self.fit(z, pairs, 100 + k)
            try:
                zn = z - np.linalg.solve(A - np.eye(self.dim), P - z)
                Pn, Tn = self.step(zn)
            except (RuntimeError, np.linalg.LinAlgError):
                break
            if np.linalg.norm(Pn - zn) >= np.linalg.norm(P - z):
                break
            z, P, T = zn, Pn, Tn
        residual = float(np.linalg.norm(P - z))
        at_fixed_point = residual <= RESIDUAL_TOL
        done = []
        for seed in range(fits):
            A, rel = self.fit(z, pairs, seed)
            mult = np.linalg.eigvals(A)
            done.append((mult[np.argsort(-np.abs(mult))], rel))
        radii = [float(np.abs(m).max()) for m, _ in done]
        mult = done[0][0]
        rho = float(np.median(radii))
        return {"gains": self.gains.__dict__, "label": self.gains.label(),
                "multipliers": [[float(m.real), float(m.imag)] for m in mult],
                "multiplier_magnitudes": [float(abs(m)) for m in mult],
                "spectral_radius": rho, "spectral_radius_range": [min(radii), max(radii)],
                "spectral_radius_per_fit": radii, "stable": bool(at_fixed_point and max(radii) < 1),
                "at_fixed_point": at_fixed_point,
                "fit_residual_rel": [r for _, r in done],
                "fixed_point_residual": residual, "step_time_s": T,
                "map_evaluations": self.evaluations, "perturbation_pairs": pairs, "fits": fits,
                "section": "landing (swing foot sphere reaching the floor, before the contact acts), in the landing "
                           "foot's frame: (pitch, joints, base x and z rates, pitch rate, joint rates); removed: "
                           "base x (translation), base z (the landing foot on the floor)",
                "perturbation_scale": {"angles_rad": EPS_ANGLE, "rates": EPS_RATE}}


def section_from_replay(sm: MujocoStepMap, result) -> np.ndarray | None:
    """The section point of the replay's last landing of the plan's stance foot (an even step)."""
    td = result.touchdowns
    ks = [k for k in range(2, len(td), 2) if td[k][2] + 1 <= len(result.log["t"]) and td[k][2] >= 1]
    if not ks:
        return None
    return sm._section(result.log, td[ks[-1]][2], 0)


def mujoco_multipliers(plan: Plan, gains: Gains, contact: Contact | None, result) -> dict:
    """The multipliers of MuJoCo's closed-loop step map with ``gains``, from the replay ``result``'s
    last even landing (an error entry when the replay gives none or a step fails)."""
    sm = MujocoStepMap(plan, gains, contact)
    z0 = section_from_replay(sm, result)
    if z0 is None:
        return {"gains": gains.__dict__, "label": gains.label(), "spectral_radius": float("inf"), "stable": False,
                "error": "the replay has no landing of the plan's stance foot to start from"}
    try:
        return sm.analyse(z0)
    except (RuntimeError, np.linalg.LinAlgError) as exc:
        return {"gains": gains.__dict__, "label": gains.label(), "spectral_radius": float("inf"), "stable": False,
                "error": str(exc)}
