"""``gaitopt.solve(config) -> Solution``: the one entry point; the CLI is a thin layer."""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from types import MappingProxyType

from . import config as _config
from . import timing
from .config import Config
from .errors import ConfigError
from .methods import METHODS
from .problem.gait import GaitProblem
from .results.solution import Solution, build_solution
from .solvers.ipopt import Progress, solve_nlp
from .solvers.stop import Stopper
from .timing import stage


def solve_collocation(problem: GaitProblem, progress: Progress | None = None,
                      guess: dict | None = None) -> Solution:
    """Hermite–Simpson collocation + IPOPT (exact Hessian)."""
    from .transcription.collocation import build

    with stage("transcription"):
        tr = build(problem, guess)
    s = problem.config.solver
    lay, cons = tr.layout, tr.cons
    res = solve_nlp(tr.nlp(), lay.guess, lay.lb, lay.ub, cons.lb, cons.ub, max_iter=s.max_iter,
                    tol=s.tol, linear_solver=s.linear_solver, progress=progress)
    worst = cons.worst(res.g)
    msg = f"IPOPT: {res.ipopt_status}"
    if res.status == "interrupted":
        msg = "IPOPT stopped by a signal (Ctrl-C or SIGTERM)"
    elif res.status == "time-limit":
        msg = f"IPOPT stopped at the wall-clock limit solver.max_time = {s.max_time} s"
    if not res.success:
        msg += f"; worst violated constraint: {worst[0]} ({worst[1]:.3g})"
    import casadi as cs
    reg = problem.config.cost.regularization * float(cs.Function("reg", [tr.x], [tr.regularization])(res.x))
    return build_solution(problem, tr.unpack(res.x), status=res.status, success=res.success,
                          solver="collocation", iterations=res.iterations, solve_time=res.solve_time,
                          objective=res.f, worst_constraint=worst, message=msg, regularization=reg)


def _config_of(config) -> Config:
    if isinstance(config, Config):
        return config
    if isinstance(config, dict):
        return _config.from_dict(config)
    if config is None or isinstance(config, (str, os.PathLike)):
        return _config.load(config)
    raise ConfigError("config", f"expected a Config, a dict of settings, a TOML file path or None; got "
                      f"{type(config).__name__}")


def solve(config: Config | dict | str | Path | None = None, *, progress: Progress | None = None) -> Solution:
    """Solve the minimum-energy periodic gait described by ``config`` (a
    Config, a dict as in the TOML file, a path to a TOML file, or None for
    the defaults).

    Ctrl-C / SIGTERM during the solve stop it cleanly: the Solution comes back
    with status ``interrupted`` (``time-limit`` after ``solver.max_time``)."""
    base_dir = Path(config).parent if isinstance(config, (str, os.PathLike)) else None
    cfg = _config_of(config)
    _config.validate(cfg)
    name = cfg.solver.name
    if name not in METHODS:
        raise ConfigError("solver.name", f"{name!r} is not available; choose one of: {', '.join(METHODS)}")
    with Stopper(cfg.solver.max_time), timing.collect() as times:
        with stage("model"):
            problem = GaitProblem(cfg, base_dir)
        sol = METHODS[name].load()(problem, progress=progress)
    return dataclasses.replace(sol, timings=MappingProxyType(dict(times)))
