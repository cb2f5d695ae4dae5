"""gaitopt's on-disk cache: one root (:func:`root`) with a folder per kind (``jit`` for compiled
libraries, ``kkt`` and ``replay`` for compiled helpers, ``models`` for planar models, ``pieces``
for the NLP pieces' derivatives), each keeping its newest entries.  The root is
``$GAITOPT_CACHE`` when it is set and not empty, otherwise the platform's user cache folder for
gaitopt (``platformdirs.user_cache_dir("gaitopt")``: ``$XDG_CACHE_HOME/gaitopt``, by default
``~/.cache/gaitopt``, on Linux).  Everything in it can be deleted at any time (``gaitopt cache
clear``): it is rebuilt on use.

Each entry is sealed (:func:`place`): beside it a small file with its name and the SHA-256 of its
bytes, written before the entry is moved into place.  An entry is checked against its seal
before it is loaded (:func:`intact`); a truncated, changed or misplaced one is removed with a
warning and rebuilt, never loaded (a damaged compiled library would crash the process).  The
temporary folders and half-written files of a build whose process was killed are removed by the
next build in the same folder (:func:`clean_leftovers`)."""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import warnings
from pathlib import Path

KEEP = 128         # entries kept per folder (the least recently used are removed): about 30 robots
#                    and constraint sets, each with its tcc and optimised builds (40-500 kB each)


def root() -> Path:
    """The cache's root folder (read from the environment at each call; not created here)."""
    where = os.environ.get("GAITOPT_CACHE")
    if where:
        return Path(where)
    import platformdirs

    return Path(platformdirs.user_cache_dir("gaitopt", appauthor=False))


def folder(kind: str) -> Path:
    """The root's folder for entries of ``kind`` (not created here)."""
    return root() / kind


def prune(where: Path, pattern: str, keep: int = KEEP) -> None:
    """Remove all but the ``keep`` most recently used (modified) entries matching ``pattern``,
    each with its seal (:func:`place`)."""
    def mtime(p: Path) -> float:
        try:
            return p.stat().st_mtime
        except OSError:
            return 0.0
    entries = sorted((p for p in where.glob(pattern) if not p.name.endswith(SEAL)), key=mtime, reverse=True)
    for old in entries[keep:]:
        for p in (old, _seal_of(old)):
            try:
                p.unlink()
            except OSError:
                pass        # another process removed or is replacing it


# ------------------------------------------------------------------ integrity

SEAL = ".sha256"           # beside each entry: its name and the SHA-256 of its bytes
WORK = "gaitopt-work-"     # prefix of a build's temporary folder in a cache folder (its owner's pid after it)


class CacheRepaired(RuntimeWarning):
    """A cache entry was damaged (truncated, changed, or another entry's file) and was removed:
    it is rebuilt."""


def _seal_of(path: Path) -> Path:
    return path.with_name(path.name + SEAL)


def _digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _seal_text(name: str, digest: str) -> str:
    return json.dumps({"name": name, "sha256": digest})


def place(done: Path, entry: Path) -> None:
    """Moves the finished file ``done`` into the cache as ``entry``: its seal (``entry`` +
    SEAL: the entry's name and the SHA-256 of its bytes) first, then the file itself, each by an
    atomic rename (a concurrent run sees a whole file or none; a file whose seal is missing or
    does not match is damaged: :func:`intact`)."""
    seal = _seal_of(entry)
    tmp = seal.with_name(f".{seal.name}.{os.getpid()}.tmp")
    tmp.write_text(_seal_text(entry.name, _digest(done)))
    os.replace(tmp, seal)
    os.replace(done, entry)


def write(entry: Path, data: bytes) -> None:
    """Writes ``data`` as the cache entry ``entry`` (sealed: :func:`place`)."""
    entry.parent.mkdir(parents=True, exist_ok=True)
    clean_leftovers(entry.parent)
    tmp = entry.with_name(f".{entry.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    place(tmp, entry)


def intact(entry: Path) -> bool:
    """Whether ``entry`` is in the cache as it was placed there: it exists and its seal names it
    and matches its bytes.  A damaged entry (no seal, another file's seal, truncated or changed
    bytes) is removed with its seal, with a :class:`CacheRepaired` warning naming it, and
    reported missing: the caller builds it again.  Checked before an entry is loaded, so that a
    damaged library is never loaded into the process."""
    try:
        if not entry.is_file():
            return False
        seal = _seal_of(entry)
        try:
            recorded = json.loads(seal.read_text())
            ok = recorded == json.loads(_seal_text(entry.name, _digest(entry)))
            why = "its checksum does not match its content" if not ok else ""
        except (OSError, ValueError):
            ok, why = False, "it has no readable checksum: cut short, or written by an earlier gaitopt"
        if ok:
            return True
        for p in (entry, seal):
            try:
                p.unlink()
            except OSError:
                pass
        warnings.warn(f"gaitopt cache: {entry} was damaged ({why}); removed, and rebuilt", CacheRepaired,
                      stacklevel=2)
        return False
    except OSError:
        return False


def remove(entry: Path) -> None:
    """Removes ``entry`` and its seal (either may be missing)."""
    for p in (entry, _seal_of(entry)):
        try:
            p.unlink()
        except OSError:
            pass


def workdir(where: Path) -> Path:
    """A new temporary folder in the cache folder ``where`` for a build, named with this
    process's id (:func:`clean_leftovers` removes it once that process has ended)."""
    where.mkdir(parents=True, exist_ok=True)
    clean_leftovers(where)
    return Path(tempfile.mkdtemp(dir=where, prefix=f"{WORK}{os.getpid()}-"))


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True                 # someone else's process: not ours to judge
    return True


def clean_leftovers(where: Path) -> int:
    """Removes what builds in ``where`` left behind when their process was killed (SIGKILL, a
    power cut): temporary folders and half-written files whose owner process has ended.
    Returns how many were removed."""
    removed = 0
    try:
        found = list(where.iterdir())
    except OSError:
        return 0
    for p in found:
        name = p.name
        if name.startswith(WORK):
            pid = name[len(WORK):].split("-", 1)[0]
        elif name.startswith(".") and name.endswith(".tmp"):
            pid = name[:-4].rsplit(".", 1)[-1]
        else:
            continue
        if not pid.isdigit() or _alive(int(pid)):
            continue
        if p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
        else:
            try:
                p.unlink()
            except OSError:
                continue
        removed += 1
    return removed
