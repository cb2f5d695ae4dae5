"""``gaitopt sweep CONFIG --speed 0.5:3:0.25 ...`` and ``gaitopt sweep-plot DIR`` (registered by cli.py)."""
from __future__ import annotations

import json
import signal
import sys
from pathlib import Path

from ..cliargs import positive_int
from ..errors import ConfigError
from ..problem.schedule import GAITS
from . import axes as A
from . import point as P

SPEC_HELP = "FROM:TO:STEP (TO included when the steps reach it) or a list a,b,c"


def _axes(args, config: dict) -> list[A.Axis]:
    from ..costs import COST_NAMES

    out = []
    if args.speed:
        out.append(A.Axis("speed", A.parse_values("--speed", args.speed), "--speed"))
    if args.step_length:
        out.append(A.Axis("gait.step_length", A.parse_values("--step-length", args.step_length), "--step-length"))
    if args.step_period:
        out.append(A.Axis("gait.step_period", A.parse_values("--step-period", args.step_period), "--step-period"))
    for item in args.vary or []:
        out.append(A.vary_axis(config, item))
    if args.gait:
        out.append(A.Axis("gait.kind", A.parse_names("--gait", args.gait, GAITS), "--gait"))
    if args.cost:
        out.append(A.Axis("cost.name", A.parse_names("--cost", args.cost, COST_NAMES), "--cost"))
    if args.stride:
        out.append(A.Axis("gait.stride", A.parse_names("--stride", args.stride, ("fixed", "optimal")), "--stride"))
    if not out:
        raise ConfigError("sweep", "nothing to sweep: give --speed, --step-length, --step-period, --vary KEY=..., "
                          "--gait, --cost or --stride")
    A.check_gait_axes(out)
    A.check_stride_axes(out, config["gait"]["stride"])
    return out


def _base_config(args):
    """The configuration every point starts from: CONFIG, --preset and --set (as `gaitopt solve`)."""
    import argparse

    from ..cliargs import load_config
    from ..config import resolved

    ns = argparse.Namespace(config=args.config, preset=args.preset, cost=None, solver=None, step_length=None,
                            step_period=None, gait=None, set=args.set, urdf=None, feet=None, lock=None)
    cfg = resolved(load_config(ns))
    if cfg.solver.name != "collocation":
        raise ConfigError("solver.name", f"a sweep solves with collocation (warm starts between points); got "
                          f"{cfg.solver.name!r}")
    if cfg.robot.urdf and Path(cfg.robot.urdf).is_file():     # the same file for workers in other folders
        from dataclasses import replace
        cfg = replace(cfg, robot=replace(cfg.robot, urdf=str(Path(cfg.robot.urdf).resolve())))
    return cfg


def plan(args):
    """(spec, chains of jobs) of the sweep the arguments describe; every point's configuration
    validated (a ConfigError names the first bad one)."""
    from ..config import from_dict, to_dict

    base = _base_config(args)
    base_dict = to_dict(base)
    axes = _axes(args, base_dict)
    points = A.grid(axes)
    jobs = {}
    for p in points:
        s, t = A.gait_of(base_dict, axes, p)
        settings = A.settings_of(axes, p)
        try:
            from ..config import with_settings
            cfg = with_settings(base, settings)
            from_dict(dict(to_dict(cfg), gait=dict(to_dict(cfg)["gait"], step_length=s, step_period=t)))
        except ConfigError as exc:
            where = ", ".join(f"{a.key} = {v}" for a, v in zip(axes, p.values))
            raise ConfigError(exc.field, f"{exc.message} (at the point {where})") from None
        jobs[p.id] = {"id": p.id, "config_json": json.dumps(to_dict(cfg), sort_keys=True),
                      "step_length": float(s), "step_period": float(t), "cold_budget": args.cold_budget,
                      "inputs": {a.key: v for a, v in zip(axes, p.values)}}
    chains = [[jobs[p.id] for p in chain] for chain in A.chains(axes, points, not args.no_continuation)]
    spec = {"config": base_dict, "axes": [{"key": a.key, "values": list(a.values)} for a in axes]}
    return spec, axes, chains


class _Progress:
    """A bar over the points (rich, on a terminal) with the failures counted as they come; one
    line per point otherwise (unless --quiet)."""

    def __init__(self, total: int, done: int, failed: int, quiet: bool):
        self.total, self.done, self.failed, self.quiet = total, done, failed, quiet
        self.bar = None
        if not quiet and sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, \
                TimeRemainingColumn

            self.bar = Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                                TextColumn("[red]{task.fields[failed]} failed"), TimeElapsedColumn(),
                                TimeRemainingColumn(), console=Console(stderr=True))
            self.task = self.bar.add_task("sweep", total=total, completed=done, failed=failed)

    def __enter__(self):
        if self.bar:
            self.bar.start()
        return self

    def __exit__(self, *exc):
        if self.bar:
            self.bar.stop()

    def point(self, res: dict, written: bool) -> None:
        if not written:
            return
        self.done += 1
        row = res["row"]
        self.failed += not row["ok"]
        if self.bar:
            self.bar.update(self.task, completed=self.done, failed=self.failed)
        elif not self.quiet:
            inputs = ", ".join(f"{k} {v}" for k, v in row.items() if k in res.get("inputs_keys", ()))
            state = "ok" if row["ok"] else ("converged, NOT verified" if row["converged"] else "NOT converged")
            print(f"gaitopt: {row['point']} ({self.done}/{self.total}) {inputs}: {row['status']}, {state} "
                  f"({row['iterations']} iterations, {row['wall_time_s']:.1f} s, {row['start']})", file=sys.stderr,
                  flush=True)


def cmd_sweep(args) -> int:
    from . import cluster, schedule
    from .store import Store

    spec, axes, chains = plan(args)
    Store.check(args.out, spec, restart=args.restart)       # before a cluster starts; writes nothing
    total = sum(len(c) for c in chains)
    keys = tuple(a.key for a in axes)
    old_term = signal.getsignal(signal.SIGTERM)

    def on_term(signum, frame):          # SIGTERM between solves: leave through the context managers
        raise SystemExit(128 + signal.SIGTERM)
    signal.signal(signal.SIGTERM, on_term)
    try:
        with cluster.open_client(args.workers, args.scheduler) as client:
            store = Store(args.out, spec, restart=args.restart)
            todo = total - len(store.rows)
            if not args.quiet:
                where = (f"{args.workers} local workers" if args.workers else f"the cluster at {args.scheduler}"
                         if args.scheduler else "this process")
                print(f"gaitopt: sweep of {total} points ({', '.join(f'{a.key} x{len(a.values)}' for a in axes)}) "
                      f"in {len(chains)} chains into {args.out}: {len(store.rows)} done already, {todo} to solve on "
                      f"{where}", file=sys.stderr)
            failed = sum(not r["ok"] for r in store.rows.values())
            with _Progress(total, len(store.rows), failed, args.quiet) as prog:
                def on_point(res, written):
                    res["inputs_keys"] = keys
                    prog.point(res, written)
                schedule.run(client, chains, store, on_point)
        store.write_tables()
    finally:
        signal.signal(signal.SIGTERM, old_term)
    rows = [store.rows[k] for k in sorted(store.rows)]
    bad = [r for r in rows if not r["ok"]]
    print(f"gaitopt: {len(rows)} points in {Path(args.out) / 'points.parquet'} (and points.csv): "
          f"{len(rows) - len(bad)} converged and verified, {len(bad)} not"
          + (f" ({', '.join(r['point'] + ' ' + r['status'] for r in bad[:8])}{', ...' if len(bad) > 8 else ''})"
             if bad else ""), file=sys.stderr if args.quiet else sys.stdout)
    return 1 if bad else 0


def cmd_sweep_plot(args) -> int:
    from ..fileio import check_writable_dir
    from ..views.sweep_plots import write_sweep_plots
    from .store import read_rows

    rows = read_rows(args.dir)
    if not rows:
        raise ConfigError("DIR", f"{args.dir} holds no finished point yet")
    spec = json.loads((Path(args.dir) / "sweep.json").read_text(encoding="utf-8"))["spec"]
    out = args.out or args.dir
    check_writable_dir(out)
    robot = spec["config"]["robot"]
    leg = None if robot.get("urdf") else robot["thigh"]["length"] + robot["shin"]["length"]   # the built-in biped's
    paths = write_sweep_plots(rows, [a["key"] for a in spec["axes"]], out, args.formats, args.dpi,
                              leg_length=leg, gravity=robot["gravity"])
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def register(sub) -> None:
    s = sub.add_parser(
        "sweep", help="solve over a grid of speeds, steps, gaits or configuration values (continuation, "
        "resumable, local or Dask-parallel) into one table",
        description="Solve every point of a grid (the product of the swept axes) and write one row per point "
        "to OUT/points.parquet and OUT/points.csv, each point's solution folder to OUT/points/ID. Each point "
        "starts from its solved neighbour along the first numeric axis (continuation); a point that fails "
        "is solved again from its other neighbour, then cold. Re-running the same command solves only the "
        "points not yet finished; a kill loses no finished point.")
    s.add_argument("config", nargs="?", help="TOML configuration file (default: built-in defaults)")
    s.add_argument("--speed", metavar="SPEC", help=f"speeds in m/s, {SPEC_HELP}; T = S / v at the configured "
                   "(or swept) step length S, or S = v T with --step-period")
    s.add_argument("--step-length", metavar="SPEC", help=f"step lengths S in m, {SPEC_HELP}")
    s.add_argument("--step-period", metavar="SPEC", help=f"step periods T in s, {SPEC_HELP}")
    s.add_argument("--gait", metavar="walk,run", help="gaits to solve at each point (of run, walk, hop, skip)")
    s.add_argument("--cost", metavar="A,B", help="costs to minimise at each point (names as cost.name)")
    s.add_argument("--stride", metavar="fixed,optimal", help="fixed: S and T as given (T = S / v at a swept "
                   "speed); optimal: S and T solved at each speed (gait.stride; T within gait.step_period_min/max)")
    s.add_argument("--vary", action="append", metavar="KEY=SPEC", help="any numeric configuration key, e.g. "
                   f"robot.torso.mass=20:40:5 or robot.drives.knee.gear_ratio=50,80,120 ({SPEC_HELP}; repeatable)")
    s.add_argument("--out", "-o", default="sweep", help="results folder (default: sweep); re-run to resume")
    s.add_argument("--restart", action="store_true", help="discard the points of another configuration in --out")
    s.add_argument("--no-continuation", action="store_true", help="solve every point cold (no warm starts)")
    s.add_argument("--cold-budget", type=positive_int("--cold-budget", 100000), default=P.COLD_BUDGET,
                   metavar="N", help="iterations each solve of a point from scratch may take, or the time that "
                   f"many take at its first ones' pace (default: {P.COLD_BUDGET}); beyond, the point is recorded "
                   "over-budget (a warm start has gaitopt.api.WARM_BUDGET)")
    s.add_argument("--workers", type=positive_int("--workers", 512), help="start a local Dask cluster of N "
                   "worker processes (closed when the sweep ends)")
    s.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="submit to the Dask cluster of this scheduler")
    s.add_argument("--preset", choices=["default", "paper"], help="base configuration")
    s.add_argument("--set", action="append", metavar="KEY=VALUE", help="override any setting (repeatable)")
    s.add_argument("--quiet", "-q", action="store_true", help="no progress, one summary line")
    s.set_defaults(func=cmd_sweep)

    from ..views.commands import _formats

    p = sub.add_parser(
        "sweep-plot", help="cost of transport, mean power and actuator envelopes over a sweep",
        description="From the table of `gaitopt sweep`: per cost, cost of transport and mean power against "
        "the swept variable (walk and run on the same axes, the crossover speed marked; verified points "
        "filled, the others hollow), and per joint the actuator envelope over all points (peak torque "
        "against peak speed, RMS torque).")
    p.add_argument("dir", metavar="DIR", help="the --out folder of `gaitopt sweep`")
    p.add_argument("--out", "-o", metavar="OUT", help="where to write (default: DIR)")
    p.add_argument("--formats", type=_formats, default=("png",), help="png, svg, pdf (default: png)")
    p.add_argument("--dpi", type=positive_int("--dpi", 600), default=120, help="PNG resolution (default: 120)")
    p.set_defaults(func=cmd_sweep_plot)
