"""Writing files so that nothing a user had is lost: a file appears whole or not at all.

``atomic_file(path)`` yields a temporary path beside ``path`` to write; on
success it is flushed to disk and renamed over ``path`` (``os.replace`` is
atomic on POSIX), on failure removed.  A reader therefore sees the old file or
the new one, never a truncated one, whatever kills the writer.

``check_writable_dir`` tells before any long work whether a directory can be
written, with one line naming the problem (views call it before rendering).
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from .errors import ConfigError


def fsync_path(path: Path) -> None:
    """Flush a file's (or a directory's) data to disk; ignored where the platform refuses."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_file(path: str | Path):
    """``with atomic_file(p) as tmp: write(tmp)``: ``p`` is replaced by ``tmp`` only if the block succeeds."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        fsync_path(tmp)
        os.chmod(tmp, 0o644 & ~umask())
        try:
            os.replace(tmp, path)
        except OSError as exc:      # the message names the file asked for, not the temporary one
            raise type(exc)(exc.errno, exc.strerror, str(path)) from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_bytes(path: str | Path, data: bytes) -> Path:
    with atomic_file(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path: str | Path, text: str) -> Path:
    return write_bytes(path, text.encode("utf-8"))


def umask() -> int:
    """The process's umask (read without changing it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_writable_dir(path: str | Path, option: str = "--out") -> Path:
    """``path`` as a directory that exists or can be created and can be written.

    Raises ConfigError(option, ...) for an empty path, a path that is a file
    or a device, a path under a file, or a directory without write permission."""
    if str(path).strip() == "":
        raise ConfigError(option, "is empty; give a directory, e.g. --out out")
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ConfigError(option, f"{str(p)!r} exists and is not a directory; give a directory")
    probe = p
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError(option, f"{str(p)!r} lies under {str(probe)!r}, which is a file, not a directory")
    try:
        tempfile.TemporaryDirectory(dir=probe).cleanup()
    except OSError as exc:
        raise ConfigError(option, f"cannot write in {str(probe)!r} ({exc.strerror or exc}); choose a "
                          "writable directory") from None
    return p
