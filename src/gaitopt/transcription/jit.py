"""Optional compiled pieces: C code generated for a piece's functions (value,
Jacobian, Hessian, gradient), compiled once with the system C compiler and
cached on disk, keyed by the hash of the generated source — so the key
covers the robot, the constraints and the cost that shaped the functions,
and nothing else (S, T and the weights are parameters, not in the code).

``solver.jit = true`` turns it on; ``GAITOPT_CACHE`` (default
``~/.cache/gaitopt``) says where the libraries live.  A compile failure (no
compiler) is reported and the SX functions are used instead: the numbers are
the same either way, only the speed differs.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as cs

from ..errors import GaitoptError


def cache_dir() -> Path:
    return Path(os.environ.get("GAITOPT_CACHE") or Path.home() / ".cache" / "gaitopt") / "jit"


def compiler() -> str | None:
    return shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")


def compiled(functions: list[cs.Function], tag: str) -> list[cs.Function]:
    """The same functions, compiled (from the cache when this source was compiled before)."""
    cc = compiler()
    if cc is None:
        raise GaitoptError("solver.jit: no C compiler (gcc or cc) on PATH; install one or set solver.jit = false")
    with tempfile.TemporaryDirectory() as tmp:
        gen = cs.CodeGenerator(f"{tag}.c", {"with_header": False})
        for f in functions:
            gen.add(f)
        path = gen.generate(tmp + os.sep)
        source = Path(path).read_bytes()
    key = hashlib.sha256(source + cs.__version__.encode()).hexdigest()[:20]
    lib = cache_dir() / f"{tag}_{key}.so"
    if not lib.exists():
        lib.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
            src = Path(tmp) / f"{tag}.c"
            src.write_bytes(source)
            out = Path(tmp) / lib.name
            r = subprocess.run([cc, "-O1", "-fPIC", "-shared", str(src), "-o", str(out), "-lm"],
                               capture_output=True, text=True)
            if r.returncode != 0:
                raise GaitoptError(f"solver.jit: compiling {tag} failed: {r.stderr.strip()[:300]}")
            os.replace(out, lib)        # atomic: a concurrent run sees the whole library or none
    return [cs.external(f.name(), str(lib)) for f in functions]
