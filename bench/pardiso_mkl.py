"""IPOPT with Intel MKL's PARDISO instead of MUMPS, through IPOPT's run-time Pardiso loader.

    .venv/bin/pip install mkl          # 230 MB, not a dependency of gaitopt
    .venv/bin/python bench/pardiso_mkl.py [CONFIG.toml] [--mkl PATH/libmkl_rt.so.3] [--max-iter 400]
                                          [--out bench/pardiso_mkl.md]

casadi's IPOPT cannot use MKL's PARDISO directly (`pardisomkl` is not compiled in), but it can load
a pardiso-project.org library at run time (`linear_solver = pardiso`, `pardisolib`).
`bench/pardiso_mkl.c` is such a library that forwards to MKL; it is compiled here with `$CC` or gcc.
Each variant solves the problem once from the built-in guess (the NLP's set-up included) and
prints the iterations, cost, wall time, and PARDISO's analyses (phase 11), factorisations
(phase 22) and solves (phase 33) with their seconds.  Measured on the default problem in the
tenth session (docs/speed-history.md): a factorisation takes as long as MUMPS's, and PARDISO's
static pivoting perturbs some 300 pivots per factorisation, so the inertia IPOPT needs is often
wrong and the analysis is redone.
"""
from __future__ import annotations

import argparse
import ctypes
import dataclasses
import glob
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gaitopt
from gaitopt import api
from gaitopt import config as C
from gaitopt.solvers import ipopt as I
from speed import machine

HERE = Path(__file__).resolve().parent

# (name, IPOPT options, PARDISO iparm overrides "k=v,...")
VARIANTS = (
    ("MUMPS (gaitopt's default)", {}, ""),
    ("PARDISO as IPOPT sets it", {"linear_solver": "pardiso"}, ""),
    ("PARDISO, 1x1 pivots, perturbation 1e-8, analysis redone only for wrong inertia",
     {"linear_solver": "pardiso", "pardiso_redo_symbolic_fact_only_if_inertia_wrong": "yes"}, "20=0,9=8"),
)


def find_mkl(given: str | None) -> str | None:
    if given:
        return given if Path(given).is_file() else None
    for d in (Path(sys.prefix) / "lib", Path(sys.base_prefix) / "lib"):
        hits = sorted(glob.glob(str(d / "libmkl_rt.so.*")))
        if hits:
            return hits[-1]
    return None


def build_shim(out: Path) -> Path:
    lib = out / "libpardiso_mkl.so"
    cc = os.environ.get("CC", "gcc")
    subprocess.run([cc, "-O2", "-shared", "-fPIC", "-o", str(lib), str(HERE / "pardiso_mkl.c"), "-ldl"],
                   check=True)
    return lib


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("config", nargs="?", default=None)
    ap.add_argument("--mkl", default=None, help="path to libmkl_rt.so.* (default: the venv's lib/)")
    ap.add_argument("--max-iter", type=int, default=400)
    ap.add_argument("--out", default=None, help="also write the table (markdown) here")
    a = ap.parse_args()
    mkl = find_mkl(a.mkl)
    if mkl is None:
        sys.exit("MKL not found: run `.venv/bin/pip install mkl` (230 MB) or pass --mkl PATH/libmkl_rt.so.3")
    os.environ["GAITOPT_MKL_RT"] = mkl
    cfg = C.load(a.config)
    cfg = dataclasses.replace(cfg, solver=dataclasses.replace(cfg.solver, max_iter=a.max_iter))
    original = I.ipopt_options
    with tempfile.TemporaryDirectory() as tmp:
        lib = build_shim(Path(tmp))
        shim = ctypes.CDLL(str(lib))
        calls, secs = (ctypes.c_int * 34)(), (ctypes.c_double * 34)()
        lines = [f"Machine: {machine()}. MKL: {Path(mkl).name}. {a.config or 'The default problem'}: "
                 f"one solve each from the built-in guess (the NLP's set-up included), at most "
                 f"{a.max_iter} iterations:", "",
                 "| linear solver | status | iterations | cost | wall [s] | analyses | factorisations | solves |",
                 "|---|---|---|---|---|---|---|---|"]
        print("\n".join(lines), flush=True)
        for name, extra, iparm in VARIANTS:
            opts_extra = dict(extra, pardisolib=str(lib)) if extra else {}

            def options(opts_extra=opts_extra, **kw):
                o = original(**kw)
                o["ipopt"].update(opts_extra)
                return o
            I.ipopt_options = options
            os.environ["GAITOPT_MKL_IPARM"] = iparm
            api._BUILT.__dict__.pop("cache", None)
            shim.gaitopt_pardiso_stats(calls, secs)
            before = [(calls[k], secs[k]) for k in (11, 22, 33)]
            t0 = time.perf_counter()
            sol = gaitopt.solve(cfg)
            wall = time.perf_counter() - t0
            shim.gaitopt_pardiso_stats(calls, secs)
            phases = ["–" if not extra else f"{calls[k] - c0} ({secs[k] - s0:.2f} s)"
                      for k, (c0, s0) in zip((11, 22, 33), before)]
            lines.append(f"| {name} | {sol.status} | {sol.iterations} | {sol.costs[sol.cost_name]:.4f} | "
                         f"{wall:.2f} | " + " | ".join(phases) + " |")
            print(lines[-1], flush=True)
        I.ipopt_options = original
    if a.out:
        Path(a.out).write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
