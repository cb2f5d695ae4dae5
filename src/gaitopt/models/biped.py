"""The built-in parametric five-link biped as a URDF (paper Fig. 1, Table I).

Frames follow REP-103 (x forward, y left, z up).  The root link is ``torso``;
its frame origin is at the hip axis, the torso extends up along +z.  Both hips
share that axis (offset ±hip_width/2 in y, which does not affect the sagittal
dynamics).  Thigh and shin hang along −z; the point feet ``left_foot`` /
``right_foot`` are massless frames at the shin tips.  All joints rotate about +y.
"""
from __future__ import annotations

from ..config import Link, Robot

LEGS = ("left", "right")
JOINTS = ("left_hip", "left_knee", "right_hip", "right_knee")
FEET = {"left": "left_foot", "right": "right_foot"}
# the actuator table's type of each joint (robot.hip / robot.knee of the config)
ACTUATOR_TYPES = {"left_hip": "hip", "left_knee": "knee", "right_hip": "hip", "right_knee": "knee"}
BASE_LINK = "torso"
RADIUS = 0.03  # visual/axial inertia radius of the rods (m)


def _inertial(link: Link, direction: float) -> str:
    """Inertial block of a rod along z (direction +1 up, −1 down)."""
    i_yy = link.pitch_inertia
    i_zz = 0.5 * link.mass * RADIUS**2
    i_xx = i_yy
    z = direction * link.com_offset
    return (f'<inertial><origin xyz="0 0 {z:.12g}" rpy="0 0 0"/><mass value="{link.mass:.12g}"/>'
            f'<inertia ixx="{i_xx:.12g}" ixy="0" ixz="0" iyy="{i_yy:.12g}" iyz="0" izz="{i_zz:.12g}"/>'
            f'</inertial>')


def _visual(link: Link, direction: float) -> str:
    z = direction * link.length / 2
    return (f'<visual><origin xyz="0 0 {z:.12g}" rpy="0 0 0"/><geometry><cylinder radius="{RADIUS}" '
            f'length="{link.length:.12g}"/></geometry></visual>')


def _joint(name: str, parent: str, child: str, xyz: str, lower: float, upper: float,
           effort: float, velocity: float) -> str:
    return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="0 1 0"/>'
            f'<limit lower="{lower:.12g}" upper="{upper:.12g}" effort="{effort:.12g}" '
            f'velocity="{velocity:.12g}"/></joint>')


def biped_urdf(robot: Robot, name: str = "gaitopt_biped") -> str:
    """URDF text of the five-link biped described by ``robot``."""
    parts = [f'<?xml version="1.0"?>\n<robot name="{name}">',
             f'<link name="{BASE_LINK}">{_inertial(robot.torso, +1)}{_visual(robot.torso, +1)}</link>']
    for leg in LEGS:
        y = robot.hip_width / 2 * (1 if leg == "left" else -1)
        thigh, shin, foot = f"{leg}_thigh", f"{leg}_shin", FEET[leg]
        parts += [
            f'<link name="{thigh}">{_inertial(robot.thigh, -1)}{_visual(robot.thigh, -1)}</link>',
            f'<link name="{shin}">{_inertial(robot.shin, -1)}{_visual(robot.shin, -1)}</link>',
            f'<link name="{foot}"/>',
            _joint(f"{leg}_hip", BASE_LINK, thigh, f"0 {y:.12g} 0", robot.hip.lower, robot.hip.upper,
                   robot.hip.torque_limit, robot.hip.speed_limit),
            _joint(f"{leg}_knee", thigh, shin, f"0 0 {-robot.thigh.length:.12g}", robot.knee.lower,
                   robot.knee.upper, robot.knee.torque_limit, robot.knee.speed_limit),
            f'<joint name="{leg}_ankle_fixed" type="fixed"><parent link="{shin}"/><child link="{foot}"/>'
            f'<origin xyz="0 0 {-robot.shin.length:.12g}" rpy="0 0 0"/></joint>',
        ]
    parts.append("</robot>\n")
    return "\n".join(parts)
