"""How the solve grows from the planar five-link biped to Bolt in 3-D and a humanoid's legs:
the NLP's size (variables, constraints, Jacobian non-zeros), IPOPT's iterations, time per
iteration and the whole solve from scratch.

    .venv/bin/python bench/run.py --only three_d [--repeats N] [--quick]
"""
from __future__ import annotations

import statistics

from common import ROOT, log, spread, table, timed

TITLE = "From the plane to 3-D"
ABOUT = """
Each problem solved from scratch with its defaults by `gaitopt.solve` in a warm process (one
untimed solve first builds the NLP and compiles its derivatives, as in the speed table). The
3-D rows use the free-floating base (`robot.base = "floating"`: base x, y, z, roll, pitch, yaw and
every leg joint actuated); the planar rows the sagittal model of the same robot. Size: the
collocation NLP's decision variables, constraint rows and constraint-Jacobian non-zeros.
""".strip()
QUICK = "the humanoid's legs left out"

EXAMPLES = ROOT / "examples"


def _cases(quick: bool) -> dict:
    from gaitopt import config as C

    cases = {"five-link biped, planar (the default problem)": C.Config(),
             "Bolt, planar (examples/bolt.toml)": C.load(EXAMPLES / "bolt.toml"),
             "Bolt, 3-D (examples/bolt_3d.toml)": C.load(EXAMPLES / "bolt_3d.toml")}
    if not quick:
        cases["G1 legs, 3-D walk (examples/g1_legs_3d.toml)"] = C.load(EXAMPLES / "g1_legs_3d.toml")
        cases["Talos legs, planar walk (examples/talos_legs.toml)"] = C.load(EXAMPLES / "talos_legs.toml")
        cases["Talos legs, 3-D walk (examples/talos_legs_3d.toml)"] = C.load(EXAMPLES / "talos_legs_3d.toml")
    return cases


def _size(cfg) -> tuple[int, int, int]:
    from gaitopt.problem.gait import GaitProblem
    from gaitopt.transcription.collocation import build

    tr = build(GaitProblem(cfg))
    rows, _ = tr.jacobian_structure()
    return tr.layout.size, tr.cons.size, len(rows)


def run(repeats: int = 3, quick: bool = False) -> str:
    import gaitopt
    from gaitopt.costs import UNITS

    rows, base_time = [], None
    for label, cfg in _cases(quick).items():
        gaitopt.solve(cfg)                                   # builds and compiles its NLP
        sol, _, times = timed(lambda cfg=cfg: gaitopt.solve(cfg), repeats)
        n, m, nnz = _size(cfg)
        ipopt = sol.timings.get("solver", sol.solve_time_s)
        wall = statistics.median(times)
        base_time = base_time or wall
        rows.append([label, f"{n}", f"{m}", f"{nnz}", sol.status, "yes" if sol.verified else "**no**",
                     sol.iterations, f"{1e3 * ipopt / max(sol.iterations, 1):.1f}", f"{wall:.2f}", spread(times),
                     f"{wall / base_time:.1f}×", f"{sol.costs[sol.cost_name]:.4g} {UNITS[sol.cost_name]}"])
        log(rows[-1])
    head = ["problem", "variables", "constraints", "Jacobian non-zeros", "status", "verified", "iterations",
            "ms / iteration", "wall [s] (median)", "range [s]", "against the default", "cost"]
    return "\n".join(table(head, rows) + [
        "", "Against the default: the median wall time over the planar default problem's, on the same machine "
        "in the same run."])


