"""The Python API's arguments checked before any work starts (api.py, results/io.py): a wrong
type is a ``TypeError`` naming the argument and what it takes, a wrong value a
:class:`~gaitopt.errors.ConfigError` naming it, never a KeyError or IndexError from deep inside
a solve.  (``write_outputs`` checks its own: results/io.py.)"""
from __future__ import annotations

import math
import numbers
from collections.abc import Mapping

import numpy as np

from .errors import ConfigError, show


def _kind(value) -> str:
    return type(value).__name__


def progress(value) -> None:
    """``progress``: None or a callable ``(iteration, objective, violation)``."""
    if value is not None and not callable(value):
        raise TypeError(f"progress: expected None or a callable (iteration, objective, violation); got "
                        f"{_kind(value)}")


def length(name: str, value, unit: str) -> float | None:
    """A step length or period: None (the config's) or a positive finite real number (not a
    bool, which Python counts as 1)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name}: expected a number in {unit} or None; got {_kind(value)} {show(value)}")
    v = float(value)
    if not math.isfinite(v) or v <= 0:
        raise ConfigError(name, f"got {show(value)}; must be a positive number of {unit}")
    return v


def mesh(value, phases) -> dict | None:
    """``mesh``: None or, for each phase, knot positions rising from 0 to 1 (at least 4 intervals)."""
    if value is None:
        return None
    if not isinstance(value, dict):
        raise TypeError(f"mesh: expected None or a dict of phase name -> knot positions in [0, 1]; got "
                        f"{_kind(value)}")
    names = [ph.name for ph in phases]
    missing = [n for n in names if n not in value]
    extra = [k for k in value if k not in names]
    if missing or extra:
        raise ConfigError("mesh", f"its phases are {show(list(value))}; this gait's are {', '.join(names)}")
    out = {}
    for n in names:
        try:
            m = np.asarray(value[n], float)
        except (TypeError, ValueError):
            raise ConfigError(f"mesh.{n}", f"expected numbers rising from 0 to 1; got {show(value[n])}") from None
        if (m.ndim != 1 or len(m) < 5 or not np.all(np.isfinite(m)) or abs(m[0]) > 1e-12
                or abs(m[-1] - 1) > 1e-12 or np.any(np.diff(m) <= 0)):
            raise ConfigError(f"mesh.{n}", "expected at least 5 knot positions rising strictly from 0 to 1 "
                              f"(4 intervals or more); got {show(value[n])}")
        out[n] = m
    return out


def settings(value) -> dict | None:
    """``settings`` of ``Solver.solve``: None or a table as in the TOML file, one that does not
    name a preset (a preset is a whole other problem: make a new Solver)."""
    if value is None:
        return None
    if not isinstance(value, dict):
        raise TypeError(f"settings: expected None or a dict as in the TOML file; got {_kind(value)}")
    if "preset" in value:
        raise ConfigError("settings.preset", "a preset is another problem, not a setting of this one; make a new "
                          f"gaitopt.Solver(gaitopt.preset({show(value['preset'])})) for it")
    return value


def guess(value, phases) -> None:
    """``guess``: None, "cold", a Solution, or a raw dict with this gait's phases."""
    from .results.solution import Solution

    if value is None or (isinstance(value, str) and value == "cold"):
        return
    if isinstance(value, str):
        raise ConfigError("guess", f"got {show(value)}; give a Solution, a raw dict, 'cold' or None")
    if isinstance(value, Solution):
        raw = value.raw
    elif isinstance(value, Mapping):
        raw = value
    else:
        raise TypeError(f"guess: expected None, 'cold', a Solution or a raw dict; got {_kind(value)}")
    names = [ph.name for ph in phases]
    have = [n for n in names if isinstance(raw.get(n), Mapping)]
    if have != names or "alpha" not in raw:
        kind = "a Solution" if isinstance(value, Solution) else "a raw dict"
        raise ConfigError("guess", f"{kind} with phases {show([k for k in raw if isinstance(raw[k], Mapping)])}; this "
                          f"gait's are {', '.join(names)} (a walk cannot start a run, nor a run a walk)")
