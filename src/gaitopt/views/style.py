"""One look for every figure: fonts, sizes, and a fixed colour per joint.

Joint colours: one hue family per leg (left = blues, right = reds), the hip
solid and darker, the knee dashed and lighter; other joints greys.  The same
leg colours are used for the stick figures.
"""
from __future__ import annotations

import functools

import matplotlib

matplotlib.use("Agg")  # headless: set before pyplot is imported anywhere in views

import matplotlib.pyplot as plt  # noqa: E402

LEG_COLOURS = {
    "left": ("#1f4e9c", "#5aa0dc", "#8cc0ea", "#b9d8f2"),
    "right": ("#b2182b", "#ef7f4f", "#f4a582", "#fbd0b9"),
    "other": ("#333333", "#777777", "#aaaaaa", "#cccccc"),
}
LINESTYLES = ("-", (0, (5, 2)), (0, (1.5, 1.5)), (0, (5, 1.5, 1.5, 1.5)))
TORSO_COLOUR = "#222222"
STANCE_SHADE = "#e8e8e8"
IMPACT_COLOUR = "#000000"
IMPACT_STYLE = (0, (6, 2, 1.5, 2))  # dash-dot
GROUND_COLOUR = "#555555"

RC = {
    "font.size": 10,
    "axes.titlesize": 11,
    "figure.titlesize": 11,
    "axes.labelsize": 10,
    "legend.fontsize": 9,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "axes.grid": True,
    "grid.alpha": 0.35,
    "grid.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "lines.linewidth": 1.8,
    "savefig.bbox": "standard",
    "svg.fonttype": "none",
    "figure.dpi": 100,
}


def file_stem(name: str) -> str:
    """A joint's or type's name as part of a file name: a "/" (a namespace in a URDF's names)
    becomes "_", so that the figure lands in the folder asked for, not in a subfolder."""
    return name.replace("/", "_")


def side(joint: str) -> str:
    """'left', 'right' or 'other' from the joint (or link) name (the side
    patterns of problem/robot.py: left_/right_, L_/R_, FL_/FR_, _l/_r)."""
    n = joint.lower()
    if n.startswith(("left", "l_", "fl_")) or n.endswith("_l"):
        return "left"
    if n.startswith(("right", "r_", "fr_")) or n.endswith("_r"):
        return "right"
    return "other"


def joint_styles(joints) -> dict[str, dict]:
    """matplotlib line keywords (color, linestyle, label) for every joint:
    the i-th joint of a leg gets shade i and line style i."""
    count = {"left": 0, "right": 0, "other": 0}
    out = {}
    for j in joints:
        s = side(j)
        i = count[s]
        count[s] += 1
        out[j] = {"color": LEG_COLOURS[s][i % 4], "linestyle": LINESTYLES[i % 4],
                  "label": j.replace("_", " ")}
    return out


def leg_colour(link: str) -> str:
    """Stick-figure colour of a link: its leg's darkest shade."""
    return LEG_COLOURS[side(link)][0] if side(link) != "other" else TORSO_COLOUR


def styled(fn):
    """Decorator: build the figure under the house rcParams."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with plt.rc_context(RC):
            return fn(*args, **kwargs)
    return wrapper


def figure(width_in: float = 6.4, height_in: float = 3.6, nrows: int = 1, sharex: bool = True):
    """A new figure (constrained layout: no overlapping labels); call inside ``styled``."""
    fig, axes = plt.subplots(nrows, 1, figsize=(width_in, height_in), sharex=sharex,
                             layout="constrained", squeeze=False)
    return fig, list(axes[:, 0])


def save(fig, stem, formats=("png", "svg"), dpi: int = 150) -> list:
    """Write ``stem.<fmt>`` for every format, close the figure, return the paths."""
    from pathlib import Path

    from ..fileio import atomic_file

    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    with plt.rc_context(RC):
        for i, fmt in enumerate(formats):
            p = stem.with_name(f"{stem.name}.{fmt}")     # not with_suffix: a name may hold dots
            with atomic_file(p) as tmp:
                fig.savefig(tmp, dpi=dpi, format=fmt, metadata={"Software": "gaitopt"} if fmt == "png" else None)
            paths.append(p)
            if i == 0:
                # the constrained layout is done: the other formats keep it instead of running it
                # again (with a layout engine every savefig draws the figure twice); the six joint
                # plots' SVGs 1.6 -> 1.1 s
                fig.set_layout_engine("none")
    plt.close(fig)
    return paths


def png_bytes(fig, dpi: int = 110) -> bytes:
    """The figure as PNG bytes (for inlining), then closed."""
    import io

    buf = io.BytesIO()
    with plt.rc_context(RC):
        fig.savefig(buf, dpi=dpi, format="png")
    plt.close(fig)
    return buf.getvalue()
