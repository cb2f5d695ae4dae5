"""``gaitopt`` command line: a thin layer over :func:`gaitopt.solve` and the views.

Exit codes: 0 solved and verified · 1 solver failed or verification outside
tolerance (files are still written) · 2 bad input (one line names the field) ·
130 / 143 stopped by Ctrl-C / SIGTERM (nothing written over a verified result).
"""
from __future__ import annotations

import argparse
import sys
import time

from . import __version__
from .cliargs import add_problem_options, load_config
from .errors import ConfigError, GaitoptError, one_line

EPILOG = ("Exit codes: 0 solved and verified, 1 not converged or not verified (files still written), "
          "2 bad input, 130/143 interrupted by Ctrl-C/SIGTERM.")


def _progress(quiet: bool):
    """A live spinner on stderr (only on a terminal, never into pipes)."""
    if quiet or not sys.stderr.isatty():
        return None, None
    from rich.console import Console
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    prog = Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                    console=Console(stderr=True), transient=True)
    task = prog.add_task("building the problem (model, transcription)")

    def cb(it, obj, viol):
        prog.update(task, description=f"iter {it:4d}  objective {obj:12.6g}  constraint violation {viol:9.2e}")
    return prog, cb


def mirror_lines(sol) -> list[str]:
    seen, out = set(), []
    for a, b in list(sol.mirror.items()) + list(sol.contact_mirror.items()):
        if a not in seen:
            seen |= {a, b}
            out.append(f"{a} <-> {b}" if a != b else f"{a} (central)")
    return out


def _bound_note(alpha: float, sol) -> str:
    """Where α stands: fixed by the gait, or at one of its bounds (naming the key that sets it)."""
    from .problem.schedule import schedule_of

    sched = schedule_of(sol.config.gait, tuple(sol.contacts[:2]), (1, 1))
    if sched.alpha_bounds is None:
        return " (fixed by the gait)"
    (lo, hi), (lo_key, hi_key) = sched.alpha_bounds, sched.bound_keys
    if alpha >= hi - 1e-6:
        return f" (at its bound {hi_key})"
    if alpha <= lo + 1e-6:
        return f" (at its bound {lo_key})"
    return ""


def print_summary(sol, out=None) -> None:
    from .costs import UNITS
    from .results.actuators import format_table, is_paper_case

    w = (out or sys.stdout).write
    w(f"status: {sol.status} ({'converged' if sol.success else 'NOT converged'}), solver {sol.solver}, "
      f"{sol.iterations} iterations, {sol.solve_time_s:.1f} s\n")
    if sol.message:
        w(f"  {sol.message}\n")
    cfg = sol.config
    sole = cfg.robot.sole
    w(f"robot: {len(sol.joints)} joints ({', '.join(sol.joints)}), feet {', '.join(sol.contacts)}"
      + (f" (flat: sole from heel {list(sole.heel)} to toe {list(sole.toe)} m)" if sole.flat else "")
      + (f"; locked: {', '.join(f'{j} = {a:g} rad' for j, a in sol.locked.items())}" if sol.locked else "")
      + "\n")
    w("mirror map: " + "; ".join(mirror_lines(sol)) + "\n")
    def pinned(p):                    # a flat foot on its heel or toe: "FOOT on its toe"
        pivots = p.get("pivots") or [""] * len(p["contacts"])
        return ", ".join(f"{c} on its {v}" if v else c for c, v in zip(p["contacts"], pivots)) or "no contact"
    w(f"gait: {sol.gait}, phases " + " -> ".join(
        f"{p['name']} ({pinned(p)}, {p['duration_s']:.4g} s)" for p in sol.phases)
      + f" -> touchdown of {sol.landing_foot}\n")
    note = _bound_note(sol.alpha, sol)
    w(f"gait: S = {cfg.gait.step_length:.4g} m, T = {cfg.gait.step_period:.4g} s ({cfg.gait.speed:.3g} m/s), "
      f"support ratio alpha = {sol.alpha:.4f}{note}\n")
    if sol.stride:
        st = sol.stride
        where = (f"at its bound gait.{st['at_bound']}" if st["at_bound"] else
                 f"within gait.step_period_min/max = {st['step_period_min_s']:g}-{st['step_period_max_s']:g} s")
        w(f"stride: optimal (S and T solved at v = {st['speed_m_s']:.4g} m/s, started at T = "
          f"{st['start_step_period_s']:.4g} s; {where})\n")
    w(f"cost minimised: {sol.cost_name} (objective {sol.objective:.6g}, incl. regularisation "
      f"{cfg.cost.regularization:g} W/(N m)^2)\n")
    if sol.starts and (len(sol.starts) > 1 or sol.starts[0]["start"] != "guess"):
        w("starts: " + "; ".join(_start_line(r, UNITS[sol.cost_name]) for r in sol.starts) + "\n")
    w("every cost over the step: " + ", ".join(
        f"{k} {val:.4g} {UNITS[k]}" for k, val in sol.costs.items()) + "\n")
    w("".join(line + "\n" for line in design_lines(sol.design)) + "\n")
    w(format_table(sol.actuator_types, sol.total_mean_power_W, paper=is_paper_case(cfg)) + "\n")
    from .results.limits import summary_lines

    w("".join(line + "\n" for line in summary_lines(sol.binding_limits)))
    w(f"cost of transport (positive mechanical work): {sol.cost_of_transport:.4g}\n")
    w(f"battery energy per metre: {sol.battery_energy_J_per_m:.4g} J/m, cost of transport (battery): "
      f"{sol.battery_cost_of_transport:.4g}\n\n")
    from .results.checks import check_rows

    w("verification:\n")
    bad = set(sol.failed_checks)
    for row in check_rows(cfg, sol.verification):
        verdict = "FAILED" if row["figure"] in bad else ("ok" if row["ok"] else "")
        w(f"  {row['label']:52s} {row['value']:+.3e} {row['unit']:12s} {row['tolerance']:>14s}  {verdict}\n")
    if sol.failed_checks:
        w(f"VERIFICATION FAILED: {', '.join(sol.failed_checks)}\n")
    else:
        w("verification: all checks within tolerance\n")


def design_lines(design) -> list[str]:
    """The optimised design ([design]; Solution.design) and its saving, for the summary."""
    if not design:
        return []
    conf = design.get("configured", {})
    lines = []
    if "gear_ratio" in design:
        lines.append("design: gear ratio " + ", ".join(
            f"{t} {g:.4g} (configured {conf.get('gear_ratio', {}).get(t, float('nan')):.4g})"
            for t, g in design["gear_ratio"].items()))
    if "springs" in design:
        lines.append("design: parallel spring " + ", ".join(
            f"{t} k = {sp['stiffness']:.4g} N m/rad, rest angle {sp['rest_angle']:.4g} rad" for t, sp in
            design["springs"].items()))
    fixed, saving = design.get("fixed_design"), design.get("saving")
    if fixed and saving:
        lines.append(f"design: saves {saving['value']:.4g} {saving['unit']} ({100 * saving['relative']:.3g} %) "
                     f"against the fixed design ({fixed['cost']:.4g} {fixed['unit']}, {fixed['status']}; "
                     f"{fixed['how']})")
    else:
        lines.append("design: the fixed design was not solved (no saving to report)")
    return lines


def _start_line(r, unit: str) -> str:
    where = ("built-in guess" if r["start"] == "guess" else "from the fixed design's optimum"
             if r["start"] == "fixed-design" else f"from {r['start']}'s optimum")
    its = f"{r['start_iterations']} + {r['iterations']}" if r["start_iterations"] else str(r["iterations"])
    return (f"{where}: {r['cost']:.5g} {unit} ({r['status']}, {its} iterations)"
            + (", kept" if r["kept"] else ""))


def _exit_code(sol) -> int:
    from .stop import last_signal

    if sol.status == "interrupted":
        return 128 + (last_signal() or 2)     # 130 for Ctrl-C, 143 for SIGTERM
    return 0 if sol.ok else 1


_WRITTEN: list = []          # the result folder this command wrote (for the message of a later stop)


def cmd_solve(args) -> int:
    from pathlib import Path

    from .api import solve
    from .config import link_warnings, warnings
    from .results.io import write_outputs
    from .results.outdir import check_out_dir

    cfg = load_config(args)
    out = check_out_dir(args.out)          # before the solve: a bad --out must not cost the result
    for w in [*warnings(cfg), *link_warnings(cfg.robot)]:
        print(f"gaitopt: warning: {w}", file=sys.stderr)
    prog, cb = _progress(args.quiet)
    adaptive = None
    if args.refine and cfg.design.optimize:
        raise ConfigError("--refine", "does not optimise a design (design.optimize): solve without --refine, "
                          "then refine the solution.json's config, which has the optimised design written in")
    if args.refine:
        from .refine import solve_adaptive
        log = None if args.quiet else (lambda line: print(f"gaitopt: {line}", file=sys.stderr))
        adaptive = solve_adaptive(cfg, rtol=args.refine_tol, log=log)
        sol = adaptive.solution
    elif prog:
        with prog:
            sol = solve(cfg, progress=cb)
    else:
        sol = solve(cfg)
    from .timing import stage
    t_write = time.perf_counter()
    with stage("writing"):
        paths = write_outputs(sol, out, keep_failed=args.keep_failed)
    t_write = time.perf_counter() - t_write
    _WRITTEN.append(paths["solution"].parent)
    where = paths["solution"].parent
    if not args.quiet:
        print_summary(sol)
        if adaptive is not None:
            from .refine import format_figures
            print("\n" + format_figures(adaptive), end="")
        print(f"\nwrote {', '.join(str(p) for p in paths.values())}")
    elif not sol.ok:
        print(f"gaitopt: {sol.status} ({'converged, not verified' if sol.success else 'not converged'}); "
              f"wrote {where}", file=sys.stderr)
    if where != Path(out):
        print(f"gaitopt: {out} holds a verified result, left as it was; this {sol.status} result went to "
              f"{where} (--keep-failed writes it to {out})", file=sys.stderr)
    if args.timings:
        from .solvers import kkt_split
        from .timing import format_timings
        out = sys.stderr if args.quiet else sys.stdout
        print(format_timings({**sol.timings, "writing": t_write}), file=out)
        if sol.solver == "collocation":
            print(f"KKT factorisations (solver.kkt_split): {kkt_split.describe(cfg.solver.kkt_split)}", file=out)
    if getattr(args, "report", False) and sol.status != "interrupted":
        from .views import report
        path = report.write_report(where, sections=_report_sections())
        if not args.quiet:
            print(f"wrote {path}")
    if adaptive is not None and not adaptive.converged and sol.ok:
        print(f"gaitopt: mesh refinement {adaptive.message}; the figures carry the uncertainties printed "
              f"(solution.json: mesh_convergence)", file=sys.stderr)
        return 1
    return _exit_code(sol)


def cmd_config(args) -> int:
    from .config import link_warnings, warnings
    from .tomlio import dumps

    if getattr(args, "reference", False):        # the configuration reference (docs/config.md)
        from .configdoc import reference_markdown
        sys.stdout.write(reference_markdown())
        return 0
    cfg = load_config(args)
    derived = {}
    if cfg.solver.name == "collocation":
        from .starts import starts_of
        derived["solver.starts"] = list(starts_of(cfg))
    if cfg.robot.urdf:      # the URDF robot's own joints and actuators, not the built-in tables
        from .problem.robot import describe
        from .problem.robot_summary import config_text
        sys.stdout.write(config_text(cfg, describe(cfg.robot), derived))
    else:
        sys.stdout.write(dumps(cfg, derived))
        sys.stdout.write(link_notes(cfg.robot))
    for w in [*warnings(cfg), *link_warnings(cfg.robot)]:
        print(f"gaitopt: warning: {w}", file=sys.stderr)
    return 0


def link_notes(robot) -> str:
    """TOML comments: what each built-in link's com and inertia mean, with this robot's values."""
    import math

    from .config import LINK_MEANING

    if robot.urdf:
        return ("\n# robot.urdf is set: masses, COMs and inertias come from the URDF (the links above "
                "are unused)\n")
    lines = ["", "# What the built-in links' com and inertia mean (unset: uniform rod, L/2 and m L^2/12):"]
    for name, meaning in LINK_MEANING.items():
        link = getattr(robot, name)
        c, i = link.com_offset, link.pitch_inertia
        lines.append(f"#   {name}: {meaning}; here com = {c:.4g} m of {link.length:.4g} m, inertia = {i:.4g} "
                     f"kg m^2 (radius of gyration {math.sqrt(i / link.mass):.3g} m; about the joint "
                     f"I + m com^2 = {i + link.mass * c**2:.4g} kg m^2)")
    lines.append("# A robot of your own: robot.urdf = PATH, robot.feet, [robot.joint_types], "
                 "[robot.actuators.TYPE] (see examples/)")
    return "\n".join(lines) + "\n"


def _report_sections() -> tuple:
    """The report's sections beyond the views' own (views/report.py knows nothing of them): the
    MuJoCo replay's, when DIR/replay.json exists.  For ``solve --report`` and ``report``."""
    from .replay.report import section as replay_section

    return (replay_section,)


def _add_view_commands(sub) -> None:
    try:
        from .views import commands
    except ImportError:
        return
    commands.register(sub, report_sections=_report_sections())


def _fraction(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number between 0 and 1, got {text!r}") from None
    if not 0 < v < 1:
        raise argparse.ArgumentTypeError(f"expected a number between 0 and 1, got {text!r}")
    return v


class _Parser(argparse.ArgumentParser):
    """argparse with gaitopt's error format: one line, exit code 2 (no usage block)."""

    def error(self, message):
        sys.stderr.write(f"gaitopt: error: {one_line(message)} (see `{self.prog} --help`)\n")
        sys.exit(2)


def cmd_compare_gaits(args) -> int:
    """Solve walk and run at the same S and T, under each cost, and say which is cheaper."""
    from dataclasses import replace

    from .api import solve
    from .costs import UNITS

    cfg = load_config(args)
    costs = [c.strip() for c in args.costs.split(",")] if args.costs else list(UNITS)
    for c in costs:
        if c not in UNITS:
            raise ConfigError("--costs", f"unknown cost {c!r}; allowed: {', '.join(UNITS)}")
    if args.out:   # every output directory is checked before the first solve
        from pathlib import Path

        from .results.outdir import check_out_dir
        for c in costs:
            for kind in ("walk", "run"):
                check_out_dir(Path(args.out) / f"{kind}-{c}")
    g = cfg.gait
    if g.phases:
        raise ConfigError("gait.phases", "compare-gaits solves the built-in walk and run; a phase sequence of "
                          "one's own is one gait: solve it with gaitopt solve")
    where = (f"{g.speed:.3g} m/s, each at its optimal stride (gait.stride; T within {g.step_period_min:g}-"
             f"{g.step_period_max:g} s)" if g.stride == "optimal" else
             f"S = {g.step_length:g} m, T = {g.step_period:g} s ({g.speed:.3g} m/s)")
    print(f"walk vs run at {where}; only results that converged and verified are compared")
    print(f"{'cost minimised':18s}{'walk':>14s}{'run':>14s}  cheaper")
    ok = True
    for c in costs:
        sols = {}
        for kind in ("walk", "run"):
            # the walk keeps a configured double support; the run has none
            gait = replace(g, kind=kind, double_support=g.double_support and kind == "walk")
            sol = solve(replace(cfg, gait=gait, cost=replace(cfg.cost, name=c)))
            ok &= sol.ok
            sols[kind] = sol
            if args.out:
                from .results.io import write_outputs
                write_outputs(sol, Path(args.out) / f"{kind}-{c}")
        mark = {k: "  " if s.ok else " *" for k, s in sols.items()}
        bad = [k for k, s in sols.items() if not s.ok]
        if bad:
            verdict = "no verdict: " + ", ".join(
                f"{k} {'not converged' if not sols[k].success else 'not verified'} ({sols[k].status}"
                + (f"; failed {', '.join(sols[k].failed_checks)}" if sols[k].failed_checks else "") + ")"
                for k in bad)
        else:
            best = min(sols, key=lambda k: sols[k].costs[c])
            verdict = f"{best} ({UNITS[c]})"
        strides = ("" if g.stride != "optimal" else "  (T: " + ", ".join(
            f"{k} {s.config.gait.step_period:.3g} s" for k, s in sols.items()) + ")")
        print(f"{c:18s}{sols['walk'].costs[c]:12.4g}{mark['walk']:2s}{sols['run'].costs[c]:12.4g}{mark['run']:2s}  "
              f"{verdict}{strides}", flush=True)
    if not ok:
        print("* not converged or not verified: not a verified optimum, and not compared")
    return 0 if ok else 1


def build_parser() -> argparse.ArgumentParser:
    from .methods import METHOD_NAMES
    from .costs import COST_NAMES

    p = _Parser(prog="gaitopt", description="Minimum-energy periodic running gaits for biped robots.",
                                epilog=EPILOG)
    p.add_argument("--version", action="version", version=f"gaitopt {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks of unexpected errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    s = sub.add_parser("solve", help="solve a gait and write robot.urdf, trajectory.csv, solution.json",
                       description="Solve the periodic minimum-energy running gait (default: the paper's "
                       "Table I robot and Table II gait) and write robot.urdf, trajectory.csv and "
                       "solution.json to --out.", epilog=EPILOG)
    s.add_argument("config", nargs="?", help="TOML configuration file, - for standard input (default: "
                   "built-in defaults; `gaitopt config` prints them)")
    s.add_argument("--out", "-o", default="out", help="output directory (default: out); replaced whole "
                   "when the new result is complete. It must be new, empty or a gaitopt result")
    s.add_argument("--timings", action="store_true", help="print the wall time of each stage (model, "
                   "transcription, nlp setup, solver, results, verification, writing)")
    s.add_argument("--keep-failed", action="store_true", help="write a result that did not converge or "
                   "verify into --out even over a verified one (default: it goes to OUT.failed then)")
    s.add_argument("--preset", choices=["default", "paper"], help="base configuration: 'paper' mirrors "
                   "the paper's formulation (net work with regeneration, no contact constraints)")
    s.add_argument("--cost", choices=list(COST_NAMES),
                   help="cost to minimise (overrides cost.name)")
    s.add_argument("--solver", choices=list(METHOD_NAMES), help="solution method (overrides solver.name)")
    s.add_argument("--optimize", metavar="A,B", help="optimise the design with the gait: gear_ratio (each "
                   "actuator type's), springs (parallel springs at design.spring_types); overrides "
                   "design.optimize")
    s.add_argument("--starts", metavar="A,B", help="where the solve starts, each solved and the cheapest "
                   "converged kept: guess (the built-in guess) or cost names, whose optima start it "
                   "(overrides solver.starts; default: the cost's own, e.g. torque-squared for electrical)")
    add_problem_options(s)
    s.add_argument("--quiet", "-q", action="store_true", help="no progress and no summary")
    s.add_argument("--refine", action="store_true", help="adaptive mesh: refine where the error estimate is "
                   "largest until the cost and every actuator figure change by less than --refine-tol; "
                   "prints each figure with its mesh uncertainty")
    s.add_argument("--refine-tol", type=_fraction, default=0.03, metavar="FRACTION",
                   help="relative change at which --refine stops (default 0.03)")
    s.add_argument("--report", action="store_true", help="also write report.html to --out")
    s.set_defaults(func=cmd_solve)
    cg = sub.add_parser("compare-gaits", help="solve walking and running at the same speed and print which "
                        "is cheaper under each cost", epilog=EPILOG)
    cg.add_argument("config", nargs="?", help="TOML configuration file (default: built-in defaults)")
    cg.add_argument("--preset", choices=["default", "paper"], help="base configuration")
    cg.add_argument("--costs", metavar="A,B", help="costs to compare (default: every cost)")
    cg.add_argument("--out", "-o", help="also write each solve to OUT/GAIT-COST")
    cg.set_defaults(func=cmd_compare_gaits, cost=None, solver=None)
    add_problem_options(cg, gait=False)
    c = sub.add_parser("config", help="print a configuration as TOML (a starting point for your robot), "
                       "with what each link's com and inertia mean and warnings on implausible values",
                       epilog=EPILOG)
    c.add_argument("config", nargs="?", help="TOML configuration file to print resolved (default: the "
                   "built-in defaults)")
    c.add_argument("--preset", choices=["default", "paper"], help="which preset (default: default)")
    c.add_argument("--reference", action="store_true", help="print the reference of every key (type, "
                   "default, meaning) as Markdown instead")
    add_problem_options(c)
    c.set_defaults(func=cmd_config, cost=None, solver=None)
    _add_view_commands(sub)
    from .replay.command import register as register_replay  # gaitopt replay (MuJoCo)
    register_replay(sub)
    from .cache_command import register as register_cache  # gaitopt cache build | clear | path
    register_cache(sub)
    from .views.drive_commands import register as register_check_drives  # gaitopt check-drives DIR
    register_check_drives(sub)
    from .select_drives import register as register_select_drives  # gaitopt select-drives DIR (re-solves)
    register_select_drives(sub)
    from .sweep.command import register as register_sweep  # gaitopt sweep CONFIG ..., sweep-plot DIR
    register_sweep(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        return _main(argv)
    except KeyboardInterrupt:    # Ctrl-C before the command ran (the parser imports the commands)
        print("gaitopt: interrupted", file=sys.stderr)
        return 130


def _stop_within(exc: BaseException):
    """The signal's stop exception (stop.STOPS) that ``exc`` was raised from or during (a C
    extension that met it in a call wraps it, e.g. casadi's SystemError), or None."""
    from . import stop

    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, stop.STOPS):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


def _stopped(exc) -> int:
    """The one line and exit code of a command stopped by a signal (stop.STOPS ``exc``)."""
    from . import stop

    done = f"; {_WRITTEN[-1]} was written before it" if _WRITTEN else "; no result of this run was written"
    how = "SIGTERM" if isinstance(exc, stop.Terminated) else "SIGINT (Ctrl-C)"
    print(f"gaitopt: interrupted by {how}{stop.where(exc.stage)}{done}", file=sys.stderr)
    return 128 + exc.signal_number


def _main(argv: list[str] | None) -> int:
    from . import stop

    parser = build_parser()
    args = parser.parse_args(argv)
    import warnings as _warnings

    def one_line_warning(message, category, filename, lineno, file=None, line=None):
        print(f"gaitopt: warning: {one_line(message)}", file=sys.stderr)
    shown = _warnings.showwarning
    _warnings.showwarning = one_line_warning       # e.g. solver.jit without a compiler: one line
    try:
        with stop.Stopper(command=True):    # a signal raises at once outside IPOPT's iterations (stop.py)
            return int(args.func(args) or 0)
    except stop.STOPS as exc:     # stopped by a signal at a stage where nothing half-made is kept
        return _stopped(exc)
    except ConfigError as exc:
        print(f"gaitopt: error: {exc}", file=sys.stderr)
        return 2
    except GaitoptError as exc:
        print(f"gaitopt: error: {one_line(exc)}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of ours
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print("gaitopt: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:   # a file or disk fault (no space, a file-size limit, a folder for a file)
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"gaitopt: error: {one_line(where + (exc.strerror or str(exc)))}", file=sys.stderr)
        return 1
    except Exception as exc:  # noqa: BLE001 - one line for users, traceback on --debug
        inner = _stop_within(exc)
        if inner is not None:     # the stop raised inside a C call (casadi's), which wrapped it
            return _stopped(inner)
        if args.debug:
            raise
        print(f"gaitopt: internal error: {type(exc).__name__}: {one_line(exc)} (rerun with --debug for "
              "details)", file=sys.stderr)
        return 1
    finally:
        _warnings.showwarning = shown
        stop.acknowledge()      # an interrupted solve was handled here: written, exit code 130/143


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
