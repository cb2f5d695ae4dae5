"""Write a Config as TOML (the inverse of config.load for the values it holds).

The values, keys and table headers are written by :mod:`tomli_w` (which escapes strings and
quotes keys such as ``"hip v2.1"`` where TOML needs it); this module only decides the layout:
one table per dataclass, in field order, with a comment line for each unset (``None``) key,
which TOML cannot hold.  Each header and each ``key = value`` line is its own small tomli_w
document (a plain dict such as robot.lock one whole), so a comment can sit under the header of
the table its key belongs to and the keys keep their dataclass order.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from typing import Any

import tomli_w

HEADER = "# gaitopt configuration (SI units). Unknown keys are rejected."

KeyPath = tuple[str, ...]


def _is_table_map(v: Any) -> bool:
    """A dict of dataclasses (e.g. robot.actuators): one [prefix."name"] table per entry."""
    return isinstance(v, Mapping) and bool(v) and all(dataclasses.is_dataclass(x) for x in v.values())


def _tables(obj: Any, path: KeyPath = (), entry: bool = False) -> Iterator[tuple[KeyPath, list[tuple[str, Any]],
                                                                             Mapping | None]]:
    """The tables of the dataclass tree ``obj``, parents before children: (path, the table's own
    keys in field order with their values, None where unset) for a dataclass, or (path, [], the
    mapping) for a plain dict such as robot.lock (written by tomli_w whole).  An empty plain dict
    of an ``entry`` of a table map (a phase's pivot) has no table: one header per phase would
    say nothing; the top-level ones (robot.lock, gait.phases) stay, to show where they go."""
    own, subs = [], []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v) or isinstance(v, Mapping):
            subs.append((f.name, v))
        else:
            own.append((f.name, v))
    yield path, own, None
    for name, v in subs:
        if dataclasses.is_dataclass(v):
            yield from _tables(v, path + (name,))
        elif _is_table_map(v):
            for key, sub in v.items():
                yield from _tables(sub, path + (name, str(key)), entry=True)
        elif v or not entry:
            yield path + (name,), [], v


def _nest(path: KeyPath, table: Mapping) -> dict:
    out: dict = dict(table)
    for part in reversed(path):
        out = {part: out}
    return out


def to_toml_dict(cfg: Any) -> dict:
    """``cfg`` as the nested dict its TOML holds (unset keys left out): what
    ``tomllib.loads(dumps(cfg))`` gives."""
    out: dict = {}
    for path, own, mapping in _tables(cfg):
        node = out
        for part in path:
            node = node.setdefault(part, {})
        node.update(mapping if mapping is not None else {k: v for k, v in own if v is not None})
    return out


def _key(name: str) -> str:
    """``name`` as a TOML key, quoted by tomli_w where needed."""
    return tomli_w.dumps({name: 0}).removesuffix(" = 0\n")


def _inline(v: Any) -> str:
    """``v`` as a TOML value on one line (for a comment): scalars written by tomli_w, arrays and
    tables of them joined inline."""
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_inline(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{_key(str(k))} = {_inline(x)}" for k, x in v.items()) + " }" if v else "{}"
    return tomli_w.dumps({"v": v}).removeprefix("v = ").removesuffix("\n")


def _unset(name: str, where: str, derived: Mapping | None) -> str:
    value = derived.get(where) if derived else None
    if value is None:
        return f"# {_key(name)} = (unset: derived default)"
    return f"# {_key(name)} = {_inline(value)}  (unset: derived from the other settings)"


def dumps(cfg: Any, derived: Mapping | None = None) -> str:
    """``cfg`` as TOML; ``derived`` (dotted key → value): what an unset key resolves to, shown
    in its comment (``# starts = ["guess"]  (unset: derived from the other settings)``)."""
    chunks = [HEADER]
    for path, own, mapping in _tables(cfg):
        if mapping is not None:                       # a plain dict: header and entries by tomli_w
            chunks.append(tomli_w.dumps(_nest(path, mapping)).rstrip("\n"))
            continue
        lines = [tomli_w.dumps(_nest(path, {})).rstrip("\n")] if path else []   # the [header]
        for name, v in own:
            if v is None:
                lines.append(_unset(name, ".".join(path + (name,)), derived))
            else:
                lines.append(tomli_w.dumps({name: v}).rstrip("\n"))
        if lines:
            chunks.append("\n".join(lines))
    # the header comment and the root keys as one block, then a blank line before each table
    return chunks[0] + "\n" + "\n\n".join(chunks[1:]) + "\n"
