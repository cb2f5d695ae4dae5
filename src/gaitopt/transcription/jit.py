"""Compiled pieces: C code generated for a piece's functions (value, Jacobian,
Hessian, gradient), compiled once with the system C compiler and cached on
disk, keyed by the hash of the generated source — so the key covers the robot,
the constraints and the cost that shaped the functions, and nothing else (S, T
and the weights are parameters, not in the code).

On by default (``solver.jit``; ``false`` keeps casadi's SX virtual machine).
``GAITOPT_CACHE`` (default ``~/.cache/gaitopt``) says where the libraries live;
the newest ``diskcache.KEEP`` are kept.  Without a compiler, or when compiling fails, a
warning says so and the SX functions are used: the numbers are the same either
way, only the speed differs.

``-O0``, not ``-O1``, measured on the default problem (670 kB of C, 2 cores):
the compile takes 0.95 s instead of 2.9 s, and the stance dynamics' Hessian over
its 121 points 1.0 ms instead of 0.6–0.8 ms (6.2 ms in the SX virtual machine).
A first solve of a new robot or constraint set pays that compile (CLI 5.1 s against
4.4 s uncompiled); every later one is faster (3.8 s).
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as cs

from .. import diskcache

CFLAGS = ("-O0", "-fPIC", "-shared")


def cache_dir() -> Path:
    return diskcache.folder("jit")


def compiler() -> str | None:
    return shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")


def compiled(functions: list[cs.Function], tag: str) -> list[cs.Function]:
    """The same functions, compiled (from the cache when this source was compiled
    before); the functions themselves, with a warning, when they cannot be."""
    cc = compiler()
    if cc is None:
        warnings.warn("solver.jit: no C compiler (gcc or cc) on PATH; using casadi's SX functions "
                      "(same numbers, slower; install gcc or set solver.jit = false)", RuntimeWarning,
                      stacklevel=2)
        return functions
    with tempfile.TemporaryDirectory() as tmp:
        gen = cs.CodeGenerator(f"{tag}.c", {"with_header": False})
        for f in functions:
            gen.add(f)
        path = gen.generate(tmp + os.sep)
        source = Path(path).read_bytes()
    key = hashlib.sha256(source + cs.__version__.encode() + " ".join(CFLAGS).encode()).hexdigest()[:20]
    lib = cache_dir() / f"{tag}_{key}.so"
    try:
        if lib.exists():
            os.utime(lib)                       # recently used: kept by diskcache.prune
        else:
            lib.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
                src = Path(tmp) / f"{tag}.c"
                src.write_bytes(source)
                out = Path(tmp) / lib.name
                r = subprocess.run([cc, *CFLAGS, str(src), "-o", str(out), "-lm"], capture_output=True, text=True)
                if r.returncode != 0:
                    raise RuntimeError(r.stderr.strip()[:300] or f"{cc} exited with status {r.returncode}")
                os.replace(out, lib)        # atomic: a concurrent run sees the whole library or none
            diskcache.prune(lib.parent, "*.so")
        return [cs.external(f.name(), str(lib)) for f in functions]
    except (OSError, RuntimeError) as exc:
        warnings.warn(f"solver.jit: compiling {tag} failed ({exc}); using casadi's SX functions "
                      "(same numbers, slower)", RuntimeWarning, stacklevel=2)
        return functions
