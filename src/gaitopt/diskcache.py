"""gaitopt's on-disk cache: one root (``$GAITOPT_CACHE``, default ``~/.cache/gaitopt``) with a
folder per kind (``jit`` for compiled libraries, ``models`` for planar models, ``pieces`` for the
NLP pieces' derivatives), each keeping its newest entries.  Everything in it can be deleted at
any time: it is rebuilt on use."""
from __future__ import annotations

import os
from pathlib import Path

KEEP = 128         # entries kept per folder (the least recently used are removed): about 30 robots
#                    and constraint sets, each with its tcc and optimised builds (40-500 kB each)


def folder(kind: str) -> Path:
    return Path(os.environ.get("GAITOPT_CACHE") or Path.home() / ".cache" / "gaitopt") / kind


def prune(where: Path, pattern: str, keep: int = KEEP) -> None:
    """Remove all but the ``keep`` most recently used (modified) entries matching ``pattern``."""
    entries = sorted(where.glob(pattern), key=lambda p: p.stat().st_mtime, reverse=True)
    for old in entries[keep:]:
        try:
            old.unlink()
        except OSError:
            pass        # another process removed or is replacing it
