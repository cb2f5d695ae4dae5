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
    raise TypeError(type(v))


def _table(obj: Any, prefix: str, lines: list[str]) -> None:
    scalars, subs = [], []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        (subs if dataclasses.is_dataclass(v) else scalars).append((f.name, v))
    if prefix and scalars:
        lines.append(f"\n[{prefix}]")
    for name, v in scalars:
        if v is None:
            lines.append(f"# {name} = (unset: derived default)")
        else:
            lines.append(f"{name} = {_value(v)}")
    for name, v in subs:
        _table(v, f"{prefix}.{name}" if prefix else name, lines)


def dumps(cfg: Any) -> str:
    lines = ["# gaitopt configuration (SI units). Unknown keys are rejected."]
    _table(cfg, "", lines)
    return "\n".join(lines) + "\n"
