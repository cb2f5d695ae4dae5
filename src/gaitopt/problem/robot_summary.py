"""A URDF robot as ``gaitopt config --urdf X`` prints it: its own joints and actuators.

:func:`urdf_config` is the configuration with the robot's actuator table written out (every
actuated joint's type and limits, the URDF ``<limit>`` filled in); :func:`config_text` its TOML
without the built-in biped's link and actuator tables (unused with a URDF), followed by comment
lines listing every movable joint (actuated or locked, with its limits), the feet, the mirror map
and the mass.
"""
from __future__ import annotations

import re
from dataclasses import replace

from .robot import RobotDescriptor

BUILTIN_TABLES = ("torso", "thigh", "shin", "hip", "knee")


def urdf_config(cfg, desc: RobotDescriptor):
    """``cfg`` with its robot's joint types and actuator table as the descriptor resolved them."""
    types = dict(zip(desc.joints, desc.actuator_types))
    table = {t: desc.actuator_table[t] for t in dict.fromkeys(desc.actuator_types)}
    return replace(cfg, robot=replace(cfg.robot, joint_types=types, actuators=table))


def _drop_tables(text: str, names) -> str:
    """TOML ``text`` without the tables ``[robot.NAME]`` (each up to the next table header)."""
    out, skip = [], False
    for line in text.splitlines(keepends=True):
        m = re.match(r"\[([^\]]+)\]\s*$", line)
        if m:
            skip = m.group(1) in {f"robot.{n}" for n in names}
        if not skip:
            out.append(line)
    return "".join(out)


def config_text(cfg, desc: RobotDescriptor, derived: dict | None = None) -> str:
    from ..tomlio import dumps

    text = _drop_tables(dumps(urdf_config(cfg, desc), derived or {}), BUILTIN_TABLES)
    return text + "\n" + "\n".join(f"# {line}" for line in summary_lines(desc)) + "\n"


def summary_lines(desc: RobotDescriptor) -> list[str]:
    """The robot's joints, feet, mirror map and mass, one fact a line."""
    lines = [f"{desc.name} from {desc.source}: base link {desc.base_link}, feet {desc.contacts[0]} (first "
             f"stance), {desc.contacts[1]}"]
    if desc.sole:
        hx, hz, tx, tz = desc.sole
        lines.append(f"flat feet: sole from heel ({hx:g}, {hz:g}) to toe ({tx:g}, {tz:g}) m in each foot's frame, "
                     f"{desc.sole_length:g} m long")
    lines.append(f"actuated joints ({len(desc.joints)}), in q order:")
    for jn, t in zip(desc.joints, desc.actuator_types):
        a = desc.actuator_table[t]
        lines.append(f"  {jn}: type {t}, [{a.lower:.4g}, {a.upper:.4g}] rad, {a.torque_limit:.4g} N m, "
                     f"{a.speed_limit:.4g} rad/s")
    if desc.locked:
        lines.append(f"locked joints ({len(desc.locked)}): "
                     + ", ".join(f"{jn} = {v:g}" for jn, v in desc.locked.items()))
    lines.append("mirror: " + "; ".join(desc.mirror_lines()))
    return lines
