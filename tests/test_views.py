"""Views: plots, snapshots, animation and their CLI, from the files of one solve."""
from __future__ import annotations

import shutil

import numpy as np
import pytest
from PIL import Image

from gaitopt.cli import main
from gaitopt.errors import ConfigError
from gaitopt.views import animate, data, plots, snapshots, style
from gaitopt.views.kinematics import StickModel, torso_top_offset

DPI = 50  # small images keep the tests fast; sizes scale with it


@pytest.fixture(scope="module")
def run(solved_dir):
    return data.load_run(solved_dir)


@pytest.fixture(scope="module")
def model(run):
    return StickModel(run.urdf, run.joints, run.contacts)


def check_png(path, size=None, min_std=5.0):
    """A valid, non-blank PNG (of ``size`` px if given); returns it as an RGB array."""
    assert path.is_file() and path.stat().st_size > 1000, path
    with Image.open(path) as im:
        assert im.format == "PNG"
        im.verify()
    with Image.open(path) as im:
        if size is not None:
            assert im.size == size, (path, im.size, size)
        rgb = np.asarray(im.convert("RGB"), dtype=float)
    assert rgb.std() > min_std, f"{path} looks blank (pixel std {rgb.std():.2f})"
    return rgb


def colour_pixels(rgb, hex_colour, tol=40.0) -> int:
    c = np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)], float)
    return int((np.linalg.norm(rgb - c, axis=-1) < tol).sum())


# ------------------------------------------------------------------ data
@pytest.mark.parametrize("missing", data.FILES)
def test_missing_file_is_one_line_and_exit_2(solved_dir, tmp_path, capsys, missing):
    for name in data.FILES:
        if name != missing:
            shutil.copy(solved_dir / name, tmp_path / name)
    with pytest.raises(ConfigError, match=missing):
        data.load_run(tmp_path)
    for cmd in ("plot", "snapshots", "animate", "report"):
        assert main([cmd, str(tmp_path)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and missing in err[0], err


def test_not_a_directory(tmp_path, capsys):
    assert main(["plot", str(tmp_path / "nope")]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_next_step_by_symmetry(run):
    s0, s1 = data.step(run, 0), data.step(run, 1)
    T, S = run.step_period, run.step_length
    np.testing.assert_allclose(s1["t"], s0["t"] + T)
    np.testing.assert_allclose(s1["base_x"], s0["base_x"] + S)
    np.testing.assert_allclose(s1["base_z"], s0["base_z"])
    for j, m in run.mirror.items():
        np.testing.assert_allclose(s1[f"q_{j}"], s0[f"q_{m}"])
        np.testing.assert_allclose(s1[f"tau_{j}"], s0[f"tau_{m}"])
    stance0 = set(s0["stance_foot"][s0["phase"] == "stance"])
    stance1 = set(s1["stance_foot"][s1["phase"] == "stance"])
    assert stance0 == {run.stance_foot} and stance1 == {run.other_foot(run.stance_foot)}
    # periodic: the state after landing (start of step 1) continues the end of step 0
    two = data.steps(run, 2)
    n = len(s0["t"])
    for j in run.joints:
        assert two[f"q_{j}"][n] == pytest.approx(two[f"q_{j}"][n - 1], abs=1e-6)
    assert two["base_x"][n] == pytest.approx(two["base_x"][n - 1], abs=1e-6)


def test_state_at_interpolates_the_samples(run):
    tr = run.traj
    k = len(tr["t"]) // 3
    q, step, phase = data.state_at(run, float(tr["t"][k]))
    assert step == 0 and phase == tr["phase"][k]
    assert q[0] == pytest.approx(tr["base_x"][k]) and q[3] == pytest.approx(tr[f"q_{run.joints[0]}"][k])
    q1, step1, _ = data.state_at(run, float(tr["t"][k]) + run.step_period)
    assert step1 == 1 and q1[0] == pytest.approx(q[0] + run.step_length)


# ------------------------------------------------------------ kinematics
def test_stick_model_pins_the_stance_foot_and_lands_at_S(run, model):
    tr = run.traj
    cols = ["base_x", "base_z", "base_pitch"] + [f"q_{j}" for j in run.joints]
    Q = np.array([tr[c] for c in cols])
    for k in np.flatnonzero(tr["phase"] == "stance")[::10]:
        np.testing.assert_allclose(model.points(Q[:, k])[run.stance_foot], [0.0, 0.0], atol=2e-3)
    swing = run.other_foot(run.stance_foot)
    np.testing.assert_allclose(model.points(Q[:, -1])[swing], [run.step_length, 0.0], atol=2e-3)
    p = model.points(Q[:, 0])
    torso = run.solution["config"]["robot"]["torso"]["length"]
    pitch = Q[2, 0]  # REP-103: positive pitch tilts the torso's +z axis towards +x
    np.testing.assert_allclose(p["torso_top"] - p[model.base], torso * np.array([np.sin(pitch), np.cos(pitch)]))
    com = model.com(Q[:, 0])
    assert 0.0 < com[1] < p["torso_top"][1]


def test_torso_top_falls_back_to_twice_the_com(run):
    no_visual = run.urdf.split('<link name="torso">')[0] + '<link name="torso"><inertial><origin xyz="0 0 0.25"/>' \
        '<mass value="1"/></inertial></link>'
    assert torso_top_offset(no_visual + "</robot>", "torso") == pytest.approx(0.5)


# ----------------------------------------------------------------- plots
def test_joint_styles_one_hue_per_leg():
    s = style.joint_styles(["left_hip", "left_knee", "right_hip", "right_knee"])
    assert s["left_hip"]["linestyle"] == s["right_hip"]["linestyle"] != s["left_knee"]["linestyle"]
    assert len({v["color"] for v in s.values()}) == 4
    assert s["left_hip"]["color"] in style.LEG_COLOURS["left"]
    assert s["right_knee"]["color"] in style.LEG_COLOURS["right"]


def test_every_plot_is_a_valid_png_and_svg(run, tmp_path):
    paths = plots.write_plots(run, tmp_path, 1, ("png", "svg"), DPI)
    assert {p.name for p in paths} == {f"{n}.{f}" for n in plots.PLOTS for f in ("png", "svg")}
    lh = style.joint_styles(run.joints)
    for name in plots.PLOTS:
        h = 4.6 if name == "base_motion" else 3.8
        rgb = check_png(tmp_path / f"{name}.png", (round(6.4 * DPI), round(h * DPI)))
        if name in plots.JOINT_PLOTS:  # every joint's line was drawn in its colour
            for j in run.joints:
                assert colour_pixels(rgb, lh[j]["color"]) > 20, (name, j)
        svg = (tmp_path / f"{name}.svg").read_text()
        assert svg.lstrip().startswith("<?xml") and "<svg" in svg and "time [s]" in svg


def test_plot_axes_units_legend_and_steps(run):
    count = 3
    fig = plots.build(run, "joint_velocities", count)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "time [s]" and "[rad/s]" in ax.get_ylabel()
    lines = [ln for ln in ax.get_lines() if ln.get_label() in {j.replace("_", " ") for j in run.joints}]
    assert len(lines) == len(run.joints)
    t = lines[0].get_xdata()
    assert np.nanmax(t) == pytest.approx(count * run.step_period)
    assert np.isnan(t).sum() == count - 1  # the lines break at every landing between steps
    legend = [tx.get_text() for tx in fig.legends[0].get_texts()]
    assert "foot on the ground" in legend and "landing impact" in legend
    # stance shading: one span per step, from kT to (k+alpha)T
    spans = [p for p in ax.patches]
    assert len(spans) == count
    x0, x1 = spans[1].get_x(), spans[1].get_x() + spans[1].get_width()
    assert (x0, x1) == pytest.approx((run.step_period, (1 + run.alpha) * run.step_period))
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_grf_plot_shows_the_friction_cone(run):
    fig = plots.build(run, "ground_reaction_force", 1)
    ax = fig.axes[0]
    by_label = {ln.get_label(): ln for ln in ax.get_lines()}
    cone = next(v for k, v in by_label.items() if k.startswith("friction cone"))
    fz = by_label["normal $F_z$"].get_ydata()
    np.testing.assert_allclose(cone.get_ydata(), run.mu * fz)
    assert "[N]" in ax.get_ylabel()
    import matplotlib.pyplot as plt
    plt.close(fig)


# ------------------------------------------------------------- snapshots
def test_snapshots_png(run, tmp_path):
    paths = snapshots.write_snapshots(run, tmp_path, 1, 7, 0.2, ("png",), DPI)
    rgb = check_png(paths[0])
    assert rgb.shape[1] == round(7.0 * DPI)
    assert colour_pixels(rgb, style.LEG_COLOURS["left"][0]) > 20
    assert colour_pixels(rgb, style.LEG_COLOURS["right"][0]) > 20


def test_snapshots_draw_every_frame_and_the_com_path(run, model):
    frames = 6
    fig = snapshots.snapshots_figure(run, 1, frames, 0.0, model=model)
    ax = fig.axes[0]
    torsos = [ln for ln in ax.get_lines() if ln.get_color() == style.TORSO_COLOUR and len(ln.get_xdata()) == 2]
    assert len(torsos) == frames
    com = [ln for ln in ax.get_lines() if ln.get_color() == "#1b7837" and len(ln.get_xdata()) > frames]
    assert len(com) == 1 and np.ptp(com[0].get_xdata()) > 0.5 * run.step_length
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "z [m]"
    import matplotlib.pyplot as plt
    plt.close(fig)


# ------------------------------------------------------------- animation
def test_animation_gif_frames_real_time(run, tmp_path, monkeypatch):
    monkeypatch.setattr(animate, "ffmpeg_path", lambda: None)  # MP4 skipped cleanly without ffmpeg
    steps, fps = 4, 8.0
    paths = animate.write_animation(run, tmp_path, steps, fps, dpi=40)
    assert [p.name for p in paths] == ["animation.gif"]
    expected = int(steps * run.step_period * fps)
    with Image.open(paths[0]) as im:
        assert im.format == "GIF" and im.n_frames >= expected
        assert im.info["duration"] == pytest.approx(1000 / fps, abs=10)  # real time
        im.seek(0)
        a = np.asarray(im.convert("RGB"), float)
        im.seek(im.n_frames // 2)
        b = np.asarray(im.convert("RGB"), float)
    assert a.std() > 5 and np.abs(a - b).mean() > 0.05  # not blank, and it moves
    assert paths[0].stat().st_size < 1.5e6


@pytest.mark.parametrize("loc", ["upper right", "lower center"])
def test_blitted_frames_are_the_whole_redraws(run, monkeypatch, loc):
    """Drawing only what moves over a background drawn once gives every frame's pixels exactly
    as redrawing the whole figure for it (the caption, the trail and the legend included), and
    the stick figure's lines moved from frame to frame are those drawn anew.  The legend is in
    the background where nothing that moves comes near it (its place, upper right: every frame
    of this gait) and drawn in its turn where something does (moved to the lower centre, which
    the runner crosses: some frames)."""
    from matplotlib.axes import Axes
    from matplotlib.transforms import Bbox

    legend = Axes.legend
    monkeypatch.setattr(Axes, "legend", lambda self, *a, **k: legend(self, *a, **{**k, "loc": loc}))
    checks = []
    overlaps = Bbox.overlaps
    monkeypatch.setattr(Bbox, "overlaps", lambda self, other: checks.append(overlaps(self, other)) or checks[-1])
    fast = animate.render_frames(run, 2, 6.0, dpi=60)
    near = sum(checks)
    whole = animate.render_frames(run, 2, 6.0, dpi=60, blit=False)
    assert len(fast) == len(whole) > 3
    assert near == 0 if loc == "upper right" else 0 < near < len(fast)
    for a, b in zip(fast, whole):
        assert a.shape == b.shape and np.array_equal(a, b)


def test_the_gif_holds_the_frames_on_one_palette(run, tmp_path):
    """One palette for all frames, half of it their most frequent exact colours: those pixels come
    back exactly (the background, the links), the others as their nearest colour."""
    frames = animate.render_frames(run, 2, 6.0, dpi=40)
    palette = animate.gif_palette(frames)
    assert palette.shape[1] == 3 and len(palette) <= animate.GIF_COLOURS and [255, 255, 255] in palette.tolist()
    idx = animate.indexed(frames[1], palette)
    brute = ((frames[1].reshape(-1, 1, 3).astype(int) - palette[None].astype(int)) ** 2).sum(-1)
    assert np.array_equal(brute[np.arange(brute.shape[0]), idx.ravel()], brute.min(1))   # the nearest
    path = animate.save_gif(frames, tmp_path / "a.gif", 6.0)
    with Image.open(path) as im:
        assert im.n_frames == len(frames)
        for k, f in enumerate(frames):
            im.seek(k)
            back = np.asarray(im.convert("RGB"))
            exact = np.isin(animate._keys(f.reshape(-1, 3)), animate._keys(palette)).reshape(f.shape[:2])
            assert exact.mean() > 0.9 and np.array_equal(back[exact], f[exact])
            assert np.abs(back.astype(int) - f).mean() < 0.5


def test_frame_times_cover_the_steps(run):
    t = animate.frame_times(run, 4, 25.0)
    assert t[0] == 0 and t[-1] < 4 * run.step_period and len(t) == int(4 * run.step_period * 25)
    assert len(animate.frame_times(run, 4, 25.0, speed=0.5)) == 2 * len(t)


# ------------------------------------------------------------------ CLI
def test_cli_plot_and_snapshots(solved_dir, tmp_path, capsys):
    assert main(["plot", str(solved_dir), "--out", str(tmp_path), "--formats", "png", "--dpi", "40",
                 "--steps", "2"]) == 0
    for name in plots.PLOTS:
        check_png(tmp_path / f"{name}.png")
    assert main(["snapshots", str(solved_dir), "--out", str(tmp_path), "--formats", "png", "--dpi", "40",
                 "--frames", "5"]) == 0
    check_png(tmp_path / "snapshots.png")
    assert "wrote" in capsys.readouterr().out
    assert not (solved_dir / "snapshots.png").exists()  # --out was honoured


def test_cli_rejects_bad_options(solved_dir, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["plot", str(solved_dir), "--steps", "0"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit):
        main(["plot", str(solved_dir), "--formats", "gif"])
    assert main(["snapshots", str(solved_dir), "--spread", "-1"]) == 2
    capsys.readouterr()


def test_cli_help_lists_the_view_commands(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for cmd in ("plot", "snapshots", "animate", "report"):
        assert cmd in out


def test_animation_mp4_where_ffmpeg_exists(run, tmp_path):
    if animate.ffmpeg_path() is None:
        pytest.skip("no ffmpeg on PATH and no imageio-ffmpeg: the MP4 is optional")
    paths = animate.write_animation(run, tmp_path, 4, 5.0, dpi=40)
    assert [p.name for p in paths] == ["animation.gif", "animation.mp4"]
    assert paths[1].read_bytes()[4:8] == b"ftyp"
