"""What a result directory's files must hold, checked when they are read back.

``solution.json`` carries ``schema_version``; ``check_solution`` checks the
type of every field the views, the report and the tables read, so a damaged
or foreign file is refused with one line naming the field instead of failing
deep inside a plot.  Extra fields are allowed (newer writers may add some).
Numbers may be the strings "nan", "inf", "-inf" (JSON has no such numbers).
"""
from __future__ import annotations

import math
from typing import Any, Callable

from ..errors import ConfigError, show

SCHEMA_VERSION = 1
NONFINITE = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}

Check = Callable[[Any, str], None]


class SchemaError(ValueError):
    def __init__(self, where: str, problem: str):
        super().__init__(f"field {where!r} {problem}")


def _is_number(v) -> bool:
    return (isinstance(v, (int, float)) and not isinstance(v, bool)) or (isinstance(v, str) and v in NONFINITE)


def number(v, where):
    if not _is_number(v):
        raise SchemaError(where, f"must be a number, got {show(v)}")


def positive(v, where):
    if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
        raise SchemaError(where, f"must be a finite number > 0, got {show(v)}")


def fraction(v, where):
    if not (isinstance(v, (int, float)) and not isinstance(v, bool) and 0 < v <= 1):
        raise SchemaError(where, f"must be a number in (0, 1], got {show(v)}")


def integer(v, where):
    if not (isinstance(v, int) and not isinstance(v, bool)):
        raise SchemaError(where, f"must be an integer, got {show(v)}")


def string(v, where):
    if not isinstance(v, str):
        raise SchemaError(where, f"must be a string, got {show(v)}")


def name(v, where):
    if not (isinstance(v, str) and v and len(v) <= 200 and v.isprintable()):
        raise SchemaError(where, f"must be a short printable name, got {show(v)}")


def boolean(v, where):
    if not isinstance(v, bool):
        raise SchemaError(where, f"must be true or false, got {show(v)}")


def anything(v, where):
    return None


def list_of(item: Check) -> Check:
    def check(v, where):
        if not isinstance(v, list):
            raise SchemaError(where, f"must be a list, got {show(v)}")
        for i, x in enumerate(v):
            item(x, f"{where}[{i}]")
    return check


def map_of(value: Check) -> Check:
    def check(v, where):
        if not isinstance(v, dict):
            raise SchemaError(where, f"must be a table, got {show(v)}")
        for k, x in v.items():
            value(x, f"{where}.{k}")
    return check


def table(**spec: Check) -> Check:
    def check(v, where):
        if not isinstance(v, dict):
            raise SchemaError(where or "solution", f"must be a table, got {show(v)}")
        for key, sub in spec.items():
            at = f"{where}.{key}" if where else key
            if key not in v:
                raise SchemaError(at, "is missing")
            sub(v[key], at)
    return check


SOLUTION = table(
    schema_version=integer,
    config=table(gait=table(step_length=positive, step_period=positive, alpha_min=number, alpha_max=number),
                 constraints=table(mu=positive)),
    status=name, success=boolean, verified=boolean, failed_checks=list_of(name), message=string,
    solver=name, iterations=integer, solve_time_s=number, alpha=fraction,
    cost=table(name=name, objective=number),
    costs=map_of(table(value=number, unit=string)),
    mirror=map_of(name), verification=map_of(number),
    actuators=map_of(map_of(number)), actuator_types=map_of(map_of(number)),
    total_mean_power_W=number, cost_of_transport=number,
    joints=list_of(name), stance_foot=name, paper_table_iii=map_of(anything),
    base=list_of(name), contacts=list_of(name), contact_mirror=map_of(name),
    phases=list_of(table(name=name, contacts=list_of(name), start_s=number, duration_s=number)),
)


# optional (written by a solve that has the solver's multipliers: results/limits.py)
BINDING_LIMITS = list_of(table(limit=name, value=number, unit=string, sensitivity=number, text=string))


def mesh(v, where):
    """A phase's normalised knot positions: increasing numbers from 0 to 1 (transcription/sampling.py)."""
    list_of(number)(v, where)
    m = [float(x) for x in v]
    if len(m) < 2 or not all(map(math.isfinite, m)) or m[0] != 0 or m[-1] != 1 or any(b <= a for a, b in zip(m, m[1:])):
        raise SchemaError(where, "must be increasing knot positions from 0 to 1")


def check_solution(sol: Any, path: str) -> dict:
    """``sol`` (parsed solution.json) if it is a result this gaitopt can read; else ConfigError
    (one line, field named)."""
    if isinstance(sol, dict) and "schema_version" in sol and sol["schema_version"] != SCHEMA_VERSION:
        raise ConfigError("DIR", f"{path!r} has schema_version {show(sol['schema_version'])}; this gaitopt "
                          f"reads version {SCHEMA_VERSION}: solve again with this version")
    if isinstance(sol, dict) and "schema_version" not in sol and "config" in sol:
        raise ConfigError("DIR", f"{path!r} has no schema_version (written by gaitopt 0.1 or another "
                          "program): solve again with this version")
    try:
        SOLUTION(sol, "")
        joints = sol["joints"]
        if not joints or len(set(joints)) != len(joints):
            raise SchemaError("joints", "must list each joint once")
        mirror = sol["mirror"]
        for j, m in mirror.items():
            if j not in joints or m not in joints or mirror.get(m) != j:
                raise SchemaError(f"mirror.{j}", "must pair joints of 'joints' both ways")
        for i, ph in enumerate(sol["phases"]):
            if "mesh" in ph:                     # written since non-uniform meshes (optional)
                mesh(ph["mesh"], f"phases[{i}].mesh")
        if "binding_limits" in sol:
            BINDING_LIMITS(sol["binding_limits"], "binding_limits")
        if "step_width_m" in sol:                # 3-D results (optional)
            number(sol["step_width_m"], "step_width_m")
        g = sol["config"]["gait"]
        if not 0 < float(NONFINITE.get(g["alpha_min"], g["alpha_min"])) <= 1:
            raise SchemaError("config.gait.alpha_min", f"must lie in (0, 1], got {show(g['alpha_min'])}")
    except SchemaError as exc:
        raise ConfigError("DIR", f"{path!r} is not a gaitopt solution: {exc}") from None
    return sol
