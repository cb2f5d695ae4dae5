"""One self-contained HTML report of a solve: DIR/report.html.

No network is needed to view it: every image (figures as PNG, the animation
as GIF) is inlined as base64, the CSS is inline, and there are no scripts.
Contents: status and verification figures, gait summary, the actuator table
beside the paper's Table III, the limits that bind (where solution.json has them), every
figure, the animation, the configuration.

The caller adds sections of its own after the verification (``sections``: functions of the
run's directory that return HTML, '' for none): the commands pass the MuJoCo replay's
(replay/report.py), which the views know nothing of.
"""
from __future__ import annotations

import base64
import html
from collections.abc import Callable, Sequence
from pathlib import Path

from ..fileio import check_writable_dir, write_text
from . import style
from .data import Run, load_run

TABLE_ROWS = (
    ("peak_speed_rad_s", "peak angular velocity [rad/s]"),
    ("peak_torque_Nm", "peak torque [N m]"),
    ("peak_positive_power_W", "peak power (positive) [W]"),
    ("peak_negative_power_W", "peak power (negative) [W]"),
    ("mean_power_W", "consumption power [W]"),
    ("mean_positive_power_W", "mean positive power [W]"),
    ("rms_torque_Nm", "RMS torque [N m]"),
)
CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",sans-serif;margin:2em auto;
max-width:1100px;padding:0 1em;color:#222;line-height:1.4}
h1{font-size:1.6em;margin-bottom:.2em}h2{font-size:1.25em;border-bottom:1px solid #ddd;padding-bottom:.2em;
margin-top:1.6em}
table{border-collapse:collapse;margin:.5em 0;font-size:.92em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}th{background:#f3f3f3}
td:first-child,th:first-child{text-align:left}
td.paper,th.paper{color:#666;background:#fafafa}
.ok{color:#1b7837;font-weight:600}.bad{color:#b2182b;font-weight:600}
.figs{display:flex;flex-wrap:wrap;gap:1em}.figs figure{margin:0;flex:1 1 480px}
figure img{max-width:100%;height:auto;border:1px solid #eee}figcaption{font-size:.88em;color:#555}
pre{background:#f7f7f7;padding:.8em;overflow:auto;font-size:.85em}
.side{display:flex;flex-wrap:wrap;gap:2em;align-items:flex-start}
"""

GAIT_WORDS = {"run": "running", "walk": "walking", "hop": "hopping", "skip": "skipping"}


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return f"{v:.4g}"
    return html.escape(str(v))


def _img(data: bytes, mime: str, alt: str, caption: str) -> str:
    b64 = base64.b64encode(data).decode("ascii")
    return (f'<figure><img src="data:{mime};base64,{b64}" alt="{html.escape(alt)}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def _toml(d: dict, prefix: str = "") -> list[str]:
    """Nested dict → TOML-like lines (for display only)."""
    lines = [f"[{prefix}]"] if prefix and any(not isinstance(v, dict) for v in d.values()) else []
    for k, v in d.items():
        if not isinstance(v, dict):
            if v is None:
                lines.append(f"# {k} = (unset: derived default)")
            elif isinstance(v, bool):
                lines.append(f"{k} = {'true' if v else 'false'}")
            elif isinstance(v, str):
                lines.append(f'{k} = "{v}"')
            else:
                lines.append(f"{k} = {v!r}")
    for k, v in d.items():
        if isinstance(v, dict):
            lines += [""] + _toml(v, f"{prefix}.{k}" if prefix else k)
    return lines


def actuator_table(sol: dict) -> str:
    """Our hip/knee figures beside the paper's Table III (HTML)."""
    types, paper = sol.get("actuator_types", {}), sol.get("paper_table_iii", {})
    head = "<tr><th>actuator requirements</th>"
    for k in types:
        head += f"<th>{html.escape(k)} (gaitopt)</th>"
        if k in paper:
            head += f'<th class="paper">{html.escape(k)} (paper)</th>'
    rows = [head + "</tr>"]
    for key, label in TABLE_ROWS:
        r = f"<tr><td>{html.escape(label)}</td>"
        for k, vals in types.items():
            r += f"<td>{_fmt(vals.get(key, '–'))}</td>"
            if k in paper:
                r += f'<td class="paper">{_fmt(paper[k].get(key, "–"))}</td>'
        rows.append(r + "</tr>")
    span = 1 + len(types) + sum(k in paper for k in types)
    tot = f"<tr><td>total consumption power of robot [W]</td><td>{_fmt(sol.get('total_mean_power_W', '–'))}</td>"
    if paper:
        tot += f'<td class="paper">{_fmt(paper.get("total_mean_power_W", "–"))}</td>'
    tot += "<td></td>" * max(0, span - (3 if paper else 2))
    rows.append(tot + "</tr>")
    return '<table id="actuators">' + "".join(rows) + "</table>"


def joint_table(sol: dict) -> str:
    per = sol.get("actuators", {})
    rows = ["<tr><th>per joint, one step</th>" + "".join(f"<th>{html.escape(j)}</th>" for j in per) + "</tr>"]
    for key, label in TABLE_ROWS:
        rows.append(f"<tr><td>{html.escape(label)}</td>" + "".join(f"<td>{_fmt(v.get(key, '–'))}</td>"
                                                                     for v in per.values()) + "</tr>")
    return '<table id="joints">' + "".join(rows) + "</table>"


def limits_table(sol: dict) -> str:
    """solution.json's ``binding_limits`` (results/limits.py) as a table; '' where the file has none."""
    rows = sol.get("binding_limits")
    if not isinstance(rows, list):
        return ""
    unit = (sol.get("costs", {}).get(sol.get("cost", {}).get("name"), {}) or {}).get("unit", "")
    if not rows:
        return "<p>No limit binds.</p>"
    out = [f"<tr><th>limit</th><th>value</th><th>unit</th><th>sensitivity [{html.escape(unit)} per unit]</th>"
           "<th>what it costs</th></tr>"]
    for r in rows:
        out.append(f"<tr><td>{html.escape(str(r.get('limit', '?')))}</td><td>{_fmt(r.get('value', '–'))}</td>"
                   f"<td>{html.escape(str(r.get('unit', '')))}</td><td>{_fmt(r.get('sensitivity', '–'))}</td>"
                   f"<td style='text-align:left'>{html.escape(str(r.get('text', '')))}</td></tr>")
    return '<table id="limits">' + "".join(out) + "</table>"


def verification_table(sol: dict) -> str:
    """solution.json's ``checks`` (figure, label, unit, value, tolerance, ok: one table in results/checks.py)."""
    bad = set(sol.get("failed_checks", []))
    rows = ["<tr><th>check</th><th>value</th><th>unit</th><th>tolerance</th><th>within tolerance</th></tr>"]
    checks = sol.get("checks") or [{"figure": k, "label": k, "unit": "", "value": v, "tolerance": "", "ok": None}
                                    for k, v in sol.get("verification", {}).items()]
    for c in checks:
        ok = ('<span class="bad">FAILED</span>' if c["figure"] in bad else
              "–" if c.get("ok") is None else '<span class="ok">ok</span>')
        rows.append(f"<tr><td>{html.escape(c['label'])}</td><td>{_fmt(c['value'])}</td>"
                    f"<td>{html.escape(c['unit'])}</td><td>{html.escape(c.get('tolerance', ''))}</td>"
                    f"<td>{ok}</td></tr>")
    return '<table id="verification">' + "".join(rows) + "</table>"


def _starts(rows: list) -> str:
    """Each start of the solve (starts.py): where from, the cost it reached, its status and
    iterations, and which was kept."""
    out = []
    for r in rows:
        if not isinstance(r, dict):
            continue
        start = str(r.get("start", "?"))
        where = "the built-in guess" if start == "guess" else f"{start}'s optimum"
        out.append(f"{html.escape(where)}: {_fmt(r.get('cost', '–'))} ({_fmt(r.get('status', '?'))}, "
                   f"{_fmt(r.get('start_iterations', 0))} + {_fmt(r.get('iterations', '?'))} iterations)"
                   + ("<b> kept</b>" if r.get("kept") is True else ""))
    return "; ".join(out)


def summary(sol: dict) -> str:
    g = sol["config"]["gait"]
    status_cls = "ok" if sol.get("success") and sol.get("verified") else "bad"
    failed = ", ".join(sol.get("failed_checks", [])) or "none"
    costs = ", ".join(f"{html.escape(k)} {_fmt(v['value'] if isinstance(v, dict) else v)} "
                      f"{html.escape(v.get('unit', '') if isinstance(v, dict) else '')}"
                      for k, v in sol.get("costs", {}).items())
    cost = sol.get("cost", {})
    speed = g["step_length"] / g["step_period"]
    bound = ""
    for name in ("alpha_min", "alpha_max"):
        if name in g and abs(sol["alpha"] - g[name]) < 1e-6:
            bound = f" (at its bound gait.{name})"
    items = [
        ("status", f'<span class="{status_cls}">{html.escape(str(sol.get("status")))}</span> '
                   f'(converged: {_fmt(sol.get("success", False))}, verified: {_fmt(sol.get("verified", False))}, '
                   f"failed checks: {html.escape(failed)})"),
        ("solver", f"{html.escape(str(sol.get('solver', '?')))}, {_fmt(sol.get('iterations', '?'))} iterations, "
                   f"{_fmt(sol.get('solve_time_s', float('nan')))} s"),
        ("message", html.escape(str(sol.get("message", "")))),
        ("gait", f"step length S = {_fmt(g['step_length'])} m, step period T = {_fmt(g['step_period'])} s, "
                 f"speed {_fmt(speed)} m/s, support ratio α = {_fmt(sol['alpha'])}{bound}"),
        ("cost minimised", f"{html.escape(str(cost.get('name', '?')))} (objective {_fmt(cost.get('objective', '–'))})"),
        *([("starts", _starts(sol["starts"]))] if isinstance(sol.get("starts"), list) else []),
        ("every cost", costs),
        ("cost of transport", _fmt(sol.get("cost_of_transport", "–"))),
    ]
    return '<table id="summary">' + "".join(f"<tr><th>{k}</th><td style='text-align:left'>{v}</td></tr>"
                                             for k, v in items) + "</table>"


def render(run: Run, steps: int = 2, anim_steps: int = 4, fps: float = 25.0, gif: bytes | None = None,
           sections: Sequence[Callable[[Path], str]] = ()) -> str:
    """The report's HTML text (figures rendered in memory), with ``sections`` (functions of the
    run's directory that return HTML) after the verification."""
    from . import plots, snapshots
    from .animate import write_animation

    sol = run.solution
    model = run.model
    figs = []
    captions = {
        "joint_angles": "Joint angles (cf. the paper's Fig. 3)",
        "joint_velocities": "Joint angular velocities (cf. Fig. 4); the jumps at landing are the impact",
        "joint_torques": "Joint torques (cf. Fig. 5)",
        "joint_powers": "Joint powers τ·ω (cf. Fig. 6)",
        "ground_reaction_force": "Ground reaction force on the stance foot and the friction cone ±μF_z",
        "base_motion": "Hip height and torso pitch",
    }
    for name in plots.PLOTS:
        figs.append(_img(style.png_bytes(plots.build(run, name, steps)), "image/png", name, captions[name]))
    snap = style.png_bytes(snapshots.snapshots_figure(run, 1, 9, 0.2, model=model))
    if gif is None:
        import tempfile
        with tempfile.TemporaryDirectory() as tmp:
            gif = write_animation(run, tmp, anim_steps, fps, mp4=False)[0].read_bytes()
    title = f"gaitopt report: {html.escape(run.directory.name or str(run.directory))}"
    limits = limits_table(sol)
    parts = [
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{title}</title><style>{CSS}</style></head><body>",
        f"<h1>{title}</h1>",
        f"<p>Minimum-energy periodic {GAIT_WORDS.get(run.solution.get('gait'), 'running')} gait read from "
        f"<code>{html.escape(str(run.directory))}</code> "
        "(trajectory.csv, solution.json, robot.urdf).</p>",
        "<h2>Status</h2>", summary(sol),
        "<h2>Verification</h2>", verification_table(sol),
        "".join(section(run.directory) for section in sections),
        "<h2>Actuator requirements (the paper's Table III)</h2>",
        "<p>hip / knee: a joint with its mirror over a stride (two steps), as the paper reports them; "
        "grey columns are the paper's values.</p>",
        '<div class="side">', actuator_table(sol), joint_table(sol), "</div>",
        *(["<h2>Limits that bind</h2>",
           "<p>The objective's change per unit of each limit that binds, from IPOPT's multipliers "
           "(the objective holds the τ² regularisation).</p>", limits] if limits else []),
        "<h2>Animation</h2>",
        _img(gif, "image/gif", "animation", f"{anim_steps} steps of running, real time"),
        "<h2>Snapshots (cf. Fig. 7)</h2>", _img(snap, "image/png", "snapshots",
                                              "Stick figures over one step, spread 0.2 m apart per snapshot"),
        f"<h2>Trajectories over {steps} steps</h2>", '<div class="figs">', *figs, "</div>",
        "<h2>Configuration</h2>", f"<pre>{html.escape(chr(10).join(_toml(sol['config'])))}</pre>",
        "</body></html>",
    ]
    return "\n".join(parts)


def write_report(out_dir: str | Path, dest: str | Path | None = None, steps: int = 2, anim_steps: int = 4,
                 fps: float = 25.0, run: Run | None = None, sections: Sequence[Callable[[Path], str]] = ()) -> Path:
    """Read the solve in ``out_dir`` (unless ``run`` is it, already read) and write ``dest``
    (default out_dir/report.html) atomically, with the caller's ``sections`` (:func:`render`);
    returns its path."""
    run = run or load_run(out_dir)
    path = Path(dest) if dest else Path(out_dir) / "report.html"
    check_writable_dir(path.parent)
    text = render(run, steps, anim_steps, fps, sections=sections)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text(path, text)
