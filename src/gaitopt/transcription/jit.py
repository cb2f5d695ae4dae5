"""Compiled pieces: C code generated for a piece's functions (value, Jacobian,
Hessian, gradient), compiled once with the system C compiler and cached on
disk, keyed by the hash of the generated source — so the key covers the robot,
the constraints and the cost that shaped the functions, and nothing else (S, T
and the weights are parameters, not in the code).  The NLP's pieces are keyed by
their value functions' hashes instead (``identity``, derivcache.py): the same
coverage, and a library found in the cache needs no code generated (0.15 s).

On by default (``solver.jit``; ``false`` keeps casadi's SX virtual machine).  The libraries
live in the cache's ``jit`` folder (diskcache.py: ``$GAITOPT_CACHE``, else the platform's user
cache folder); the newest ``diskcache.KEEP`` are kept.  Without a compiler, or when compiling
fails, a warning says so and the SX functions are used: the numbers are the same either way, only
the speed differs.

The compiler: ``$CC`` when set; otherwise tcc when it is installed, then gcc (or cc).
tcc compiles the default problem's 750 kB of C in 0.02 s where gcc takes 0.56 s (two
parallel parts on 2 cores), and its code is as fast as gcc's ``-O0``: the default solve
took 97 iterations with either, the same iterates, 2.97 against 3.02 s warm (interleaved,
median of 4).  A robot's first CLI run so goes from 4.59 to 3.89 s.  When tcc fails on some
code, or its library does not load, gcc compiles it instead (no warning: the numbers and the
speed are the same).

gcc at ``-O0``, not ``-O1``, measured on the default problem: the compile takes 1.15 s
instead of 3.3 s (0.56 and 1.65 s in two parallel parts), and the stance dynamics' Hessian
over its 121 points 1.0 ms instead of 0.6–0.8 ms (6.2 ms in the SX virtual machine); over a
whole default solve ``-O1`` would save 0.1 s of 2.9 (function evaluations 0.30 -> 0.19 s).
A first solve of a new robot or constraint set pays the compile; every later one loads the
cached libraries.

Every compiler gaitopt starts is a child of this process that is waited for before its library
is used (or killed, with what it started, when the compile is abandoned): nothing is left running
when gaitopt returns, and on Linux not when it is killed outright either (children.py).  There is
no background build: the optimised one below runs only in the foreground, on request.
The optimised build, gcc at ``-O1`` (OPT_FLAGS) of the code that tcc compiles, is made only on
request, by ``gaitopt cache build`` (cache_command.py, :func:`build_optimised`); from then on
every build of the same functions loads it from the cache instead of tcc's: the same numbers, the
default problem's derivatives in half the time.
"""
from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
import time
import warnings
import weakref
from pathlib import Path
from typing import Callable

import casadi as cs

from .. import children, diskcache

CFLAGS = ("-O0", "-fPIC", "-shared")
# The optimised build of what tcc compiles, made by `gaitopt cache build` (:func:`build_optimised`)
# and used from the cache by every later build: gcc at -O1, whose code evaluates the default
# problem's derivatives in half tcc's time (the stance dynamics' Hessian over 121 points 2.6 -> 1.2
# ms), a default solve 2.25 -> 2.02 s on a 2-core AMD EPYC with the same iterates to the bit.  Its
# compile (2.2 s on 2 cores) is too slow for a first solve to wait for, hence only on request.  No
# FMA contraction: the same arithmetic as tcc's code, so the same numbers.
OPT_FLAGS = ("-O1", "-ffp-contract=off", "-fPIC", "-shared")
_NO_COMPILER_SAID: list = []      # the missing compiler has been reported (in this process)
_RECORDERS: list[list] = []       # the lists of :func:`recording` in effect
_RECORDERS_LOCK = threading.Lock()


def cache_dir() -> Path:
    return diskcache.folder("jit")


def compilers() -> list[str]:
    """The C compilers to try, in order: ``$CC`` alone when it is set; otherwise tcc
    (fastest to compile), then gcc or cc, those that are on PATH."""
    if os.environ.get("CC"):
        found = [shutil.which(os.environ["CC"])]
    else:
        found = [shutil.which("tcc"), shutil.which("gcc") or shutil.which("cc")]
    return [c for c in found if c]


def optimiser() -> str | None:
    """The compiler of the optimised build (OPT_FLAGS): gcc (or cc) when tcc compiles first and
    ``$CC`` is unset; None otherwise (``$CC`` is used as it is)."""
    if os.environ.get("CC"):
        return None
    found = compilers()
    if not found or not Path(found[0]).name.startswith("tcc"):
        return None
    return shutil.which("gcc") or shutil.which("cc")


def compiler() -> str | None:
    """The first compiler :class:`Compile` tries, or None when there is none."""
    found = compilers()
    return found[0] if found else None


def c_library(source: Path, kind: str, stem: str, key: bytes, flags=(), libs=()):
    """A hand-written C file (``source``) as a loaded ``ctypes.CDLL``, compiled once per
    compiler and ``key`` (the bytes it depends on: its source, headers, library versions) and
    cached in ``$GAITOPT_CACHE/<kind>`` as ``<stem>_<hash>.so``.  Each of :func:`compilers`
    is tried in turn (``-O2``, plus ``flags`` before the source and ``libs`` after it).
    Returns (library or None, what went wrong: "" when loaded)."""
    import ctypes

    ccs = compilers()
    if not ccs:
        return None, "no C compiler"
    where = diskcache.folder(kind)
    errors = []
    for cc in ccs:
        lib = where / f"{stem}_{hashlib.sha256(key + Path(cc).name.encode()).hexdigest()[:20]}.so"
        if not diskcache.intact(lib):
            tmp = None
            try:
                tmp = diskcache.workdir(where)
                out = tmp / lib.name
                job = children.run([cc, "-shared", "-fPIC", "-O2", *flags, str(source), "-o", str(out), *libs],
                                   timeout=60)
                if job.returncode != 0:
                    errors.append(f"{Path(cc).name}: {job.stderr.strip()[:200]}")
                    continue
                diskcache.place(out, lib)
                diskcache.prune(where, "*.so")
            except (OSError, subprocess.SubprocessError) as exc:
                errors.append(f"{Path(cc).name}: {exc}")
                continue
            finally:
                if tmp is not None:
                    shutil.rmtree(tmp, ignore_errors=True)
        try:
            try:
                os.utime(lib)
            except OSError:
                pass                # a read-only cache is still used
            return ctypes.CDLL(str(lib)), ""
        except OSError as exc:
            diskcache.remove(lib)
            errors.append(f"{Path(cc).name}'s library does not load ({exc})")
    return None, "; ".join(errors)


def _this_source() -> str:
    """This module's source (part of an identity's key: it says how the code is generated)."""
    if not _SOURCE:
        try:
            _SOURCE.append(hashlib.sha256(Path(__file__).read_bytes()).hexdigest())
        except OSError:                             # pragma: no cover - e.g. a zipped install
            from .._version import __version__
            _SOURCE.append(__version__)
    return _SOURCE[0]


_SOURCE: list[str] = []


def _parts(functions: list[cs.Function], k: int) -> list[list[int]]:
    """Indices of ``functions`` in ``k`` parts of about equal code (SX instructions; the
    largest first, each to the lightest part), to be compiled side by side."""
    parts, load = [[] for _ in range(k)], [0] * k
    for i in sorted(range(len(functions)), key=lambda i: -functions[i].n_instructions()):
        j = load.index(min(load))
        parts[j].append(i)
        load[j] += functions[i].n_instructions()
    return [sorted(p) for p in parts if p]


def compiled(functions: list[cs.Function], tag: str) -> list[cs.Function]:
    """The same functions, compiled (from the cache when this source was compiled
    before); the functions themselves, with a warning, when they cannot be.  The code is
    split into one part per core (at most 4), compiled in parallel: 0.56 s instead of 1.15 s
    for the default problem on 2 cores."""
    return Compile(functions, tag).result()


class Compile:
    """A compile begun now (the compiler runs as a child process beside this one) and collected
    by :meth:`result`, which waits for it: what runs meanwhile (a solve, on one core) hides it.
    A compile never collected, or interrupted while collected, has its compiler processes
    killed and its temporary folder removed."""

    def __init__(self, functions: list[cs.Function], tag: str, identity: str | None = None):
        """``identity``: a string that determines the functions entirely (structured.py: the
        pieces' keys), by which the libraries are then looked up; without it, by their C code.
        With it, the code is generated only when a library must be compiled."""
        self.functions, self.tag, self.identity = functions, tag, identity
        self._result: list[cs.Function] | None = None
        self._problem: str | None = None             # why it falls back to the SX functions
        self._left = {"jobs": [], "tmp": None}       # what _abandon cleans up
        self._jobs = self._left["jobs"]
        self._finish = weakref.finalize(self, _abandon, self._left)
        self._lock = threading.Lock()                # one waiter per compile (models are shared)
        self._compilers = compilers()
        if not self._compilers:
            self._problem = "no compiler"
            return
        self._parts = _parts(functions, max(1, min(len(functions), os.cpu_count() or 1, 4)))
        self._code: list[bytes] | None = None
        self._errors: list[str] = []
        # the optimised build when it is in the cache (made by `gaitopt cache build`); otherwise the
        # first compiler
        opt = optimiser()
        self._optimised_libs = self._paths(opt, OPT_FLAGS) if opt else []
        self.optimised = bool(opt) and all(diskcache.intact(lib) for lib in self._optimised_libs)
        self._optimiser = opt
        if self.optimised:
            self._start(opt, OPT_FLAGS)
        else:
            self._start(self._compilers.pop(0))
        with _RECORDERS_LOCK:
            for made in _RECORDERS:
                made.append(self)

    @property
    def _sources(self) -> list[bytes]:
        """The parts' C code (generated on first use)."""
        if self._code is None:
            code = []
            with tempfile.TemporaryDirectory() as tmp:
                for k, part in enumerate(self._parts):
                    gen = cs.CodeGenerator(f"{self.tag}_{k}.c", {"with_header": False})
                    for i in part:
                        gen.add(self.functions[i])
                    code.append(Path(gen.generate(tmp + os.sep)).read_bytes())
            self._code = code
        return self._code

    def _paths(self, cc: str, flags: tuple) -> list[Path]:
        """The parts' libraries in the cache, keyed by the source (or the identity, with this
        module's source and the parts' sizes), casadi's version, the compiler's name and its flags."""
        n = len(self._parts)
        if self.identity is None:
            what = b"".join(self._sources)
        else:
            what = "\0".join([self.identity, _this_source(), repr(self._parts)]).encode()
        key = hashlib.sha256(what + cs.__version__.encode()
                             + " ".join((Path(cc).name, *flags)).encode()).hexdigest()[:20]
        return [cache_dir() / f"{self.tag}_{key}_{k}of{n}.so" for k in range(n)]

    def upgrade_landed(self) -> bool:
        """Whether the optimised build of these functions is now in the cache though this
        compile did not load it (``gaitopt cache build`` made it since): a build from now on
        would load it."""
        return not self.optimised and bool(self._optimised_libs) and all(
            diskcache.intact(lib) for lib in self._optimised_libs)

    def _start(self, cc: str, flags: tuple = CFLAGS) -> None:
        """Looks the parts up in the cache and begins compiling those that are missing with
        ``cc`` and ``flags``."""
        self._cc = cc
        parts = self._parts
        self._libs = self._paths(cc, flags)
        self._where = {i: self._libs[k] for k, part in enumerate(parts) for i in part}
        try:
            missing = [k for k, lib in enumerate(self._libs) if not diskcache.intact(lib)]
            for k, lib in enumerate(self._libs):
                if k not in missing:
                    os.utime(lib)                   # recently used: kept by diskcache.prune
            if missing:
                tmp = self._left["tmp"] = diskcache.workdir(cache_dir())
                for k in missing:
                    src = Path(tmp) / f"{self.tag}_{k}.c"
                    src.write_bytes(self._sources[k])
                    out = Path(tmp) / self._libs[k].name
                    self._jobs.append((k, out, children.popen([cc, *flags, str(src), "-o", str(out), "-lm"],
                                                              stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                                              text=True)))
        except OSError as exc:                      # failed to start: no compiler left behind
            self._problem = str(exc)
            self._finish()

    def result(self) -> list[cs.Function]:
        """The compiled functions (waiting for the compiler if it still runs), or the
        functions themselves with a warning when they could not be compiled."""
        with self._lock:
            return self._collect()

    def _collect(self) -> list[cs.Function]:
        if self._result is not None:
            return self._result
        try:
            while self._problem is None and self._result is None:
                errors = []
                for k, out, job in self._jobs:
                    _, err = job.communicate()
                    if job.returncode != 0:
                        errors.append(f"{Path(job.args[0]).name}: "
                                      + (err.strip()[:300] or f"exited with status {job.returncode}"))
                    else:
                        diskcache.place(out, self._libs[k])   # atomic: a concurrent run sees a whole library or none
                if not errors:
                    errors += self._load()
                if errors and self._compilers:      # the next compiler (tcc failed: gcc)
                    self._errors.append(errors[0])
                    _abandon(self._left)
                    self._jobs.clear()
                    self._left["tmp"] = None
                    self.optimised = False
                    self._start(self._compilers.pop(0))
                    continue
                if errors:
                    raise RuntimeError("; ".join([*self._errors, errors[0]]))
                if self._jobs:
                    diskcache.prune(cache_dir(), "*.so")
        except (OSError, RuntimeError) as exc:
            self._problem = str(exc)
        finally:                                    # interrupted or failed: no compiler left behind
            self._finish()
        if self._result is None:
            if self._problem == "no compiler":
                if not _NO_COMPILER_SAID:           # once per process, not once per compiled part
                    _NO_COMPILER_SAID.append(True)
                    warnings.warn("solver.jit: no C compiler (tcc, gcc or cc) on PATH; using casadi's SX "
                                  "functions (same numbers, slower; install tcc or gcc, or set solver.jit = false)",
                                  RuntimeWarning, stacklevel=3)
            else:
                warnings.warn(f"solver.jit: compiling {self.tag} failed ({self._problem}); using casadi's SX "
                              "functions (same numbers, slower)", RuntimeWarning, stacklevel=3)
            self._result = self.functions
        return self._result

    def _load(self) -> list[str]:
        """Loads the compiled libraries into ``_result``; what went wrong, if anything.  A
        library that does not load is removed; if it came from the cache (a damaged entry), the
        same compiler makes it again before the next one is tried."""
        try:
            self._result = [cs.external(f.name(), str(self._where[i])) for i, f in enumerate(self.functions)]
            return []
        except RuntimeError as exc:
            for lib in self._libs:
                diskcache.remove(lib)
            if not self._jobs:                  # from the cache: compiled now, it is a new file
                self._compilers.insert(0, self._cc)
            return [f"{Path(self._cc).name}'s library does not load ({str(exc).strip().splitlines()[-1][:200]})"]


@contextlib.contextmanager
def recording():
    """A list, filled while the block runs, of every :class:`Compile` begun meanwhile (in any
    thread): what :func:`build_optimised` is given by ``gaitopt cache build``."""
    made: list[Compile] = []
    with _RECORDERS_LOCK:
        _RECORDERS.append(made)
    try:
        yield made
    finally:
        with _RECORDERS_LOCK:
            _RECORDERS[:] = [r for r in _RECORDERS if r is not made]


def build_optimised(compiles: list[Compile], done: Callable[[Path, str], None] | None = None) -> list[str]:
    """Builds the optimised libraries (``optimiser()``, OPT_FLAGS) of ``compiles`` that are not
    in the cache yet, now, and waits for them: each compile is collected first (its own
    compiler's processes waited for), then the missing parts are compiled, as many at a time as
    there are cores, and each is moved into the cache when complete (atomically: a concurrent
    run sees a whole library or none), where every later :class:`Compile` of the same functions
    loads it.  ``done(library, what)`` is called for each library built (``what``: the compiler,
    its flags and the seconds it took).  Nothing is left running when it returns, raises or is
    interrupted.  Returns what went wrong (one line per library that failed)."""
    todo, seen = [], set()
    for job in compiles:
        job.result()
        if not job._optimiser:
            continue
        for k, lib in enumerate(job._optimised_libs):
            if not diskcache.intact(lib) and lib not in seen:
                seen.add(lib)
                todo.append((job, k, lib))
    if not todo:
        return []
    errors: list[str] = []
    running: list[tuple] = []                   # (library, process, its stderr file, start time)
    tmp = diskcache.workdir(cache_dir())
    try:
        def finish(lib, proc, err, t0) -> None:
            proc.wait()
            out = Path(tmp) / lib.name
            if proc.returncode == 0 and out.exists():
                diskcache.place(out, lib)
                if done is not None:
                    done(lib, f"{Path(proc.args[0]).name} {' '.join(OPT_FLAGS)}, {time.perf_counter() - t0:.1f} s")
            else:
                errors.append(f"{lib.name}: {Path(proc.args[0]).name}: "
                              + (Path(err).read_text(errors="replace").strip()[:300]
                                 or f"exited with status {proc.returncode}"))
        width = max(1, os.cpu_count() or 1)
        for i, (job, k, lib) in enumerate(todo):
            while len(running) >= width:
                finish(*running[0])
                running.pop(0)
            src, err = Path(tmp) / f"{i}.c", Path(tmp) / f"{i}.err"
            src.write_bytes(job._sources[k])
            with open(err, "wb") as stderr:
                proc = children.popen([job._optimiser, *OPT_FLAGS, str(src), "-o", str(Path(tmp) / lib.name),
                                       "-lm"], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                      stderr=stderr)
            running.append((lib, proc, err, time.perf_counter()))
        while running:
            finish(*running[0])
            running.pop(0)
    finally:                                    # interrupted or failed: no compiler left behind
        for _, proc, _, _ in running:
            children.kill(proc)
        shutil.rmtree(tmp, ignore_errors=True)
    diskcache.prune(cache_dir(), "*.so")
    return errors


def _abandon(left: dict) -> None:
    """Kills the compile's jobs still running and removes its temporary folder."""
    for _, _, job in left["jobs"]:
        children.kill(job)
    if left["tmp"] is not None:
        shutil.rmtree(left["tmp"], ignore_errors=True)
