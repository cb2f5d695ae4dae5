"""Two cores for IPOPT's linear algebra (``solver.kkt_split``, opt-in: off by default): each KKT
factorisation is done as two halves of the time ring in parallel plus a small dense Schur
complement (``kkt_split.c``), with the exact inertia IPOPT needs.

What it patches, once enabled, for the whole process and for as long as it lives: libipopt's GOT
entry for ``dmumps_c`` is rewritten to point at ``gaitopt_dmumps_c``, so every MUMPS call that
libipopt makes in the process (from any IPOPT instance, in any thread, gaitopt's or not) goes
through the wrapper, and the wrapper serialises all of them behind one global mutex.  A solver
with ``kkt_split = false`` in the same process still goes through the wrapper (its systems are
factorised whole, by MUMPS unchanged) and so through that mutex.

When it helps: one solve at a time, on a machine with a second core that nothing else is using,
on problems of MIN_ROWS KKT rows or more (the default problem's factorisations take about half the
time: 12.1 -> 6.3 ms).  When it does not: on one core (it is then not installed), beside other
work that keeps the second core busy, or in a process that solves in several threads at once
(the mutex makes their factorisations take turns).

IPOPT and MUMPS use one core; a factorisation of the default problem's 10 611-row KKT system
takes 12 ms, 60 % of an iteration.  Cut at two mesh points (their variables and the global
ones, α and the landing impulse, are the separator: 123 rows), each half takes 6.2–6.4 ms on
its own core and the Schur complement 0.14 ms (over 46 problems of ``bench/strategies.py``).

How: the C file is compiled once per casadi version and compiler (cached in the
cache's ``kkt`` folder: diskcache.py), loaded, and replaces ``dmumps_c`` in libipopt's symbol table.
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
import threading
from pathlib import Path

import casadi as cs
import numpy as np

from .. import children, diskcache
from ..transcription.jit import c_library

SOURCE = Path(__file__).with_name("kkt_split.c")
# below this many KKT rows the system is factorised whole.  The split was faster per iteration at
# every size measured (carried shift): 4 + 4 intervals, 1 267 rows, 5.5 against
# 7.5 ms; 20 + 4, 3 635 rows, 8.0 against 10.5 ms; 30 + 6, 5 379 rows, 12.6 against 17.3 ms
MIN_ROWS = 1000
BLOCK_CUTS = 32        # candidate cuts judged per array operation in :func:`partition`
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
# MUMPS copies then call it: the default solve 2.03 -> 1.90 s on a 2-core AMD EPYC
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
    if diskcache.intact(lib):
        return lib
    tmp = None
    try:
        tmp = diskcache.workdir(where)
        src, out = tmp / "shim.c", tmp / lib.name
        src.write_text("int gaitopt_mumps_blas_shim;\n")
        job = children.run([gcc, "-shared", "-fPIC", str(src), "-o", str(out), "-Wl,--no-as-needed",
                            str(blas), str(mumps), f"-Wl,-rpath,{blas.parent}:{mumps.parent}"], timeout=60)
        if job.returncode != 0:
            return None
        diskcache.place(out, lib)
        return lib
    except (OSError, subprocess.SubprocessError):
        return None
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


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
    wins (the first such in the order c0, then c1)."""
    points = np.asarray(points)
    T = int(points.max()) + 1 if points.size and points.max() >= 0 else 0
    lbg, ubg = np.asarray(lbg, float), np.asarray(ubg, float)
    fixed = np.asarray(lbx, float) == np.asarray(ubx, float)
    eq = lbg == ubg
    if T < 8 or kkt_rows(lbx, ubx, lbg, ubg) < MIN_ROWS:
        return None
    c0s = np.arange(max(1, T // 4 - search), T // 4 + search + 1)
    c1_lo, c1_hi = (3 * T) // 4 - search, min(T - 1, (3 * T) // 4 + search)
    rings = _Rings(points, jac_rows, jac_cols, fixed, eq, T)
    if c0s[-1] + 2 <= c1_lo:
        best = rings.best_separable(c0s, np.arange(c1_lo, c1_hi + 1))
    else:                                   # windows that overlap: every pair of cuts, one by one
        best = rings.best_exhaustive([(c0, c1) for c0 in c0s for c1 in range(max(c0 + 2, c1_lo), c1_hi + 1)])
    return None if best is None else rings.part(*best)


class _Rings:
    """What :func:`partition` needs of a KKT system, for judging cuts of its time ring: one entry
    per (constraint row, mesh point) pair (a row is in a half when one of its non-zeros is), the
    free variables per point and each row's weight in IPOPT's system (an inequality row is a
    slack and a row: 2)."""

    def __init__(self, points, jac_rows, jac_cols, fixed, eq, T):
        self.points, self.fixed, self.eq, self.T, self.ng = points, fixed, eq, T, eq.size
        pairs = np.unique(np.asarray(jac_rows, np.int64) * (T + 1) + (points[jac_cols].astype(np.int64) + 1))
        self.pair_row, self.pair_point = pairs // (T + 1), pairs % (T + 1) - 1
        free = points[~fixed]
        self.per_point = np.bincount(free[free >= 0], minlength=T)
        self.below = np.concatenate([[0], np.cumsum(self.per_point)])       # free variables at points < c
        self.n_global = int(np.sum(free < 0))
        self.weight = np.where(eq, 1, 2)

    def sides(self, rows_mask, c0, c1):
        """For the rows with pairs where ``rows_mask`` (per pair) holds, and the cuts (arrays c0,
        c1): (row ids, in half 0, in half 1), the last two (rows × cuts)."""
        row, pt = self.pair_row[rows_mask], self.pair_point[rows_mask][:, None]
        first = np.flatnonzero(np.r_[True, row[1:] != row[:-1]]) if row.size else np.zeros(0, int)
        if not first.size:
            return row[:0], np.zeros((0, len(c0)), bool), np.zeros((0, len(c0)), bool)
        side = self.side(pt, c0, c1)                # (pairs × cuts), the one rule of :meth:`side`
        return (row[first], np.logical_or.reduceat(side == 0, first, axis=0),
                np.logical_or.reduceat(side == 1, first, axis=0))

    def score(self, c0, c1, r0, r1):
        """|n0 − n1| + 4 n_separator for cuts c0, c1 whose halves hold rows of weight r0, r1."""
        v0 = self.below[c1] - self.below[c0 + 1]
        v1 = self.below[self.T] - v0 - (self.per_point[c0] + self.per_point[c1])
        vs = self.n_global + self.per_point[c0] + self.per_point[c1]
        n0, n1, ns = v0 + r0, v1 + r1, vs + (int(self.weight.sum()) - r0 - r1)
        return np.abs(n0 - n1) + 4 * ns

    def best_exhaustive(self, cuts) -> tuple | None:
        """(c0, c1) of the lowest score among ``cuts`` that keep every row within one half."""
        best, everything = None, np.ones(self.pair_row.size, bool)
        for k in range(0, len(cuts), BLOCK_CUTS):
            c0, c1 = (np.array([c[j] for c in cuts[k:k + BLOCK_CUTS]], np.int64) for j in (0, 1))
            rows, in0, in1 = self.sides(everything, c0, c1)
            w = self.weight[rows]
            score = self.score(c0, c1, w @ in0, w @ in1)
            valid = ~np.any(in0 & in1, axis=0)
            if valid.any():
                j = int(np.flatnonzero(valid)[np.argmin(score[valid])])    # the first of the lowest
                if best is None or score[j] < best[0]:
                    best = (score[j], int(c0[j]), int(c1[j]))
        return None if best is None else best[1:]

    def best_separable(self, c0s, c1s) -> tuple | None:
        """As :meth:`best_exhaustive` over every (c0 in c0s, c1 in c1s) with c0s entirely before
        c1s: a row's sides depend on c0 only where it has a point in c0s' range, on c1 only where
        it has one in c1s' range, and on neither elsewhere, so each window is judged alone
        (17 + 17 cuts instead of 17 × 17).  A row with points in both ranges: judged exhaustively."""
        pt = self.pair_point
        w0_pair = (pt >= c0s[0]) & (pt <= c0s[-1])
        w1_pair = (pt >= c1s[0]) & (pt <= c1s[-1])
        in_w0 = np.zeros(self.ng, bool)
        in_w1 = np.zeros(self.ng, bool)
        in_w0[self.pair_row[w0_pair]] = True
        in_w1[self.pair_row[w1_pair]] = True
        if np.any(in_w0 & in_w1):
            return self.best_exhaustive([(c0, c1) for c0 in c0s for c1 in c1s])
        by_row0, by_row1 = in_w0[self.pair_row], in_w1[self.pair_row]
        c1_any, c0_any = np.full(len(c0s), c1s[0]), np.full(len(c1s), c0s[0])   # (it does not matter which)

        def judged(mask, c0, c1):
            rows, in0, in1 = self.sides(mask, c0, c1)
            w = self.weight[rows]
            return w @ in0, w @ in1, np.any(in0 & in1, axis=0)
        r0c, r1c, bad_c = judged(~by_row0 & ~by_row1, c0s[:1], c1s[:1])     # rows no cut moves
        r0a, r1a, bad_a = judged(by_row0, c0s, c1_any)                        # rows near the first cut
        r0b, r1b, bad_b = judged(by_row1, c0_any, c1s)                        # rows near the second
        if bad_c[0]:
            return None
        C0, C1 = np.meshgrid(c0s, c1s, indexing="ij")                        # the order c0, then c1
        score = self.score(C0, C1, r0c[0] + r0a[:, None] + r0b[None, :], r1c[0] + r1a[:, None] + r1b[None, :])
        valid = ~(bad_a[:, None] | bad_b[None, :])
        if not valid.any():
            return None
        j = int(np.flatnonzero(valid.ravel())[np.argmin(score.ravel()[valid.ravel()])])
        return int(C0.ravel()[j]), int(C1.ravel()[j])

    @staticmethod
    def side(p, c0: int, c1: int) -> np.ndarray:
        """Half 0 (strictly between the cuts), 1 (outside them) or 2 (a cut, or global) of points p."""
        return np.where(p < 0, 2, np.where((p == c0) | (p == c1), 2, np.where((p > c0) & (p < c1), 0, 1)))

    def part(self, c0: int, c1: int) -> np.ndarray:
        eq = self.eq
        side, s = self.side(self.points, c0, c1), self.side(self.pair_point, c0, c1)
        in0 = np.bincount(self.pair_row[s == 0], minlength=self.ng) > 0
        in1 = np.bincount(self.pair_row[s == 1], minlength=self.ng) > 0
        rows = np.where(in0, 0, np.where(in1, 1, 2))
        return np.concatenate([side[~self.fixed], rows[~eq], rows[eq], rows[~eq]]).astype(np.int32)


