"""Stick-figure geometry of the robot, built from robot.urdf alone.

Segments join each link's frame origin to its child's (torso origin at the
hip → thigh origin at the hip → shin origin at the knee → foot), plus the
torso from the hip to its top.  The torso top is taken from the URDF: the far
end of the torso's visual geometry along its +z axis (visual origin z +
half the cylinder/box length); if the torso has no visual, twice its centre
of mass offset is used.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from ..models.dynamics import PlanarDynamics, planar_dynamics
from ..models.floating import floating_dynamics, rotation

# the world axes each view draws (horizontal, vertical): the side view x–z, the front view y–z
VIEWS = {"side": (0, 2), "front": (1, 2)}


def oblique_projection(azimuth_deg: float = -60.0, elevation_deg: float = 20.0) -> np.ndarray:
    """2 × 3: world points onto the screen (right, up) of an orthographic camera at ``azimuth``
    about z from +x (−90°: the side view, looking along +y) and ``elevation`` above the ground."""
    a, e = np.radians(azimuth_deg), np.radians(elevation_deg)
    c = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])    # towards the camera
    right = np.array([-c[1], c[0], 0.0]) / np.hypot(c[0], c[1])
    up = np.cross(right, -c)
    return np.vstack([right, up])


# the 3-D animation's camera: in front of the robot's right side, looking down 20°
OBLIQUE = oblique_projection()

def _floats(text: str | None, n: int = 3) -> list[float]:
    return [float(x) for x in (text or " ".join(["0"] * n)).split()]


def torso_top_offset(urdf: str, base: str) -> float:
    """Distance from the base link origin to the torso top along its +z (m)."""
    root = ET.fromstring(urdf)
    link = next((ln for ln in root.iter("link") if ln.get("name") == base), None)
    if link is None:
        raise ValueError(f"URDF has no link {base!r}")
    vis = link.find("visual")
    if vis is not None:
        z0 = _floats(vis.find("origin").get("xyz") if vis.find("origin") is not None else None)[2]
        geo = vis.find("geometry")
        cyl = geo.find("cylinder") if geo is not None else None
        box = geo.find("box") if geo is not None else None
        if cyl is not None:
            return z0 + float(cyl.get("length")) / 2
        if box is not None:
            return z0 + _floats(box.get("size"))[2] / 2
    inert = link.find("inertial")
    if inert is not None and inert.find("origin") is not None:
        return 2 * _floats(inert.find("origin").get("xyz"))[2]
    raise ValueError(f"cannot tell the length of link {base!r} (no visual, no inertial origin)")


def _tree(urdf: str) -> tuple[str, list[tuple[str, str]]]:
    """(root link, [(parent, child)] over every joint)."""
    root = ET.fromstring(urdf)
    edges = [(j.find("parent").get("link"), j.find("child").get("link")) for j in root.iter("joint")]
    children = {c for _, c in edges}
    links = [ln.get("name") for ln in root.iter("link")]
    base = next(ln for ln in links if ln not in children)
    return base, edges


@dataclass
class StickModel:
    """Positions of the points of a stick figure in a view, for the planar q = [x, z, pitch,
    joints...] or (``three_d``) the floating q = [x, y, z, roll, pitch, yaw, joints...]: the
    side view (x, z), or for a 3-D robot also the front view (y, z) and the oblique view
    (:data:`OBLIQUE`)."""

    urdf: str
    joints: tuple[str, ...]
    feet: tuple[str, ...] = ()
    gravity: float = 9.81       # the solve's (only to share its cached model: drawing needs none)
    armature: tuple = ()        # the solve's, per joint (as gravity: drawing needs none)
    springs: tuple = ()         # the solve's, per joint (as gravity: drawing needs none)
    three_d: bool = False       # the solve's base floats in 3-D (solution.json's base has roll)
    soles: tuple = ()           # flat feet: the solve's ((foot, (heel x, z, toe x, z)), ...); drawn heel to toe
    dyn: PlanarDynamics = field(init=False, repr=False)

    def __post_init__(self):
        self.joints = tuple(self.joints)
        self.feet = tuple(self.feet)
        # the model the solve built and cached on disk, if it is this one: 0.05 s, not ADAM's 0.5 s
        # (and in the solve's process that very object, when armature and springs are the solve's)
        model = floating_dynamics if self.three_d else planar_dynamics
        self.dyn = model(self.urdf, self.joints, self.feet, self.gravity, self.armature, self.springs,
                         **({"soles": self.soles} if self.soles else {}))
        self.base, self.edges = _tree(self.urdf)
        self.top = torso_top_offset(self.urdf, self.base)
        self._fns = self.dyn.link_points

    def points(self, q, view: str = "side") -> dict[str, np.ndarray]:
        """World coordinates in ``view`` (side: x, z; front: y, z; oblique: the screen's right
        and up, :data:`OBLIQUE`) of every link frame origin plus ``torso_top``."""
        q = np.asarray(q, float)
        out = {name: np.array(f(q)).ravel() for name, f in self._fns.items()}
        for f in self.feet:
            out[f] = np.array(self.dyn.point_pos[f](q)).ravel()
        if not self.three_d:
            if view != "side":
                raise ValueError("a planar robot has the side view only")
            c, s = np.cos(q[2]), np.sin(q[2])
            out["torso_top"] = out[self.base] + self.top * np.array([s, c])  # +z axis of the base in world
            return out
        up = np.array(rotation(q[3], q[4], q[5]))[:, 2]                    # the base's +z in world
        out["torso_top"] = out[self.base] + self.top * up
        if view == "oblique":
            return {k: OBLIQUE @ v for k, v in out.items()}
        axes = list(VIEWS[view])
        return {k: v[axes] for k, v in out.items()}

    def segments(self, q, view: str = "side") -> list[tuple[str, np.ndarray, np.ndarray]]:
        """[(child link, start, end)] in ``view`` for every joint plus the torso."""
        p = self.points(q, view)
        segs = [(self.base, p[self.base], p["torso_top"])]
        segs += [(c, p[a], p[c]) for a, c in self.edges if a in p and c in p]
        for foot, sole in self.dyn.sole_points.items():          # a flat foot's sole, heel to toe
            if self.three_d and view != "side":                  # its world (x, z): the side view's
                continue
            hx, hz, tx, tz = np.array(sole(np.asarray(q, float))).ravel()
            segs.append((foot, np.array([hx, hz]), np.array([tx, tz])))
        return segs

    def com(self, q, view: str = "side") -> np.ndarray:
        c = np.array(self.dyn.com(np.asarray(q, float))).ravel()
        if not self.three_d:
            return c
        return OBLIQUE @ c if view == "oblique" else c[list(VIEWS[view])]
