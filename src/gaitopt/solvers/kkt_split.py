"""Two cores for IPOPT's linear algebra (``solver.kkt_split``, on by default): each KKT
factorisation is done as two halves of the time ring in parallel plus a small dense Schur
complement (``kkt_split.c``), with the exact inertia IPOPT needs.

IPOPT and MUMPS use one core; a factorisation of the default problem's 10 611-row KKT system
takes 12 ms, 60 % of an iteration.  Cut at two mesh points (their variables and the global
ones, α and the landing impulse, are the separator: 123 rows), each half takes 6.2–6.4 ms on
its own core and the Schur complement 0.14 ms (eleventh session; over 46 problems in
``bench/strategies.md``).

How: the C file is compiled once per casadi version and compiler (cached in
``$GAITOPT_CACHE/kkt``), loaded, and replaces ``dmumps_c`` in libipopt's symbol table.
IPOPT's own MUMPS instance factorises whatever the split cannot (a matrix without a registered
partition, such as the restoration phase's; a half's error; a singular separator), and analyses
a matrix only when it first has to.  The second half runs in a second copy of MUMPS in its own link
namespace (``dlmopen``), because MUMPS's module state is not thread safe; where the machine has
Debian's OpenBLAS (and gcc), each half gets such a copy whose BLAS calls go to it (:func:`fast_blas`:
casadi's own OpenBLAS is built for Core 2).  Without a compiler,
without a second core, or if anything here fails, IPOPT factorises as before: the split
changes the speed and the rounding, never what is solved.

The partition (:func:`partition`) comes from the transcription: every variable belongs to a
mesh point (or is global), every constraint row to the points of its variables.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

import casadi as cs
import numpy as np

from .. import diskcache
from ..transcription.jit import c_library

SOURCE = Path(__file__).with_name("kkt_split.c")
# below this many KKT rows the system is factorised whole.  The split was faster per iteration at
# every size measured (eleventh session, carried shift): 4 + 4 intervals, 1 267 rows, 5.5 against
# 7.5 ms; 20 + 4, 3 635 rows, 8.0 against 10.5 ms; 30 + 6, 5 379 rows, 12.6 against 17.3 ms
MIN_ROWS = 1000
_LOCK = threading.Lock()
_STATE: dict = {"lib": None, "tried": False, "installed": False, "problem": None}


def _casadi_dir() -> Path:
    return Path(cs.__file__).parent


def _mumps() -> Path | None:
    """IPOPT's MUMPS library as loaded in this process (the path the loader used), else the one
    casadi ships."""
    try:
        for line in Path("/proc/self/maps").read_text().splitlines():
            path = line.split()[-1] if line.split() else ""
            if "libcoinmumps.so" in Path(path).name:
                return Path(path)
    except OSError:
        pass
    found = sorted(_casadi_dir().glob("libcoinmumps.so.*"))
    return found[0] if found else None


def _headers() -> Path | None:
    d = _casadi_dir() / "include" / "coin-or" / "mumps"
    return d if (d / "dmumps_c.h").exists() else None


def cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _compile() -> ctypes.CDLL | None:
    """The wrapper library, from the cache or compiled now (None, with ``_STATE['problem']``,
    when it cannot be)."""
    headers = _headers()
    if not SOURCE.exists():
        _STATE["problem"] = f"{SOURCE.name} is not installed"
        return None
    if headers is None or _mumps() is None:
        _STATE["problem"] = "casadi ships no MUMPS headers or library"
        return None
    key = SOURCE.read_bytes() + (headers / "dmumps_c.h").read_bytes() + cs.__version__.encode()
    lib, problem = c_library(SOURCE, "kkt", "kkt_split", key, flags=(f"-I{headers}",), libs=("-ldl", "-lpthread"))
    if lib is None:
        _STATE["problem"] = problem
    return lib


# A BLAS faster than casadi's (its OpenBLAS is built for Core 2 only: no AVX): Debian's OpenBLAS,
# which picks its kernels for the machine at load (``make system`` installs it).  Both halves'
# MUMPS copies then call it: the default solve 2.03 -> 1.90 s on the 2-core AMD EPYC VM
# (20.9 -> 18.9 ms per iteration).  GAITOPT_KKT_BLAS names another (an LP64 BLAS and LAPACK
# library), or "" for casadi's own.
FAST_BLAS = ("/usr/lib/x86_64-linux-gnu/openblas-pthread/libopenblas.so.0",
             "/usr/lib/aarch64-linux-gnu/openblas-pthread/libopenblas.so.0")
BLAS_ENV = "GAITOPT_KKT_BLAS"


def fast_blas() -> Path | None:
    """The BLAS the halves' MUMPS copies are linked with, or None (casadi's)."""
    if BLAS_ENV in os.environ:
        chosen = os.environ[BLAS_ENV]
        return Path(chosen) if chosen and Path(chosen).exists() else None
    return next((Path(p) for p in FAST_BLAS if Path(p).exists()), None)


def _shim(mumps: Path) -> Path | None:
    """A library that only depends on the fast BLAS and then on ``mumps`` (in that order), made
    with gcc once per pair and cached: loaded into a new link namespace, its MUMPS copy's BLAS
    calls resolve to the fast BLAS (the first library of a namespace heads its lookup).  None
    when there is no fast BLAS or no gcc (tcc cannot link against libraries with dependencies
    it cannot find)."""
    blas, gcc = fast_blas(), shutil.which("gcc") or shutil.which("cc")
    if blas is None or gcc is None:
        return None
    key = hashlib.sha256(f"{blas}\0{mumps}\0{cs.__version__}".encode()).hexdigest()[:20]
    where = diskcache.folder("kkt")
    lib = where / f"mumps_blas_{key}.so"
    if lib.exists():
        return lib
    try:
        where.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=where) as tmp:
            src, out = Path(tmp) / "shim.c", Path(tmp) / lib.name
            src.write_text("int gaitopt_mumps_blas_shim;\n")
            job = subprocess.run([gcc, "-shared", "-fPIC", str(src), "-o", str(out), "-Wl,--no-as-needed",
                                  str(blas), str(mumps), f"-Wl,-rpath,{blas.parent}:{mumps.parent}"],
                                 capture_output=True, text=True, timeout=60)
            if job.returncode != 0:
                return None
            os.replace(out, lib)
        return lib
    except (OSError, subprocess.SubprocessError):
        return None


def enable() -> bool:
    """Installs the split (once per process) if it can be: needs IPOPT's MUMPS loaded (an
    ``nlpsol`` created), two cores and a compiler.  True when it is in place."""
    with _LOCK:
        if _STATE["installed"]:
            return True
        if _STATE["tried"] and _STATE["lib"] is None:
            return False
        if cores() < 2:
            _STATE["tried"], _STATE["problem"] = True, "one core"
            return False
        if _STATE["lib"] is None:
            _STATE["tried"] = True
            _STATE["lib"] = _compile()
            if _STATE["lib"] is None:
                return False
            lib = _STATE["lib"]
            lib.gaitopt_kkt_split_install.argtypes = [ctypes.c_char_p, ctypes.c_char_p]
            lib.gaitopt_kkt_split_register.argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_int)]
        mumps = _mumps()
        shim = _shim(mumps) if mumps is not None else None
        done = _STATE["lib"].gaitopt_kkt_split_install(str(mumps).encode(),
                                                       str(shim).encode() if shim else None)
        _STATE["fast_blas"] = done == 1 and bool(_STATE["lib"].gaitopt_kkt_split_fast_blas())
        _STATE["installed"] = done == 1
        if not _STATE["installed"]:
            _STATE["problem"] = f"install returned {done}"
        return _STATE["installed"]


def installed() -> bool:
    return bool(_STATE["installed"])


def status() -> str:
    """One line: whether the split is in place, and why not."""
    if _STATE["installed"]:
        return "in place"
    return _STATE["problem"] or "not tried"


def kkt_rows(lbx, ubx, lbg, ubg) -> int:
    """The dimension of IPOPT's KKT system: free variables, inequality slacks, equality rows and
    inequality rows."""
    lbg, ubg = np.asarray(lbg, float), np.asarray(ubg, float)
    ineq = int(np.sum(lbg != ubg))
    free = int(np.sum(np.asarray(lbx, float) != np.asarray(ubx, float)))
    return free + 2 * ineq + (lbg.size - ineq)


def whole(n: int) -> np.ndarray:
    """The partition that leaves KKT systems of dimension ``n`` whole (all separator)."""
    return np.full(int(n), 2, np.int32)


def describe(wanted: bool) -> str:
    """What this process's solves got, for ``--timings``: split (and how many), or why whole."""
    if not wanted:
        return "whole (solver.kkt_split = false)"
    done = counts()
    if _STATE["installed"] and done[1]:
        blas = f", BLAS {fast_blas()}" if _STATE.get("fast_blas") else ", casadi's BLAS"
        return f"split over two cores ({done[1]} of {done[0]}{blas})"
    if _STATE["installed"]:
        return "whole (no partition for this problem)"
    return f"whole ({status()})"


def register(part: np.ndarray) -> None:
    """The partition of the KKT systems of dimension ``len(part)`` from now on (see
    :func:`whole`)."""
    if not _STATE["installed"]:
        return
    part = np.ascontiguousarray(part, np.int32)
    _STATE["lib"].gaitopt_kkt_split_register(len(part), part.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))


def fail_next(k: int) -> None:
    """Tests: the next ``k`` factorisations that would be split are done whole instead (by
    IPOPT's own MUMPS instance, as after a half's error)."""
    if _STATE["installed"]:
        _STATE["lib"].gaitopt_kkt_split_fail_next(int(k))


def selftest(matrix, part: np.ndarray, rhs: np.ndarray) -> tuple[int, np.ndarray] | None:
    """Tests: the split's inertia (negative eigenvalues) and solution of ``matrix`` x = ``rhs``
    (a symmetric scipy sparse matrix) under ``part``; None when it does not split."""
    if not _STATE["installed"]:
        raise RuntimeError(f"the split is not in place: {status()}")
    import scipy.sparse as sp

    low = sp.tril(sp.coo_matrix(matrix)).tocoo()
    irn = np.ascontiguousarray(low.row + 1, np.int32)
    jcn = np.ascontiguousarray(low.col + 1, np.int32)
    val = np.ascontiguousarray(low.data, np.float64)
    part = np.ascontiguousarray(part, np.int32)
    x = np.array(rhs, np.float64)
    neg = ctypes.c_int(-1)
    lib = _STATE["lib"]
    p = ctypes.POINTER
    lib.gaitopt_kkt_split_selftest.argtypes = [ctypes.c_int, ctypes.c_int64, p(ctypes.c_int), p(ctypes.c_int),
                                               p(ctypes.c_double), p(ctypes.c_int), p(ctypes.c_double),
                                               p(ctypes.c_int)]
    r = lib.gaitopt_kkt_split_selftest(matrix.shape[0], len(val), irn.ctypes.data_as(p(ctypes.c_int)),
                                       jcn.ctypes.data_as(p(ctypes.c_int)), val.ctypes.data_as(p(ctypes.c_double)),
                                       part.ctypes.data_as(p(ctypes.c_int)), x.ctypes.data_as(p(ctypes.c_double)),
                                       ctypes.byref(neg))
    if r == -2:
        return None
    if r != 0:
        raise RuntimeError(f"the split could not factorise the matrix ({r})")
    return neg.value, x


def counts() -> tuple[int, int, int]:
    """(factorisations seen, done by halves, solves by halves) in this process."""
    if _STATE["lib"] is None:
        return 0, 0, 0
    out = (ctypes.c_int * 3)()
    _STATE["lib"].gaitopt_kkt_split_counts(out)
    return int(out[0]), int(out[1]), int(out[2])


def partition(points: np.ndarray, jac_rows: np.ndarray, jac_cols: np.ndarray, lbx, ubx, lbg, ubg,
              search: int = 8) -> np.ndarray | None:
    """IPOPT's KKT rows [x (fixed variables removed), inequality slacks, equality rows,
    inequality rows] as 0 / 1 (the two halves) or 2 (the separator), or None when no cut
    keeps every constraint row within one half.  ``points``: each variable's mesh point along
    the time ring (−1: global, in the separator); ``jac_rows``, ``jac_cols``: the constraint
    Jacobian's structure.  The two cuts are tried near a quarter and three quarters of the
    ring (± ``search`` points); the one with the most even halves and the smallest separator
    wins."""
    points = np.asarray(points)
    T = int(points.max()) + 1 if points.size and points.max() >= 0 else 0
    lbg, ubg = np.asarray(lbg, float), np.asarray(ubg, float)
    ng = lbg.size
    fixed = np.asarray(lbx, float) == np.asarray(ubx, float)
    eq = lbg == ubg
    if T < 8 or kkt_rows(lbx, ubx, lbg, ubg) < MIN_ROWS:
        return None
    best = None
    for c0 in range(max(1, T // 4 - search), T // 4 + search + 1):
        for c1 in range(max(c0 + 2, (3 * T) // 4 - search), min(T - 1, (3 * T) // 4 + search) + 1):
            side = np.where(points < 0, 2, np.where((points == c0) | (points == c1), 2,
                                                    np.where((points > c0) & (points < c1), 0, 1)))
            s = side[jac_cols]
            in0 = np.bincount(jac_rows[s == 0], minlength=ng) > 0
            in1 = np.bincount(jac_rows[s == 1], minlength=ng) > 0
            if np.any(in0 & in1):
                continue
            rows = np.where(in0, 0, np.where(in1, 1, 2))
            part = np.concatenate([side[~fixed], rows[~eq], rows[eq], rows[~eq]]).astype(np.int32)
            n0, n1, ns = np.bincount(part, minlength=3)
            score = abs(int(n0) - int(n1)) + 4 * int(ns)
            if best is None or score < best[0]:
                best = (score, part)
    return None if best is None else best[1]
