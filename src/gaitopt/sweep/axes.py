"""The swept variables (axes) of ``gaitopt sweep``, the grid of points and its continuation chains.

An axis is a configuration key and its values: ``--speed 0.5:3.0:0.25`` (from, to, step; the end
included when the steps reach it) or a list ``0.5,1,2``.  Speed is not a key of its own: at each
speed the step period is T = S / v with the step length S of the point (or S = v T with
``--step-period``).  The grid is every combination of the axes' values.  ``--stride fixed,optimal``
solves each speed with S, T as given or with both free at v = S/T (gait.stride).  Points that differ only in
the first numeric axis (the *continuation axis*) form a chain, in increasing order of it: each
point of a chain starts from its solved neighbour.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from ..errors import ConfigError, show

MAX_POINTS = 10_000     # a sweep of more points is a typing error (a step of 0.0001, say)

GAIT_KEYS = ("speed", "gait.step_length", "gait.step_period")


@dataclass(frozen=True)
class Axis:
    key: str                 # "speed" or a dotted configuration key (gait.kind, robot.torso.mass, ...)
    values: tuple
    option: str              # the command-line option that gave it (for messages)

    @property
    def numeric(self) -> bool:
        return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in self.values)


def parse_values(option: str, text: str) -> tuple[float, ...]:
    """``A:B:STEP`` (A, A+STEP, ..., up to B included) or ``a,b,c``: the numbers of an axis."""
    text = text.strip()
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise ConfigError(option, f"{show(text)} is not a range FROM:TO:STEP (e.g. 0.5:3.0:0.25) or a list a,b,c")
        lo, hi, step = (_number(option, p) for p in parts)
        if not step > 0:
            raise ConfigError(option, f"the range {show(text)} has a step of {step:g}; give a positive step")
        if hi < lo:
            raise ConfigError(option, f"the range {show(text)} has no points (it ends below its start); "
                              "write FROM:TO:STEP with FROM <= TO")
        n = math.floor((hi - lo) / step + 1e-9) + 1
        if n > MAX_POINTS:
            raise ConfigError(option, f"the range {show(text)} has {n} points; at most {MAX_POINTS}: a larger step")
        return tuple(round(lo + i * step, 12) for i in range(n))
    items = [p.strip() for p in text.split(",") if p.strip()]
    if not items:
        raise ConfigError(option, f"{show(text)} has no points; give FROM:TO:STEP or a list a,b,c")
    values = tuple(_number(option, p) for p in items)
    if len(set(values)) != len(values):
        raise ConfigError(option, f"{show(text)} lists a value twice; give each once")
    return values


def _number(option: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ConfigError(option, f"{show(text)} is not a number") from None
    if not math.isfinite(v):
        raise ConfigError(option, f"{show(text)} is not a finite number")
    return v


def parse_names(option: str, text: str, allowed) -> tuple[str, ...]:
    names = tuple(p.strip() for p in text.split(",") if p.strip())
    if not names:
        raise ConfigError(option, f"{show(text)} names nothing; give a list such as {','.join(allowed)}")
    for n in names:
        if n not in allowed:
            raise ConfigError(option, f"unknown value {show(n)}; allowed: {', '.join(allowed)}")
    if len(set(names)) != len(names):
        raise ConfigError(option, f"{show(text)} names a value twice")
    return names


def lookup(config: dict, key: str):
    """The value at dotted ``key`` of a configuration dict (config.to_dict), or a ConfigError."""
    node = config
    parts = key.split(".")
    for i, p in enumerate(parts):
        if not isinstance(node, dict) or p not in node:
            where = ".".join(parts[:i]) or "the configuration"
            allowed = ", ".join(sorted(node)) if isinstance(node, dict) else "none (it is a value)"
            raise ConfigError("--vary", f"{key} is not a configuration key ({p!r} is not in {where}; there: "
                              f"{allowed})")
        node = node[p]
    return node


def vary_axis(config: dict, item: str) -> Axis:
    """``--vary KEY=SPEC``: an axis over a numeric configuration key."""
    key, sep, spec = item.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError("--vary", f"{show(item)} is not KEY=FROM:TO:STEP or KEY=a,b,c "
                          "(e.g. robot.torso.mass=20:40:5)")
    if key in ("speed", "gait.speed"):
        raise ConfigError("--vary", "sweep the speed with --speed")
    current = lookup(config, key)
    if isinstance(current, bool) or not isinstance(current, (int, float)):
        what = "unset" if current is None else f"{type(current).__name__} {show(current)}"
        raise ConfigError("--vary", f"{key} is not a numeric setting (it is {what}); --vary takes numbers "
                          "(--gait and --cost take names)")
    values = parse_values(f"--vary {key}", spec)
    if isinstance(current, int):
        if any(v != int(v) for v in values):
            raise ConfigError(f"--vary {key}", f"{key} is an integer setting; got {show(spec)}")
        values = tuple(int(v) for v in values)
    return Axis(key, values, f"--vary {key}")


@dataclass(frozen=True)
class Point:
    index: int
    values: tuple            # one per axis, in the axes' order

    @property
    def id(self) -> str:
        return f"p{self.index:04d}"


def grid(axes: list[Axis]) -> list[Point]:
    points = [Point(i, combo) for i, combo in enumerate(itertools.product(*(a.values for a in axes)))]
    if len(points) > MAX_POINTS:
        raise ConfigError("sweep", f"the grid has {len(points)} points; at most {MAX_POINTS}")
    return points


def continuation_axis(axes: list[Axis]) -> int | None:
    """The index of the axis chains run along: the first numeric one of several values, else the
    first numeric one (None: no numeric axis)."""
    numeric = [i for i, a in enumerate(axes) if a.numeric]
    return next((i for i in numeric if len(axes[i].values) > 1), numeric[0] if numeric else None)


def chains(axes: list[Axis], points: list[Point], continuation: bool = True) -> list[list[Point]]:
    """The points in chains: those equal but for the continuation axis, in its increasing order
    (without ``continuation``, or without a numeric axis: each point a chain of its own)."""
    along = continuation_axis(axes) if continuation else None
    if along is None:
        return [[p] for p in points]
    groups: dict[tuple, list[Point]] = {}
    for p in points:
        groups.setdefault(p.values[:along] + p.values[along + 1:], []).append(p)
    return [sorted(g, key=lambda p: p.values[along]) for g in groups.values()]


def gait_of(config: dict, axes: list[Axis], point: Point) -> tuple[float, float]:
    """(S, T) of a point: the swept or configured step length and period, T = S / v or S = v T
    at a swept speed."""
    given = dict(zip((a.key for a in axes), point.values))
    g = config["gait"]
    s = given.get("gait.step_length", g["step_length"])
    t = given.get("gait.step_period", g["step_period"])
    if "speed" in given:
        v = given["speed"]
        if "gait.step_period" in given:
            return v * t, t
        return s, s / v
    return s, t


def settings_of(axes: list[Axis], point: Point) -> dict:
    """The point's configuration keys other than the gait's S, T and speed, as a nested table."""
    out: dict = {}
    for a, v in zip(axes, point.values):
        if a.key in GAIT_KEYS:
            continue
        node = out
        *head, last = a.key.split(".")
        for p in head:
            node = node.setdefault(p, {})
        node[last] = v
    return out


def check_gait_axes(axes: list[Axis]) -> None:
    keys = [a.key for a in axes]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise ConfigError("sweep", f"{dup} is swept twice; give it once")
    if {"speed", "gait.step_length", "gait.step_period"} <= set(keys):
        raise ConfigError("--speed", "speed, step length and step period cannot all be swept (v = S/T); "
                          "sweep two of them")
    for a in axes:
        if a.key in GAIT_KEYS and any(v <= 0 for v in a.values):
            bad = min(a.values)
            raise ConfigError(a.option, f"must be positive (got {bad:g}); speeds, step lengths and periods "
                              "are > 0")


def check_stride_axes(axes: list[Axis], configured: str) -> None:
    """An optimal stride solves S and T at each speed: a swept step length or period would only
    move its start, so it is refused with one."""
    strides = next((a.values for a in axes if a.key == "gait.stride"), (configured,))
    if "optimal" not in strides:
        return
    for a in axes:
        if a.key in ("gait.step_length", "gait.step_period"):
            raise ConfigError(a.option, "an optimal stride (gait.stride = optimal) solves S and T at each speed; "
                              "sweep --speed instead, or use --stride fixed")
