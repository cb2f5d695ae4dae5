"""CLI subcommands ``plot``, ``snapshots``, ``animate``, ``report`` (registered by gaitopt.cli).

Each reads only DIR/{trajectory.csv, solution.json, robot.urdf} and writes
into ``--out`` (default: DIR).  A missing or incomplete DIR is a ConfigError:
one line naming the missing file, exit code 2.
"""
from __future__ import annotations

import argparse

from ..errors import ConfigError

DIR_HELP = "output directory of `gaitopt solve` (holds trajectory.csv, solution.json, robot.urdf)"


def _positive_int(name):
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer (got {text!r})") from None
        if v < 1:
            raise argparse.ArgumentTypeError(f"{name} must be at least 1 (got {v})")
        return v
    return parse


def _positive_float(name):
    def parse(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number (got {text!r})") from None
        if not v > 0:
            raise argparse.ArgumentTypeError(f"{name} must be positive (got {v})")
        return v
    return parse


def _formats(text: str) -> tuple[str, ...]:
    fmts = tuple(f.strip().lower() for f in text.split(",") if f.strip())
    bad = [f for f in fmts if f not in ("png", "svg", "pdf")]
    if bad or not fmts:
        raise argparse.ArgumentTypeError(f"formats are a comma list of png, svg, pdf (got {text!r})")
    return fmts


def _common(p, formats: bool = True) -> None:
    p.add_argument("dir", metavar="DIR", help=DIR_HELP)
    p.add_argument("--out", "-o", metavar="OUT", help="where to write (default: DIR)")
    if formats:
        p.add_argument("--formats", type=_formats, default=("png", "svg"),
                       help="comma-separated image formats: png, svg, pdf (default: png,svg)")
        p.add_argument("--dpi", type=_positive_int("--dpi"), default=150,
                       help="PNG resolution in dots per inch (default: 150)")


def _print(paths) -> None:
    print("wrote " + ", ".join(str(p) for p in paths))


def cmd_plot(args) -> int:
    from .data import load_run
    from .plots import write_plots

    run = load_run(args.dir)
    _print(write_plots(run, args.out or args.dir, args.steps, args.formats, args.dpi))
    return 0


def cmd_snapshots(args) -> int:
    from .data import load_run
    from .snapshots import write_snapshots

    if args.spread < 0:
        raise ConfigError("--spread", f"must be ≥ 0 m (got {args.spread})")
    run = load_run(args.dir)
    _print(write_snapshots(run, args.out or args.dir, args.steps, args.frames, args.spread, args.formats,
                           args.dpi))
    return 0


def cmd_animate(args) -> int:
    from .animate import ffmpeg_path, write_animation
    from .data import load_run

    run = load_run(args.dir)
    paths = write_animation(run, args.out or args.dir, args.steps, args.fps, args.speed, args.dpi,
                            mp4=not args.no_mp4)
    _print(paths)
    if not args.no_mp4 and ffmpeg_path() is None:
        print("no MP4: no ffmpeg found (pip install imageio-ffmpeg to get one)")
    return 0


def cmd_report(args) -> int:
    from pathlib import Path

    from .report import write_report

    dest = Path(args.out or args.dir) / "report.html"
    _print([write_report(args.dir, dest, steps=args.steps, anim_steps=args.animation_steps, fps=args.fps)])
    return 0


def register(sub) -> None:
    """Add the view subcommands to the ``gaitopt`` subparsers ``sub``."""
    p = sub.add_parser(
        "plot", help="time plots: joint angles, velocities, torques, powers, contact force, base motion",
        description="Write the time plots of a solved gait as OUT/<name>.png (and .svg): joint_angles, "
        "joint_velocities, joint_torques, joint_powers (the paper's Figs. 3-6), ground_reaction_force "
        "(with the friction cone ±mu Fz) and base_motion (hip height, torso pitch). Stance is shaded, "
        "landing impacts are marked.")
    _common(p)
    p.add_argument("--steps", type=_positive_int("--steps"), default=1,
                   help="number of steps to show, continued by the left/right symmetry (default: 1)")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser(
        "snapshots", help="stick-figure snapshots of the running motion (the paper's Fig. 7)",
        description="Write OUT/snapshots.png (and .svg): stick figures at evenly spaced times, the ground, "
        "the stance foot (triangle) and the centre-of-mass path.")
    _common(p)
    p.add_argument("--steps", type=_positive_int("--steps"), default=1, help="steps to cover (default: 1)")
    p.add_argument("--frames", type=_positive_int("--frames"), default=9,
                   help="number of snapshots, first and last included (default: 9)")
    p.add_argument("--spread", type=float, default=0.2,
                   help="extra x offset in m added per snapshot so they do not overlap; 0 draws every "
                   "figure at its true position (default: 0.2)")
    p.set_defaults(func=cmd_snapshots)

    p = sub.add_parser(
        "animate", help="animated GIF (and MP4 if ffmpeg is available) of several steps of running",
        description="Write OUT/animation.gif (and OUT/animation.mp4 when an ffmpeg executable is on PATH "
        "or comes with the pip package imageio-ffmpeg) with the ground, the contact foot and a "
        "time/step/phase caption. Real time by default.")
    _common(p, formats=False)
    p.add_argument("--steps", type=_positive_int("--steps"), default=4, help="steps to animate (default: 4)")
    p.add_argument("--fps", type=_positive_float("--fps"), default=25.0,
                   help="frames per second of the file (default: 25)")
    p.add_argument("--speed", type=_positive_float("--speed"), default=1.0,
                   help="playback speed relative to real time, 0.25 = slow motion (default: 1)")
    p.add_argument("--dpi", type=_positive_int("--dpi"), default=100,
                   help="resolution in dots per inch (default: 100, 720 px wide)")
    p.add_argument("--no-mp4", action="store_true", help="write only the GIF")
    p.set_defaults(func=cmd_animate)

    p = sub.add_parser(
        "report", help="one self-contained HTML report (OUT/report.html)",
        description="Write OUT/report.html: status, verification figures, the actuator table beside the "
        "paper's Table III, every plot, the snapshots, the animation and the configuration. Images are "
        "inlined; it needs no network and no other file.")
    p.add_argument("dir", metavar="DIR", help=DIR_HELP)
    p.add_argument("--out", "-o", metavar="OUT", help="directory for report.html (default: DIR)")
    p.add_argument("--steps", type=_positive_int("--steps"), default=2,
                   help="steps shown in the time plots (default: 2, one stride)")
    p.add_argument("--animation-steps", type=_positive_int("--animation-steps"), default=4,
                   help="steps in the animation (default: 4)")
    p.add_argument("--fps", type=_positive_float("--fps"), default=25.0, help="animation frame rate (default: 25)")
    p.set_defaults(func=cmd_report)
