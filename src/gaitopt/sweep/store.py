"""A sweep's results folder: lossless under any kill, resumable, refused for another configuration.

Layout of ``OUT``::

    sweep.json            what was swept (the configuration, the axes) and its fingerprint
    points/pNNNN/         each point's solution folder (robot.urdf, trajectory.csv, solution.json),
                          its row (row.json) and, when it converged, its raw values (warm.pkl: the
                          warm start of its neighbours when the sweep is resumed)
    points.parquet        one row per finished point (pyarrow), rebuilt from the rows
    points.csv            the same table as CSV

A point is written into a staging folder (``points/.pNNNN.partial-…``), every file flushed to
disk, then renamed to ``points/pNNNN`` in one step: a point is there whole or not at all, whatever
kills the process.  The tables are rebuilt from the rows after each point and replaced atomically
(fileio.atomic_file), so they too are never half written; they may lag a point behind a kill,
and the next run (or ``sweep-plot``) rebuilds them.  A point is finished when its folder exists:
re-running the same sweep solves only the others.
"""
from __future__ import annotations

import hashlib
import json
import os
import pickle
import shutil
from pathlib import Path

from ..errors import ConfigError
from ..fileio import atomic_file, fsync_path

FORMAT = 1
SPEC = "sweep.json"
POINTS = "points"
TABLES = ("points.parquet", "points.csv")
ROW, WARM = "row.json", "warm.pkl"


def fingerprint(spec: dict) -> str:
    return hashlib.sha256(json.dumps(spec, sort_keys=True, default=repr).encode()).hexdigest()


def _first_difference(a, b, path: str = "") -> str:
    """The first dotted key at which ``a`` and ``b`` differ (for the refusal's message)."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b), key=str):
            if a.get(k) != b.get(k):
                return _first_difference(a.get(k), b.get(k), f"{path}.{k}" if path else str(k))
        return path
    return path or "the sweep"


class Store:
    """The results folder ``out`` of the sweep ``spec`` (config and axes, JSON-able)."""

    def __init__(self, out: str | Path, spec: dict, restart: bool = False):
        self.out = Path(out)
        self.spec = spec
        self.points = self.out / POINTS
        key = fingerprint(spec)
        old = self.check(out, spec, restart)
        if old is not None and old.get("fingerprint") != key:
            self._clear()
        self.points.mkdir(parents=True, exist_ok=True)
        for stale in self.points.glob(".*.partial-*"):       # a point whose writer was killed: not finished
            shutil.rmtree(stale, ignore_errors=True)
        if old is None or old.get("fingerprint") != key:
            with atomic_file(self.out / SPEC) as tmp:
                tmp.write_text(json.dumps({"format": FORMAT, "fingerprint": key, "spec": spec}, indent=2,
                                          default=repr), encoding="utf-8")
            fsync_path(self.out)
        self.rows = {pid: self.row(pid) for pid in self.finished()}

    @classmethod
    def check(cls, out: str | Path, spec: dict, restart: bool = False) -> dict | None:
        """The sweep.json of ``out`` (None: a new sweep), or a ConfigError where ``out`` holds something
        else, or a sweep of another configuration and not ``restart``; writes nothing."""
        self = cls.__new__(cls)
        self.out, self.points = Path(out), Path(out) / POINTS
        old = self._read_spec()
        if old is None and self.out.exists() and (not self.out.is_dir() or any(self.out.iterdir())):
            raise ConfigError("--out", f"{self.out} is not an empty folder and holds no sweep ({SPEC} is missing); "
                              "give a new or empty folder")
        if old is not None and old.get("fingerprint") != fingerprint(spec) and not restart:
            n = len(self.finished())
            what = _first_difference(old.get("spec", {}), spec)
            raise ConfigError("--restart", f"{self.out} holds a sweep of another configuration ({what} differs; "
                              f"{n} points); rerun with --restart to discard them, or give another --out")
        return old

    def _read_spec(self) -> dict | None:
        try:
            return json.loads((self.out / SPEC).read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            raise ConfigError("--out", f"{self.out / SPEC} cannot be read ({exc}); --restart starts the sweep "
                              "again") from None

    def _clear(self) -> None:
        shutil.rmtree(self.points, ignore_errors=True)
        for name in TABLES:
            (self.out / name).unlink(missing_ok=True)

    def finished(self) -> list[str]:
        if not self.points.is_dir():
            return []
        return sorted(p.name for p in self.points.iterdir() if not p.name.startswith(".") and (p / ROW).is_file())

    def row(self, pid: str) -> dict:
        return json.loads((self.points / pid / ROW).read_text(encoding="utf-8"))

    def warm(self, pid: str):
        """The raw values of a finished point that converged (None otherwise)."""
        try:
            with open(self.points / pid / WARM, "rb") as fh:
                return pickle.load(fh)
        except FileNotFoundError:
            return None

    def write(self, result: dict) -> bool:
        """Write a point's folder in one step; False (nothing written) when it is there already."""
        pid = result["id"]
        if pid in self.rows:
            return False
        stage = self.points / f".{pid}.partial-{os.getpid()}"
        shutil.rmtree(stage, ignore_errors=True)
        stage.mkdir()
        for name, text in result["files"].items():
            (stage / name).write_text(text, encoding="utf-8")
        if result.get("raw") is not None:
            with open(stage / WARM, "wb") as fh:
                pickle.dump(result["raw"], fh, protocol=pickle.HIGHEST_PROTOCOL)
        (stage / ROW).write_text(json.dumps(result["row"], indent=1), encoding="utf-8")
        for f in stage.iterdir():
            fsync_path(f)
        fsync_path(stage)
        os.rename(stage, self.points / pid)
        fsync_path(self.points)
        self.rows[pid] = result["row"]
        return True

    def write_tables(self) -> None:
        """points.parquet and points.csv from the rows, in point order, each replaced atomically."""
        write_tables(self.out, [self.rows[k] for k in sorted(self.rows)])


def _column_types(rows: list[dict]):
    """One arrow type per column: bool, int64 (``iterations``), string, else float64."""
    import pyarrow as pa

    names: list[str] = []
    for r in rows:
        names += [k for k in r if k not in names]
    types = {}
    for n in names:
        vals = [r[n] for r in rows if r.get(n) is not None]
        if vals and all(isinstance(v, bool) for v in vals):
            types[n] = pa.bool_()
        elif vals and all(isinstance(v, int) and not isinstance(v, bool) for v in vals) and n == "iterations":
            types[n] = pa.int64()
        elif vals and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
            types[n] = pa.float64()
        else:
            types[n] = pa.string()
    return names, types


def table(rows: list[dict]):
    """The rows as a pyarrow Table (missing figures null)."""
    import pyarrow as pa

    names, types = _column_types(rows)
    cols = {}
    for n in names:
        t = types[n]
        vals = [r.get(n) for r in rows]
        if t == pa.string():
            vals = [None if v is None else str(v) for v in vals]
        elif t == pa.float64():
            vals = [None if v is None else float(v) for v in vals]
        cols[n] = pa.array(vals, type=t)
    return pa.table(cols)


def write_tables(out: Path, rows: list[dict]) -> None:
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    t = table(rows)
    with atomic_file(out / TABLES[0]) as tmp:
        pq.write_table(t, tmp)
    with atomic_file(out / TABLES[1]) as tmp:
        pacsv.write_csv(t, tmp)


def read_rows(out: str | Path) -> list[dict]:
    """The finished points' rows of the sweep in ``out`` (from the points' own rows, so that a
    table lagging a kill behind is not a loss), in point order; a ConfigError if ``out`` holds no sweep."""
    out = Path(out)
    if not (out / SPEC).is_file():
        raise ConfigError("DIR", f"{out} holds no sweep ({SPEC} is missing); give the --out of `gaitopt sweep`")
    pts = out / POINTS
    ids = sorted(p.name for p in pts.iterdir() if not p.name.startswith(".") and (p / ROW).is_file()) \
        if pts.is_dir() else []
    return [json.loads((pts / i / ROW).read_text(encoding="utf-8")) for i in ids]
