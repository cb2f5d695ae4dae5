"""argparse helpers shared by gaitopt's commands (cli.py, cache_command.py, views/commands.py,
replay/command.py): the problem options and the configuration they make, and bounded numbers.

Its own module, below every command and above config alone, so that a command adds these
options without importing cli.py, which imports every command to register it.
"""
from __future__ import annotations

import argparse
import tomllib

from .errors import ConfigError, show


def parse_set(items: list[str]) -> dict:
    """``--set robot.thigh.mass=8`` → nested dict (values parsed as TOML).

    A key set twice takes the last value; a key used both as a value and as a
    table (``robot=3`` and ``robot.thigh.mass=8``) is refused."""
    out: dict = {}
    for item in items:
        if "=" not in item:
            raise ConfigError("--set", f"{show(item)} is not KEY=VALUE (e.g. robot.thigh.mass=8)")
        key, value = item.split("=", 1)
        parts = [p.strip() for p in key.split(".")]
        if not all(parts):
            raise ConfigError("--set", f"{show(key)} is not a dotted key such as robot.thigh.mass")
        try:
            parsed = tomllib.loads(f"v = {value}")["v"]
        except ValueError:  # TOMLDecodeError, or an integer of more than 4300 digits
            parsed = value  # bare words are strings: cost.name=net-work
        node = out
        for i, p in enumerate(parts[:-1]):
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ConfigError("--set", f"{'.'.join(parts[:i + 1])} is given a value and also used as a "
                                  f"table ({'.'.join(parts)}); set one or the other")
        if isinstance(node.get(parts[-1]), dict) and not isinstance(parsed, dict):
            raise ConfigError("--set", f"{'.'.join(parts)} is used as a table and also given a value; set "
                              "one or the other")
        node[parts[-1]] = parsed
    return out


def _merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def load_config(args):
    """The Config a command's arguments make: its TOML file, then the options, then ``--set``."""
    from . import config as C

    data = C.read_toml(args.config) if args.config else {}
    if args.config:
        _relative_to(data, args.config)
    over: dict = {}
    if args.preset:
        over["preset"] = args.preset
    if args.cost:
        over.setdefault("cost", {})["name"] = args.cost
    if args.solver:
        over.setdefault("solver", {})["name"] = args.solver
    if getattr(args, "starts", None):
        over.setdefault("solver", {})["starts"] = [v.strip() for v in args.starts.split(",")]
    if getattr(args, "optimize", None):
        over.setdefault("design", {})["optimize"] = [v.strip() for v in args.optimize.split(",")]
    if args.step_length is not None:
        over.setdefault("gait", {})["step_length"] = args.step_length
    if args.step_period is not None:
        over.setdefault("gait", {})["step_period"] = args.step_period
    if getattr(args, "gait", None):
        over.setdefault("gait", {})["kind"] = args.gait
    if getattr(args, "stride", None):
        over.setdefault("gait", {})["stride"] = args.stride
    robot = _robot_options(args)
    if robot:
        over["robot"] = robot
    data = _merge(_merge(data, over), parse_set(args.set or []))
    return C.from_dict(data)


def _relative_to(data: dict, config_path: str) -> None:
    """A relative robot.urdf in a TOML file is relative to that file."""
    from pathlib import Path

    urdf = (data.get("robot") or {}).get("urdf") if isinstance(data.get("robot"), dict) else None
    if isinstance(urdf, str) and ":" not in urdf and not Path(urdf).is_absolute():
        cand = Path(config_path).parent / urdf
        if cand.is_file() and not Path(urdf).is_file():
            data["robot"]["urdf"] = str(cand)


def _robot_options(args) -> dict:
    """--urdf, --feet, --lock → the [robot] table."""
    out: dict = {}
    if getattr(args, "urdf", None):
        out["urdf"] = args.urdf
    if getattr(args, "feet", None):
        feet = [f.strip() for f in args.feet.split(",")]
        if len(feet) != 2 or not all(feet):
            raise ConfigError("--feet", f"{args.feet!r} is not LEFT_FRAME,RIGHT_FRAME")
        out["feet"] = feet
    for item in getattr(args, "lock", None) or []:
        name, sep, value = item.partition("=")
        try:
            angle = float(value)
        except ValueError:
            angle = None
        if not sep or not name.strip() or angle is None:
            raise ConfigError("--lock", f"{item!r} is not JOINT=ANGLE (rad), e.g. FL_HAA=0")
        out.setdefault("lock", {})[name.strip()] = angle
    if getattr(args, "legs_only", None) is not None:
        out["legs_only"] = args.legs_only
    if getattr(args, "base", None) is not None:
        out["base"] = args.base
    return out


def add_problem_options(s, gait: bool = True) -> None:
    """The options of a command that builds a problem (solve, compare-gaits, config, cache build),
    read by :func:`load_config`; without ``gait`` no ``--gait`` (compare-gaits solves both)."""
    s.add_argument("--step-length", type=float, help="step length S in m (overrides gait.step_length)")
    s.add_argument("--step-period", type=float, help="step period T in s (overrides gait.step_period)")
    s.add_argument("--stride", metavar="{fixed,optimal}", help="fixed: S and T as given; optimal: T solved within "
                   "gait.step_period_min/max at the speed S/T, S = v T (overrides gait.stride)")
    if gait:
        s.add_argument("--gait", metavar="{run,walk,hop,skip}", help="run: stance then flight (alpha free); walk: "
                       "single support, inelastic touchdown, no flight (alpha = 1); hop: stance then flight, "
                       "landing on the same foot; skip: step and hop on one foot, then the other "
                       "(overrides gait.kind)")
    s.add_argument("--urdf", metavar="PATH", help="your robot's URDF (or example-robot-data:NAME); with the "
                   "planar base, joints not about the pitch axis are locked (overrides robot.urdf)")
    s.add_argument("--base", choices=("planar", "floating"), help="planar: the sagittal model (x, z, pitch); "
                   "floating: the 3-D free-floating base (x, y, z, roll, pitch, yaw), every leg joint actuated "
                   "(overrides robot.base)")
    s.add_argument("--feet", metavar="LEFT,RIGHT", help="the two point-foot frames of --urdf (default: the "
                   "links named *foot*)")
    s.add_argument("--lock", action="append", metavar="JOINT=ANGLE",
                   help="make JOINT fixed at ANGLE rad (repeatable; overrides robot.lock)")
    s.add_argument("--legs-only", action=argparse.BooleanOptionalAction, default=None,
                   help="lock every joint of --urdf off the paths from its root link to the feet: torso, "
                   "arms, head (default; --no-legs-only actuates every pitch joint; robot.legs_only)")
    s.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override any setting, e.g. --set robot.thigh.mass=8 (repeatable)")


def positive_int(name, hi: int):
    """An argparse ``type``: an integer from 1 to ``hi`` (``name``, the option, in its message)."""
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer (got {show(text)})") from None
        if not 1 <= v <= hi:
            raise argparse.ArgumentTypeError(f"{name} must be between 1 and {hi} (got {v})")
        return v
    return parse


def positive_float(name, lo: float, hi: float):
    """An argparse ``type``: a number from ``lo`` to ``hi`` (``name``, the option, in its message)."""
    def parse(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number (got {show(text)})") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{name} must be between {lo:g} and {hi:g} (got {v})")
        return v
    return parse
