"""Robustness margins of a replay, by bisection (``gaitopt replay --margins``).

- **Push**: the largest horizontal push on the torso, forward and backward, for ``PUSH_S``
  seconds starting at each of ``PHASES`` of step ``PUSH_STEP`` (fractions of that step's time in
  the unpushed replay), that the replay survives: the run still passes every check of the
  verdict (:mod:`.verdict`, the rigid model's stability aside: a push does not change it).
- **Friction**: the lowest friction coefficient μ at which the replay passes the same checks.

Margins are measured only from a replay that passes those checks unpushed (otherwise
``error`` says why).  Bisection assumes one boundary: a push that is survived, a larger one that is not.  Each margin
is bracketed to ``PUSH_RESOLUTION`` N and ``MU_RESOLUTION``; the brackets are reported.
"""
from __future__ import annotations

import dataclasses

from .simulate import replay
from .verdict import checks

PHASES = (0.0, 0.25, 0.5, 0.75)
PUSH_STEP = 4            # the push falls in the fifth step: the settled window starts well after it
PUSH_S = 0.1             # s
PUSH_START_N = 200.0     # first bracket's upper end (doubled while survived, up to PUSH_MAX_N)
PUSH_MAX_N = 3200.0
PUSH_RESOLUTION = 10.0   # N
MU_RESOLUTION = 0.01


def _passes(plan, m) -> tuple[bool, str]:
    failed = [c for c in checks(plan, m, None) if not c["passed"]]
    return not failed, failed[0]["reason"] if failed else ""


def _bisect(survives, lo: float, hi: float, resolution: float, grow: bool):
    """(largest survived, smallest failed, why the latter failed) between lo (survived) and hi."""
    why = ""
    if grow:
        while True:
            ok, w = survives(hi)
            if not ok:
                why = w
                break
            lo = hi
            if hi >= PUSH_MAX_N:
                return lo, None, ""
            hi = min(2 * hi, PUSH_MAX_N)
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        ok, w = survives(mid)
        if ok:
            lo = mid
        else:
            hi, why = mid, w
    return lo, hi, why


def margins(plan, steps: int, gains, contact, base_result, log=print) -> dict:
    td = base_result.touchdowns
    out = {"push_duration_s": PUSH_S, "push_step": PUSH_STEP, "phases": list(PHASES), "push": [], "friction": {}}
    ok, why = _passes(plan, base_result.metrics)
    if not ok:
        out["error"] = f"not measured: the unpushed replay already leaves the plan ({why})"
        log(f"margins: {out['error']}")
        return out
    if len(td) <= PUSH_STEP + 1:
        out["error"] = f"not measured: the unpushed replay ran fewer than {PUSH_STEP + 2} steps"
        return out
    t_a, t_b = td[PUSH_STEP][0], td[PUSH_STEP + 1][0]
    for direction in (1.0, -1.0):
        for ph in PHASES:
            t0 = t_a + ph * (t_b - t_a)

            def survives(force, t0=t0, direction=direction):
                m = replay(plan, steps, gains, contact, push=(t0, PUSH_S, direction * force)).metrics
                return _passes(plan, m)
            lo, hi, why = _bisect(survives, 0.0, PUSH_START_N, PUSH_RESOLUTION, grow=True)
            row = {"direction": "forward" if direction > 0 else "backward", "phase": ph, "t0_s": t0,
                   "largest_survived_N": lo, "smallest_failed_N": hi, "failed_because": why}
            out["push"].append(row)
            log(f"margins: push {row['direction']} at phase {ph:g} (t0 {t0:.3f} s): survives {lo:.0f} N"
                + (f", fails at {hi:.0f} N ({why})" if hi is not None else f" (and {PUSH_MAX_N:g} N)"))
    for d in ("forward", "backward"):
        rows = [r for r in out["push"] if r["direction"] == d]
        out[f"push_{d}_N"] = min(r["largest_survived_N"] for r in rows)

    def survives_mu(mu):
        m = replay(plan, steps, gains, dataclasses.replace(contact, mu=mu)).metrics
        return _passes(plan, m)
    ok, why = survives_mu(contact.mu)
    if not ok:
        out["friction"] = {"lowest_mu": None, "failed_because": why, "note": "fails at the replay's own μ"}
    else:
        lo_ok, hi, why = _bisect(lambda mu: (lambda r: (not r[0], r[1]))(survives_mu(mu)), 0.0, contact.mu,
                                 MU_RESOLUTION, grow=False)
        # (bisecting on "fails": lo_ok is the largest μ that failed, hi the smallest that passed)
        out["friction"] = {"lowest_mu": hi, "largest_failed_mu": lo_ok, "replay_mu": contact.mu}
        log(f"margins: lowest friction coefficient {hi:.3g} (fails at {lo_ok:.3g})")
    out["lowest_mu"] = out["friction"].get("lowest_mu")
    return out
