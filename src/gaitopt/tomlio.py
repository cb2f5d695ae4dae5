"""Write a Config as TOML (the inverse of config.load for the values it holds)."""
from __future__ import annotations

import dataclasses
from typing import Any


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_value(str(k))} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def _is_table_map(v: Any) -> bool:
    """A dict of dataclasses (e.g. robot.actuators): written as [prefix.name.KEY] tables."""
    return isinstance(v, dict) and bool(v) and all(dataclasses.is_dataclass(x) for x in v.values())


def _table(obj: Any, prefix: str, lines: list[str], derived: dict | None = None) -> None:
    scalars, subs = [], []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        (subs if dataclasses.is_dataclass(v) or _is_table_map(v) else scalars).append((f.name, v))
    if prefix and scalars:
        lines.append(f"\n[{prefix}]")
    for name, v in scalars:
        where = f"{prefix}.{name}" if prefix else name
        if v is None and derived and where in derived:
            lines.append(f"# {name} = {_value(derived[where])}  (unset: derived from the other settings)")
        elif v is None:
            lines.append(f"# {name} = (unset: derived default)")
        else:
            lines.append(f"{name} = {_value(v)}")
    for name, v in subs:
        where = f"{prefix}.{name}" if prefix else name
        if isinstance(v, dict):
            for key, sub in v.items():
                _table(sub, f"{where}.{key}", lines, derived)
        else:
            _table(v, where, lines, derived)


def dumps(cfg: Any, derived: dict | None = None) -> str:
    """``cfg`` as TOML; ``derived`` (dotted key → value): what an unset key resolves to, shown
    in its comment."""
    lines = ["# gaitopt configuration (SI units). Unknown keys are rejected."]
    _table(cfg, "", lines, derived)
    return "\n".join(lines) + "\n"
