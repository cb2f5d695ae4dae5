"""``gaitopt cache``: gaitopt's on-disk cache (diskcache.py) on request.

``gaitopt cache build [CONFIG] [--set KEY=VALUE ...]`` builds the optimised libraries (gcc at
``-O1``, transcription/jit.py: OPT_FLAGS) of the compiled derivatives of the problem a solve of
CONFIG would build: its collocation NLP, those of the other costs whose optima start it
(starts.py), and the verifier's right-hand sides.  Every compiler it starts is waited for before
it returns.  Later solves of the same robot and constraints load these libraries from the cache
instead of tcc's: the same numbers, the derivatives in about half the time.  Without tcc and gcc
both on PATH (or with ``$CC`` set) there is no optimised build: the compiler a solve uses is
the only one.

``gaitopt cache path`` prints the cache's root folder; ``gaitopt cache clear`` removes everything
in it (it is rebuilt on use).
"""
from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path
from typing import Callable

from . import diskcache


def build(config=None, *, log: Callable[[str], None] | None = None) -> tuple[list[Path], list[str]]:
    """Builds, and waits for, the optimised libraries of the compiled pieces a solve of
    ``config`` (as :func:`gaitopt.solve` takes it) would use and that are not in the cache yet.
    ``log`` is given one line per library built.  Returns (the libraries built, what went wrong:
    one line per library that failed)."""
    from . import config as _config
    from .api import _config_of
    from .problem.gait import GaitProblem
    from .results.verify import prepare as prepare_verification
    from .transcription import jit

    base_dir = Path(config).parent if isinstance(config, (str, os.PathLike)) else None
    cfg = _config_of(config)
    _config.validate(cfg)
    built: list[Path] = []

    def done(lib: Path, what: str) -> None:
        built.append(lib)
        if log is not None:
            log(f"built {lib} ({what})")

    with jit.recording() as made:
        problem = GaitProblem(cfg, base_dir)
        # the verifier's right-hand sides (solver.jit), begun afresh so that they are recorded even
        # when this process compiled them before (results/verify.py keeps them on the model)
        problem.dyn.__dict__.pop("_verify_rhs", None)
        prepare_verification(problem)
        if cfg.solver.name == "collocation" and cfg.solver.jit:
            from .transcription.collocation import build as transcribe

            for each in _with_starts(problem):
                transcribe(each)
    errors = jit.build_optimised(made, done)
    return built, errors


def _with_starts(problem) -> list:
    """``problem`` and, in turn, the problems of the costs whose optima start it (starts.py),
    each also without its drive limits' rows where a solve screens them (api.py: _screened)."""
    from .api import _screened
    from .starts import GUESS, start_problem, starts_of

    top = _screened(problem) or problem
    found = {problem.config.cost.name: top}
    todo = [top]
    while todo:
        for start in starts_of(todo.pop(0).config):
            if start != GUESS and start not in found:
                found[start] = start_problem(top, start)
                todo.append(found[start])
    return list(found.values()) + ([problem] if top is not problem else [])


def clear() -> tuple[Path, int]:
    """Removes everything in the cache's root folder; returns (the root, entries removed).  A
    root that is the filesystem's root, the home folder or one above it is refused."""
    root = diskcache.root()
    where = root.resolve()
    home = Path.home().resolve()
    if where == Path(where.anchor) or where == home or where in home.parents:
        from .errors import ConfigError
        raise ConfigError("GAITOPT_CACHE", f"{root} is not a cache folder of gaitopt's; not cleared")
    removed = 0
    if where.is_dir():
        for entry in where.iterdir():
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                entry.unlink(missing_ok=True)
            removed += 1
    return root, removed


def cmd_cache(args) -> int:
    from .transcription import jit

    if args.cache_command == "path":
        print(diskcache.root())
        return 0
    if args.cache_command == "clear":
        root, removed = clear()
        print(f"cleared {root} ({removed} entr{'y' if removed == 1 else 'ies'} removed)")
        return 0
    from .cliargs import load_config

    cfg = load_config(args)
    if not cfg.solver.jit:
        print("gaitopt: nothing to build: solver.jit = false (the derivatives are not compiled)")
        return 0
    if jit.optimiser() is None:
        why = "$CC is set" if os.environ.get("CC") else "it needs tcc and gcc (or cc) on PATH"
        print(f"gaitopt: no optimised build ({why}); a solve compiles with {jit.compiler() or 'no compiler'}")
        return 0
    built, errors = build(cfg, log=lambda line: print(line, flush=True))
    for e in errors:
        print(f"gaitopt: error: building {e}", file=sys.stderr)
    if not built and not errors:
        print(f"gaitopt: nothing to build: the optimised libraries are in {jit.cache_dir()} already")
    return 1 if errors else 0


def register(sub) -> None:
    """Adds ``gaitopt cache {build,clear,path}`` to the CLI's subparsers."""
    from .cliargs import add_problem_options

    c = sub.add_parser("cache", help="gaitopt's cache of compiled code and models: build the optimised "
                       "libraries of a problem, clear it, or print where it is",
                       description="gaitopt's on-disk cache ($GAITOPT_CACHE, else the platform's user "
                       "cache folder).")
    what = c.add_subparsers(dest="cache_command", required=True, metavar="ACTION")
    b = what.add_parser("build", help="build the optimised (gcc -O1) libraries of a problem's compiled "
                        "derivatives now, which later solves load from the cache",
                        description="Build the optimised (gcc -O1) libraries of the compiled derivatives "
                        "that a solve of CONFIG uses (its NLP, its starts' NLPs, the verifier), and wait "
                        "for them. Later solves load them from the cache: the same numbers, faster.")
    b.add_argument("config", nargs="?", help="TOML configuration file (default: built-in defaults)")
    b.add_argument("--preset", choices=["default", "paper"], help="base configuration")
    b.add_argument("--cost", help="cost minimised (overrides cost.name)")
    add_problem_options(b)
    b.set_defaults(solver=None)
    what.add_parser("clear", help="remove everything in the cache (it is rebuilt on use)")
    what.add_parser("path", help="print the cache's root folder")
    c.set_defaults(func=cmd_cache)
