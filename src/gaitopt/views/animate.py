"""Animated GIF (and MP4 where an ffmpeg is available) of several steps of running.

Real time by default: frame k shows time k·speed/fps.  The MP4 needs an
ffmpeg executable; one from the optional pip package ``imageio-ffmpeg`` is
used if no ``ffmpeg`` is on PATH, otherwise the MP4 is skipped.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from ..fileio import atomic_file
from . import style
from .data import Run, stance_foot_of_step, state_at
from .kinematics import StickModel
from .snapshots import draw_ground, figure_lines


def frame_times(run: Run, count: int, fps: float, speed: float = 1.0) -> np.ndarray:
    """Times shown by the frames: every speed/fps seconds over ``count`` steps."""
    dt = speed / fps
    n = int(np.floor(count * run.step_period / dt + 1e-9))
    return np.arange(max(n, 1)) * dt


def ffmpeg_path() -> str | None:
    """An ffmpeg executable: on PATH, else from imageio-ffmpeg, else None."""
    exe = shutil.which("ffmpeg")
    if exe:
        return exe
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        return None


@style.styled
def render_frames(run: Run, count: int = 4, fps: float = 25.0, speed: float = 1.0, dpi: int = 100,
                  model: StickModel | None = None, blit: bool = True) -> list[np.ndarray]:
    """RGB frames (H×W×3 uint8) of ``count`` steps, one every speed/fps seconds.  ``blit``:
    draw only what moves over a background drawn once (the same pixels as a whole redraw of
    every frame, ``blit=False``, in about a third of the time)."""
    import matplotlib.pyplot as plt

    model = model or run.model
    times = frame_times(run, count, fps, speed)
    states = [state_at(run, float(t)) for t in times]
    view = "oblique" if model.three_d else "side"     # a 3-D solution: seen from the oblique camera
    com = np.array([model.com(q, view) for q, _, _ in states])
    width = 7.2
    if model.three_d:
        (x_lo, x_hi), (z_lo, z_hi), ground = _oblique_frame(model, states)
    else:
        x_lo = min(q[0] for q, _, _ in states) - 0.55
        x_hi = max(q[0] for q, _, _ in states) + 0.55
        z_lo, z_hi, ground = -0.08, 1.35, None
    fig, (ax,) = style.figure(width, min(5.0, 0.9 + width * (z_hi - z_lo) / (x_hi - x_lo)))
    fig.set_dpi(dpi)
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(z_lo, z_hi)
    ax.set_aspect("equal", adjustable="box")
    ax.grid(False)
    if ground is None:
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
        draw_ground(ax, x_lo, x_hi)
    else:
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_xlabel("oblique view: from the front right, 20° above the ground (floor grid 0.1 m)")
        for xs, ys in ground:
            ax.plot(xs, ys, color=style.GROUND_COLOUR, lw=0.5, alpha=0.6, zorder=1)
    (trail,) = ax.plot([], [], color="#1b7837", lw=1.0, ls=(0, (3, 1.5)), zorder=2)
    caption = ax.text(0.01, 0.98, "", transform=ax.transAxes, ha="left", va="top", fontsize=10,
                      family="monospace")
    g = run.solution["config"]["gait"]
    gait = "Walking" if run.solution.get("gait") == "walk" else "Running"
    ax.set_title(f"{gait} gait, S = {g['step_length']:g} m, T = {g['step_period']:g} s"
                 + (" (real time)" if speed == 1 else f" ({speed:g}× real time)"), loc="left")
    from matplotlib.lines import Line2D

    from .snapshots import FEET_MARKER
    legend = ax.legend(handles=[Line2D([], [], color="#888888", label="contact foot", **FEET_MARKER),
                                Line2D([], [], color="#1b7837", lw=1.0, ls=(0, (3, 1.5)),
                                       label="centre of mass")],
                       loc="upper right", frameon=False, fontsize=8)
    # what changes from frame to frame is drawn over a background drawn once (blitting): the
    # axes, ticks and labels were 80 % of the drawing, redrawn for every frame.  The legend is
    # in a second background, used where nothing that moves comes near it (its text was a
    # quarter of a blitted frame's drawing), and drawn in its turn where something does
    moving = [trail, caption]
    for a in moving + [legend]:
        a.set_animated(True)
    fig.canvas.draw()
    fig.set_layout_engine("none")       # freeze the layout: same axes in every frame
    background = fig.canvas.copy_from_bbox(fig.bbox)
    legend.draw(fig.canvas.get_renderer())
    with_legend = fig.canvas.copy_from_bbox(fig.bbox)
    legend_box = legend.get_window_extent().padded(LEGEND_MARGIN_PT * fig.dpi / 72.0)
    frames, drawn, kinds = [], [], None
    for i, (q, k, phase) in enumerate(states):
        foot = stance_foot_of_step(run, k) if run.is_pinned(phase) else None
        lines = figure_lines(model, q, stance=foot, lw=3.0, zorder=4, view=view)
        if kinds == [kw for _, _, kw in lines]:          # the same links and markers: moved
            for a, (xs, ys, _) in zip(drawn, lines):
                a.set_data(xs, ys)
        else:
            for a in drawn:
                a.remove()
            drawn = [ax.plot(xs, ys, **kw)[0] for xs, ys, kw in lines]
            kinds = [kw for _, _, kw in lines]
        trail.set_data(com[: i + 1, 0], com[: i + 1, 1])
        where = f"stance on {foot.replace('_', ' ')}" if foot else phase
        caption.set_text(f"t = {times[i]:5.3f} s   step {k + 1}/{count}   {where}")
        if blit:
            near = any(a.get_window_extent().overlaps(legend_box) for a in moving + drawn)
            fig.canvas.restore_region(background if near else with_legend)
            for a in sorted(moving + drawn + ([legend] if near else []), key=lambda a: a.get_zorder()):
                ax.draw_artist(a)
        else:
            for a in moving + [legend]:
                a.set_animated(False)
            fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    return frames


def _oblique_frame(model: StickModel, states, cell: float = 0.1):
    """The oblique view's (horizontal, vertical) limits and the floor grid's projected lines
    (every ``cell`` m in x and y under the whole run)."""
    from .kinematics import OBLIQUE

    world = np.array([v for q, _, _ in states for v in model.points(q, "front").values()])   # (y, z)
    xs = np.array([q[0] for q, _, _ in states])
    height = max(float(world[:, 1].max()), 0.1)
    y_half = max(float(np.abs(world[:, 0]).max()) + cell, 2 * cell)
    x0, x1 = np.floor((xs.min() - 0.5 * height) / cell) * cell, np.ceil((xs.max() + 0.5 * height) / cell) * cell
    ys = np.arange(-np.ceil(y_half / cell), np.ceil(y_half / cell) + 1) * cell
    grid = []
    for x in np.arange(x0, x1 + cell / 2, cell):
        grid.append(OBLIQUE @ np.array([[x, x], [ys[0], ys[-1]], [0.0, 0.0]]))
    for y in ys:
        grid.append(OBLIQUE @ np.array([[x0, x1], [y, y], [0.0, 0.0]]))
    robot = np.array([v for q, _, _ in states for v in model.points(q, "oblique").values()])
    flat = np.hstack(grid)
    lo = np.minimum(flat.min(axis=1), robot.min(axis=0)) - 0.05 * height
    hi = np.maximum(flat.max(axis=1), robot.max(axis=0)) + np.array([0.05, 0.25]) * height
    return (lo[0], hi[0]), (lo[1], hi[1]), [(g[0], g[1]) for g in grid]


LEGEND_MARGIN_PT = 3.5   # a link's half width (3 pt lines) and anti-aliased edge beyond its data extent


GIF_COLOURS = 64        # one palette for every frame (gif_palette)


def gif_palette(frames: list[np.ndarray], colours: int = GIF_COLOURS, every: int = 5) -> np.ndarray:
    """``colours`` × 3 uint8 for every frame: half of them the most frequent exact colours of every
    ``every``-th frame (the background, the ground, the links, the text), the other half a
    median cut of the remaining pixels (the anti-aliasing, and thin lines such as the centre of
    mass's trail, none of whose pixels need be exact)."""
    from PIL import Image

    rgb = np.concatenate([f.reshape(-1, 3) for f in frames[::every]])
    keys, inverse, counts = np.unique(_keys(rgb), return_inverse=True, return_counts=True)
    top = np.argsort(-counts, kind="stable")[:colours // 2]
    exact = np.stack([(keys[top] >> 16) & 255, (keys[top] >> 8) & 255, keys[top] & 255], axis=1).astype(np.uint8)
    rest = rgb[~np.isin(inverse.ravel(), top)]
    if len(rest) == 0:
        return exact
    k = min(colours - len(exact), len(rest))
    cut = Image.fromarray(rest[None, :, :]).quantize(colors=k, method=Image.Quantize.MEDIANCUT,
                                                     dither=Image.Dither.NONE)
    used = np.unique(np.asarray(cut))
    more = np.array(cut.getpalette()[:3 * (int(used.max()) + 1)], np.uint8).reshape(-1, 3)[used]
    return np.concatenate([exact, more])


def _keys(rgb: np.ndarray) -> np.ndarray:
    """One integer per colour (0xRRGGBB)."""
    return (rgb[:, 0].astype(np.uint32) << 16) | (rgb[:, 1].astype(np.uint32) << 8) | rgb[:, 2]


def indexed(frame: np.ndarray, palette: np.ndarray) -> np.ndarray:
    """H × W palette indices: each pixel's nearest palette colour (its own where it is one: most
    pixels, found by a sorted lookup; the nearest is searched for the others' distinct colours)."""
    keys = _keys(frame.reshape(-1, 3))
    pal = _keys(palette)
    order = np.argsort(pal)
    at = np.minimum(np.searchsorted(pal[order], keys), len(pal) - 1)
    out = order[at]
    other = pal[out] != keys
    if other.any():
        rest, inverse = np.unique(keys[other], return_inverse=True)
        colours = np.stack([(rest >> 16) & 255, (rest >> 8) & 255, rest & 255], axis=1).astype(np.int64)
        out[other] = ((colours[:, None, :] - palette[None, :, :].astype(np.int64)) ** 2).sum(-1).argmin(1)[
            inverse.ravel()]
    return out.astype(np.uint8).reshape(frame.shape[:2])


def save_gif(frames: list[np.ndarray], path: Path, fps: float) -> Path:
    """Looping GIF, each frame shown 1/fps s (GIF stores multiples of 10 ms), every frame on one
    palette (:func:`gif_palette`).  Per-frame median-cut palettes took 1.5–2.4 s for a report's 50
    frames on a 2-core AMD EPYC (most of it quantising) and 450 kB; one palette 0.8 s
    and 210 kB, as close to the frames (a mean error of 0.09 per channel against 0.095)."""
    from PIL import Image

    palette = gif_palette(frames)
    flat = palette.ravel().tolist()
    images = []
    for f in frames:
        im = Image.frombytes("P", (f.shape[1], f.shape[0]), indexed(f, palette).tobytes())
        im.putpalette(flat)
        images.append(im)
    with atomic_file(path) as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=round(1000.0 / fps), loop=0, optimize=False, disposal=1)
    return path


def save_mp4(frames: list[np.ndarray], path: Path, fps: float, exe: str) -> Path:
    """H.264 MP4 through an ffmpeg executable (frames piped as raw RGB)."""
    import subprocess

    h, w = frames[0].shape[:2]
    cmd = [exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
           "-r", f"{fps:g}", "-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264",
           "-pix_fmt", "yuv420p", "-f", "mp4"]
    with atomic_file(path) as tmp:
        subprocess.run([*cmd, str(tmp)], input=b"".join(f.tobytes() for f in frames), check=True)
    return path


def write_animation(run: Run, out_dir: str | Path, count: int = 4, fps: float = 25.0, speed: float = 1.0,
                    dpi: int = 100, mp4: bool = True) -> list[Path]:
    """Write OUT/animation.gif (and OUT/animation.mp4 if an ffmpeg exists and ``mp4``)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    frames = render_frames(run, count, fps, speed, dpi)
    paths = [save_gif(frames, out / "animation.gif", fps)]
    exe = ffmpeg_path() if mp4 else None
    if exe:
        paths.append(save_mp4(frames, out / "animation.mp4", fps, exe))
    return paths
