"""``gaitopt`` command line: a thin layer over :func:`gaitopt.solve` and the views.

Exit codes: 0 solved and verified · 1 solver failed or verification outside
tolerance (files are still written) · 2 bad input (one line names the field).
"""
from __future__ import annotations

import argparse
import sys
import tomllib

from . import __version__
from .errors import ConfigError, GaitoptError

EPILOG = "Exit codes: 0 solved and verified, 1 not converged or not verified (files still written), 2 bad input."


def _parse_set(items: list[str]) -> dict:
    """``--set robot.thigh.mass=8`` → nested dict (values parsed as TOML)."""
    out: dict = {}
    for item in items:
        if "=" not in item:
            raise ConfigError("--set", f"{item!r} is not KEY=VALUE (e.g. robot.thigh.mass=8)")
        key, value = item.split("=", 1)
        try:
            parsed = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            parsed = value  # bare words are strings: cost.name=net-work
        node = out
        parts = key.strip().split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = parsed
    return out


def _merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _load_config(args):
    from . import config as C

    data = C.read_toml(args.config) if args.config else {}
    over: dict = {}
    if args.preset:
        over["preset"] = args.preset
    if args.cost:
        over.setdefault("cost", {})["name"] = args.cost
    if args.solver:
        over.setdefault("solver", {})["name"] = args.solver
    if args.step_length is not None:
        over.setdefault("gait", {})["step_length"] = args.step_length
    if args.step_period is not None:
        over.setdefault("gait", {})["step_period"] = args.step_period
    data = _merge(_merge(data, over), _parse_set(args.set or []))
    return C.from_dict(data)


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


def _bound_note(alpha: float, gait) -> str:
    if alpha >= gait.alpha_max - 1e-6:
        return " (at its bound gait.alpha_max)"
    if alpha <= gait.alpha_min + 1e-6:
        return " (at its bound gait.alpha_min)"
    return ""


def print_summary(sol, out=None) -> None:
    from .results.actuators import format_table, is_paper_case

    v = sol.verification
    w = (out or sys.stdout).write
    w(f"status: {sol.status} ({'converged' if sol.success else 'NOT converged'}), solver {sol.solver}, "
      f"{sol.iterations} iterations, {sol.solve_time_s:.1f} s\n")
    if sol.message:
        w(f"  {sol.message}\n")
    cfg = sol.config
    w(f"gait: S = {cfg.gait.step_length} m, T = {cfg.gait.step_period} s ({cfg.gait.speed:.3g} m/s), "
      f"support ratio alpha = {sol.alpha:.4f}{_bound_note(sol.alpha, cfg.gait)}\n")
    w(f"cost minimised: {sol.cost_name} (objective {sol.objective:.6g}, incl. regularisation "
      f"{cfg.cost.regularization:g} W/(N m)^2)\n")
    w("every cost over the step: " + ", ".join(
        f"{k} {val:.4g} {'(N m)^2' if k == 'torque-squared' else 'W'}" for k, val in sol.costs.items()) + "\n\n")
    w(format_table(sol.actuator_types, sol.total_mean_power_W, paper=is_paper_case(cfg)) + "\n")
    w(f"cost of transport (positive mechanical work): {sol.cost_of_transport:.4g}\n\n")
    w("verification:\n")
    w(f"  re-integration defect per interval   {v['interval_position_defect']:.2e} m|rad, "
      f"{v['interval_velocity_defect']:.2e} m/s|rad/s\n")
    w(f"  re-integration defect over a phase   {v['reintegration_position_defect']:.2e} m|rad, "
      f"{v['reintegration_velocity_defect']:.2e} m/s|rad/s (open loop, amplified by instability)\n")
    w(f"  energy balance residual              {v['energy_balance_residual_W']:+.3e} W  (actuator work "
      f"{v['actuator_work_W']:.4g} W, impact loss {v['impact_loss_W']:.4g} W, energy change "
      f"{v['energy_change_W']:.2e} W)\n")
    w(f"  periodicity residual                 {v['periodicity_q']:.1e} (q), {v['periodicity_v']:.1e} (v)\n")
    w(f"  stance foot drift                    {v['stance_foot_drift']:.2e} m\n")
    w(f"  least normal force                   {v['min_normal_force_N']:.4g} N; landing impulse "
      f"{v['landing_impulse_normal_Ns']:.4g} N s\n")
    w(f"  largest friction ratio               {v['max_friction_ratio']:.3g} (stance), "
      f"{v['landing_friction_ratio']:.3g} (landing); mu = {cfg.constraints.mu}\n")
    w(f"  least foot clearance                 {v['min_foot_clearance_m']:.2e} m; swing foot above its "
      f"required height (peak {cfg.constraints.swing_height:g} m) by >= {v['min_swing_height_margin_m']:.2e} m\n")
    w(f"  largest torque / speed vs limit      {v['max_torque_ratio']:.3f} / {v['max_speed_ratio']:.3f}\n")
    if sol.failed_checks:
        w(f"VERIFICATION FAILED: {', '.join(sol.failed_checks)}\n")
    else:
        w("verification: all checks within tolerance\n")


def cmd_solve(args) -> int:
    from .api import solve
    from .results.io import write_outputs

    cfg = _load_config(args)
    prog, cb = _progress(args.quiet)
    if prog:
        with prog:
            sol = solve(cfg, progress=cb)
    else:
        sol = solve(cfg)
    paths = write_outputs(sol, args.out)
    if not args.quiet:
        print_summary(sol)
        print(f"\nwrote {', '.join(str(p) for p in paths.values())}")
    if getattr(args, "report", False):
        from .views import report
        path = report.write_report(args.out)
        if not args.quiet:
            print(f"wrote {path}")
    return 0 if sol.ok else 1


def cmd_config(args) -> int:
    from .config import preset
    from .tomlio import dumps

    sys.stdout.write(dumps(preset(args.preset or "default")))
    return 0


def _add_view_commands(sub) -> None:
    try:
        from .views import commands
    except ImportError:
        return
    commands.register(sub)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="gaitopt", description="Minimum-energy periodic running gaits for biped robots.",
                                epilog=EPILOG)
    p.add_argument("--version", action="version", version=f"gaitopt {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks of unexpected errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    s = sub.add_parser("solve", help="solve a gait and write robot.urdf, trajectory.csv, solution.json",
                       description="Solve the periodic minimum-energy running gait (default: the paper's "
                       "Table I robot and Table II gait) and write robot.urdf, trajectory.csv and "
                       "solution.json to --out.", epilog=EPILOG)
    s.add_argument("config", nargs="?", help="TOML configuration file (default: built-in defaults; "
                   "`gaitopt config` prints them)")
    s.add_argument("--out", "-o", default="out", help="output directory (default: out)")
    s.add_argument("--preset", choices=["default", "paper"], help="base configuration: 'paper' mirrors "
                   "the paper's formulation (net work with regeneration, no contact constraints)")
    s.add_argument("--cost", choices=["net-work", "positive-work", "electrical", "torque-squared"],
                   help="cost to minimise (overrides cost.name)")
    s.add_argument("--solver", choices=["collocation", "adjoint-cg"], help="solution method (overrides solver.name)")
    s.add_argument("--step-length", type=float, help="step length S in m (overrides gait.step_length)")
    s.add_argument("--step-period", type=float, help="step period T in s (overrides gait.step_period)")
    s.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override any setting, e.g. --set robot.thigh.mass=8 (repeatable)")
    s.add_argument("--quiet", "-q", action="store_true", help="no progress and no summary")
    s.add_argument("--report", action="store_true", help="also write report.html to --out")
    s.set_defaults(func=cmd_solve)
    c = sub.add_parser("config", help="print a configuration as TOML (a starting point for your robot)")
    c.add_argument("--preset", choices=["default", "paper"], help="which preset (default: default)")
    c.set_defaults(func=cmd_config)
    _add_view_commands(sub)
    from .replay.command import register as register_replay  # gaitopt replay (MuJoCo)
    register_replay(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"gaitopt: error: {exc}", file=sys.stderr)
        return 2
    except GaitoptError as exc:
        print(f"gaitopt: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of ours
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print("gaitopt: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - one line for users, traceback on --debug
        if args.debug:
            raise
        print(f"gaitopt: internal error: {type(exc).__name__}: {exc} (rerun with --debug for details)",
              file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
