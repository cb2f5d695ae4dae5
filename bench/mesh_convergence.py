"""Mesh convergence of every figure a designer sizes motors with (issue
"Numbers a designer can size motors with"): the default, 2 m/s and 0.5 m/s
cases at three uniform meshes and the adaptive one (refine.py), each figure
with its mesh uncertainty; and the time of the adaptive solve against the
fixed 60 + 12 and 90 + 18 solves.  Writes bench/mesh_convergence.md.

    .venv/bin/python bench/mesh_convergence.py [--cases default,2ms,slow] [--rate 2000]

``--rate R`` adds a torque-rate limit of R N m/s to every joint
(constraints.max_torque_rate), the actuator model under which peaks converge.
"""
from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import gaitopt
from gaitopt import config as C
from gaitopt.refine import figures, solve_adaptive

R = dataclasses.replace
MESHES = ((30, 6), (60, 12), (90, 18))


def cases(rate: float | None) -> dict:
    base = C.Config()
    if rate:
        base = R(base, constraints=R(base.constraints, max_torque_rate=rate))
    return {"default": ("default, 1 m/s", base),
            "2ms": ("2 m/s (S 0.8, T 0.4)", R(base, gait=R(base.gait, step_length=0.8, step_period=0.4))),
            "slow": ("0.5 m/s (S 0.3, T 0.6)", R(base, gait=R(base.gait, step_length=0.3, step_period=0.6)))}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default="default,2ms,slow")
    ap.add_argument("--rate", type=float, default=None)
    ap.add_argument("--rtol", type=float, default=0.03)
    a = ap.parse_args()
    out = [f"Mesh convergence (bench/mesh_convergence.py{' --rate %g' % a.rate if a.rate else ''}); "
           f"adaptive: refine.py with rtol {a.rtol:.0%}, from 30 + 6.", ""]
    timing = ["", "| case | 60 + 12 [s] | 90 + 18 [s] | adaptive [s] | adaptive meshes | adaptive intervals |",
              "|---|---|---|---|---|---|"]
    for key in a.cases.split(","):
        label, cfg = cases(a.rate)[key]
        cols, walls = [], {}
        for ns, nf in MESHES:
            t0 = time.perf_counter()
            sol = gaitopt.solve(R(cfg, solver=R(cfg.solver, intervals_stance=ns, intervals_flight=nf)))
            walls[(ns, nf)] = time.perf_counter() - t0
            cols.append((f"{ns} + {nf}", figures(sol), sol))
            print(label, ns, nf, sol.status, sol.verified, f"{walls[(ns, nf)]:.1f} s", flush=True)
        t0 = time.perf_counter()
        ad = solve_adaptive(cfg, start=(30, 6), rtol=a.rtol, log=print)
        wall_ad = time.perf_counter() - t0
        n_int = sum(ad.rounds[-1]["intervals"].values())
        out += [f"**{label}** — adaptive: {ad.message}; {len(ad.rounds)} meshes, last {n_int} intervals, "
                f"{wall_ad:.0f} s.", "",
                "| figure | " + " | ".join(c[0] for c in cols) + " | adaptive ± uncertainty | change |",
                "|---|" + "---|" * len(cols) + "---|---|"]
        for name, f in ad.figures.items():
            vals = " | ".join(f"{c[1][name][0]:.4g}" for c in cols)
            rel = f"{f['relative']:.1%}"
            out.append(f"| {name} [{f['unit']}] | {vals} | {f['value']:.4g} ± {f['uncertainty']:.2g} | {rel} |")
        status = " | ".join(f"{c[2].status}{'' if c[2].verified else ' (not verified)'}" for c in cols)
        out += [f"| status | {status} | {ad.solution.status}, {'verified' if ad.solution.verified else 'NOT verified'}"
                " | |", ""]
        timing.append(f"| {label} | {walls[(60, 12)]:.1f} | {walls[(90, 18)]:.1f} | {wall_ad:.1f} | "
                      f"{len(ad.rounds)} | {n_int} |")
        print("\n".join(out[-len(ad.figures) - 6:]), flush=True)
    text = "\n".join(out + ["Wall time of the adaptive solve against the fixed meshes (one run each):"] + timing)
    print(text)
    suffix = f"_rate{a.rate:g}" if a.rate else ""
    Path(__file__).with_name(f"mesh_convergence{suffix}.md").write_text(text + "\n")


if __name__ == "__main__":
    main()
