"""Speed benchmark (issue "Speed"): medians of several runs, printed as tables
and written to bench/speed.md.

    .venv/bin/python bench/speed.py [--repeats 5] [--quick]

- warm process: ``gaitopt.solve`` after one untimed solve (imports, caches warm);
- CLI end to end, cold: ``gaitopt solve --quiet --out DIR`` as a new process;
- one NLP, many solves: ``gaitopt.Solver`` built once; a second speed warm-started
  from the first solution (primal and dual);
- per-iteration cost of the slow gait (S = 0.3 m, T = 0.6 s) against the default;
- scaling with the mesh: 30 + 6 … 240 + 48 intervals.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gaitopt
from gaitopt import config as C
from gaitopt.api import Solver

R = dataclasses.replace
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{platform.machine()}, {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def with_gait(cfg, S, T):
    return R(cfg, gait=R(cfg.gait, step_length=S, step_period=T))


def with_mesh(cfg, ns, nf):
    return R(cfg, solver=R(cfg.solver, intervals_stance=ns, intervals_flight=nf))


def timed(fn, repeats):
    out, times = None, []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, statistics.median(times), times


def per_iteration(sol) -> float:
    return sol.timings.get("solver", sol.solve_time_s) / max(sol.iterations, 1)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="skip the 240 + 48 mesh")
    ap.add_argument("--sections", default="cases,solver,cli,jit,scaling",
                    help="comma-separated subset of: cases, solver, cli, jit, scaling")
    ap.add_argument("--cases", default=None, help="comma-separated substrings of the case names to run")
    ap.add_argument("--max-repeat-s", type=float, default=15.0,
                    help="a case whose first run takes longer is not repeated (one run, stated)")
    a = ap.parse_args()
    n = a.repeats
    lines = [f"Machine: {machine()}; medians of {n} runs unless stated.", ""]
    base = C.Config()
    cases = {"default (electrical, 1 m/s)": base,
             "positive-work, 1 m/s": R(base, cost=R(base.cost, name="positive-work")),
             "paper preset (net-work)": C.preset("paper"),
             "electrical, 2 m/s": with_gait(base, 0.8, 0.4),
             "slow gait, 0.5 m/s (S 0.3, T 0.6)": with_gait(base, 0.3, 0.6),
             "Kelly's walker walking (torque-squared)": C.load(EXAMPLES / "kelly_walker.toml"),
             "Bolt running (electrical, 1.25 kg)": C.load(EXAMPLES / "bolt.toml")}
    gaitopt.solve(C.preset("paper"))          # warm the process: imports, ADAM, casadi plugins
    sections = set(a.sections.split(","))
    if a.cases:
        cases = {k: v for k, v in cases.items() if any(c in k for c in a.cases.split(","))}
    if "cases" not in sections:
        cases = {}
    lines += ["Warm process, `gaitopt.solve` (build + IPOPT + verification):", "",
              "| problem | runs | status | verified | iterations | wall [s] | set-up [s] | IPOPT [s] | "
              "ms / iteration | "
              "verification [s] | cost |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    per_it = {}
    for name, cfg in cases.items():
        sol, first_s, _ = timed(lambda cfg=cfg: gaitopt.solve(cfg), 1)
        runs = 1 if first_s > a.max_repeat_s else n
        sol, med, _ = (sol, first_s, None) if runs == 1 else timed(lambda cfg=cfg: gaitopt.solve(cfg), n)
        tm = sol.timings
        setup = tm.get("model", 0) + tm.get("transcription", 0) + tm.get("nlp setup", 0)
        per_it[name] = per_iteration(sol)
        lines.append(f"| {name} | {runs} | {sol.status} | {sol.verified} | {sol.iterations} | {med:.2f} | "
                     f"{setup:.2f} | "
                     f"{tm.get('solver', 0):.2f} | {1e3 * per_it[name]:.1f} | {tm.get('verification', 0):.2f} | "
                     f"{sol.costs[sol.cost_name]:.4g} |")
        print(lines[-1], flush=True)
    d, s = per_it.get("default (electrical, 1 m/s)"), per_it.get("slow gait, 0.5 m/s (S 0.3, T 0.6)")
    if d and s:
        lines += ["", f"Slow gait per iteration: {1e3 * s:.1f} ms against the default's {1e3 * d:.1f} ms "
                  f"({s / d:.2f}×).", ""]
    if "solver" not in sections:
        return _write(lines, a, sections)

    # one NLP, many solves
    lines += ["One built NLP (`gaitopt.Solver`), default problem: first solve cold, then a second speed "
              "warm-started from the first solution:", "",
              "| solve | status | verified | iterations | wall [s] | IPOPT [s] | cost |",
              "|---|---|---|---|---|---|---|"]
    solver, build_s, _ = timed(lambda: Solver(base), 1)
    lines.append(f"| build (model, transcription, IPOPT set-up) | | | | {build_s:.2f} | | |")
    first = solver.solve()
    lines.append(f"| S 0.50 m, T 0.5 s, cold | {first.status} | {first.verified} | {first.iterations} | "
                 f"{sum(first.timings.values()):.2f} | {first.timings['solver']:.2f} | "
                 f"{first.costs['electrical']:.4g} |")
    for S in (0.55, 0.6):
        sol, med, _ = timed(lambda S=S: solver.solve(step_length=S, guess=first), n)
        lines.append(f"| S {S:.2f} m, warm from S 0.50 | {sol.status} | {sol.verified} | {sol.iterations} | "
                     f"{med:.2f} | {sol.timings['solver']:.2f} | {sol.costs['electrical']:.4g} |")
        print(lines[-1], flush=True)
    # another actuator on the same NLP (a bound): knee torque limit 250 -> 200 N m, warm from the first
    sol, med, _ = timed(lambda: solver.solve(guess=first, settings={"robot": {"knee": {"torque_limit": 200.0}}}), n)
    lines.append(f"| knee torque limit 200 N m (settings=), warm from S 0.50 | {sol.status} | {sol.verified} | "
                 f"{sol.iterations} | {med:.2f} | {sol.timings['solver']:.2f} | {sol.costs['electrical']:.4g} |")
    print(lines[-1], flush=True)
    # a far jump: past the warm-start budget (api.WARM_BUDGET), solved again from the built-in guess
    sol, med, _ = timed(lambda: solver.solve(step_length=0.8, step_period=0.4, guess=first), 1)
    note = " (over the warm budget: solved again cold; 1 run)" if "solved again" in sol.message else " (1 run)"
    lines.append(f"| S 0.80 m, T 0.4 s, warm from S 0.50{note} | {sol.status} | {sol.verified} | "
                 f"{sol.iterations} | {med:.2f} | {sol.timings['solver']:.2f} | {sol.costs['electrical']:.4g} |")
    print(lines[-1], flush=True)
    paper = Solver(C.preset("paper"))
    pfirst = paper.solve()
    sol, med, _ = timed(lambda: paper.solve(step_length=0.55, guess=pfirst), n)
    lines.append(f"| paper preset: S 0.55 m, warm from S 0.50 | {sol.status} | {sol.verified} | {sol.iterations} | "
                 f"{med:.2f} | {sol.timings['solver']:.2f} | {sol.costs['net-work']:.4g} |")

    return _write(lines, a, sections)


def _write(lines, a, sections) -> None:
    n = a.repeats
    base = C.Config()
    # CLI, cold
    if "cli" in sections:
        exe = Path(sys.executable).with_name("gaitopt")
        with tempfile.TemporaryDirectory() as tmp:
            def cli(i=[0]):
                i[0] += 1
                subprocess.run([str(exe), "solve", "--quiet", "--out", f"{tmp}/run{i[0]}"], check=False,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            _, med, _ = timed(cli, n)
        lines += ["", f"CLI end to end, cold process (`gaitopt solve --quiet --out DIR`, default problem, "
                  f"`solver.jit` on with its library cached): {med:.2f} s.", ""]

    # compiled derivatives (solver.jit): CLI cold process with an empty and a filled library cache,
    # and the warm-process solve; one row per compiler found (CC=...), the empty-cache runs interleaved
    if "jit" in sections:
        import shutil
        exe = Path(sys.executable).with_name("gaitopt")
        variants = [("false", None)] + [("true", cc) for cc in ("tcc", "gcc") if shutil.which(cc)]
        rows = []
        with tempfile.TemporaryDirectory() as tmp:
            def cli(jit, cc, fresh=False, i=[0]):
                i[0] += 1
                cache = f"{tmp}/cache_{jit}_{cc}"
                if fresh:
                    shutil.rmtree(cache, ignore_errors=True)
                env = dict(os.environ, GAITOPT_CACHE=cache, **({"CC": cc} if cc else {}))
                t0 = time.perf_counter()
                subprocess.run([str(exe), "solve", "--quiet", "--set", f"solver.jit={jit}", "--out",
                                f"{tmp}/run{i[0]}"], check=False, env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                return time.perf_counter() - t0
            cold = {v: [] for v in variants if v[1]}
            for _ in range(n):                  # A/B: the compilers alternate, run by run
                for v in cold:
                    cold[v].append(cli(*v, fresh=True))
            for jit, cc in variants:
                _, warm, _ = timed(lambda: cli(jit, cc), n)
                cfg = R(base, solver=R(base.solver, jit=jit == "true"))
                saved = {k: os.environ.get(k) for k in ("GAITOPT_CACHE", "CC")}
                os.environ["GAITOPT_CACHE"] = f"{tmp}/cache_{jit}_{cc}"
                if cc:
                    os.environ["CC"] = cc
                sol, med, _ = timed(lambda cfg=cfg: gaitopt.solve(cfg), n)
                for k, v in saved.items():  # later sections use the user's cache, not this deleted folder
                    if v is None:
                        os.environ.pop(k, None)
                    else:
                        os.environ[k] = v
                first = f"{statistics.median(cold[jit, cc]):.2f}" if cc else "–"
                rows.append(f"| {jit} | {cc or '–'} | {first} | {warm:.2f} | {med:.2f} | "
                            f"{sol.iterations} | {1e3 * per_iteration(sol):.1f} | {sol.costs['electrical']:.4g} |")
                print(rows[-1], flush=True)
        lines += ["", "Compiled derivatives (`solver.jit`, on by default since the fifth session; tcc preferred "
                  "since the eighth), default problem (empty-cache runs alternate between the compilers):", "",
                  "| jit | compiler | CLI cold, empty library cache [s] | CLI cold, cache filled [s] | "
                  "warm process [s] | iterations | ms / iteration | cost |",
                  "|---|---|---|---|---|---|---|---|"] + rows + [""]

    # scaling
    if "scaling" in sections:
        lines += ["Scaling with the mesh (default problem, one run each):", "",
                  "| stance + flight intervals | status | iterations | set-up [s] | IPOPT [s] | ms / iteration | "
                  "ms / iteration / interval | cost |", "|---|---|---|---|---|---|---|---|"]
    meshes = ((30, 6), (60, 12), (120, 24)) + (() if a.quick else ((240, 48),))
    for ns, nf in meshes if "scaling" in sections else ():
        sol = gaitopt.solve(with_mesh(base, ns, nf))
        tm = sol.timings
        setup = tm.get("model", 0) + tm.get("transcription", 0) + tm.get("nlp setup", 0)
        pi = per_iteration(sol)
        lines.append(f"| {ns} + {nf} | {sol.status} | {sol.iterations} | {setup:.2f} | {tm['solver']:.2f} | "
                     f"{1e3 * pi:.1f} | {1e3 * pi / (ns + nf):.3f} | {sol.costs['electrical']:.4g} |")
        print(lines[-1], flush=True)
    text = "\n".join(lines)
    print(text)
    Path(__file__).with_name("speed.md" if sections == {"cases", "solver", "cli", "jit", "scaling"}
                             else f"speed_{'_'.join(sorted(sections))}.md").write_text(text + "\n")


if __name__ == "__main__":
    main()
