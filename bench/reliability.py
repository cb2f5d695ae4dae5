"""Hostile and careless use of the real CLI, tabulated: every case runs ``gaitopt`` in a
subprocess, as a user would.

    .venv/bin/python bench/run.py --only reliability [--quick]

Each case is judged on: the exit code expected for it; one line on stderr for an error (no
traceback, no "internal error"); and, where a verified result already sat in the output
directory, that it is byte-for-byte unchanged afterwards.  Solves use a small mesh (20 + 5
intervals) so that the whole table takes a few minutes.
"""
from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import log, table

GAITOPT = [sys.executable, "-m", "gaitopt.cli"]
SMALL = ["--set", "solver.intervals_stance=20", "--set", "solver.intervals_flight=5"]
# a solve that outlasts the signals sent at 5-6 s (the default problem now finishes in about 2 s)
LONG = ["--set", "solver.intervals_stance=240", "--set", "solver.intervals_flight=48"]
ROOT = os.geteuid() == 0


def snapshot(d: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())} if d.is_dir() else {}


class Case:
    def __init__(self, group, name, args, code, *, stdin=None, signal_after=None, keep=None, setup=None,
                 cache=False, signal_at=None, watch=None, env=None):
        self.group, self.name, self.args, self.code = group, name, args, code
        self.stdin, self.signal_after, self.keep, self.setup = stdin, signal_after, keep, setup
        self.cache = cache          # run with the work folder's own cache (WORK/cache), which setup damages
        self.signal_at = signal_at  # (signal, stage): sent when "gaitopt: stage STAGE" is logged (GAITOPT_LOG_STAGES)
        self.watch = watch          # watch(process) while it runs: a list of what went wrong
        self.env = env or {}        # more environment (values may hold {W})


def run_case(c: Case, work: Path) -> tuple[bool, str]:
    if c.setup:
        c.setup(work)
    args = [a.replace("{W}", str(work)) for a in c.args]
    before = snapshot(work / c.keep) if c.keep else None
    t0 = time.monotonic()
    env = dict(os.environ, GAITOPT_CACHE=str(work / "cache")) if c.cache else dict(os.environ)
    env.update({k: v.replace("{W}", str(work)) for k, v in c.env.items()})
    if c.signal_at:
        env["GAITOPT_LOG_STAGES"] = "1"
    p = subprocess.Popen([*GAITOPT, *args], cwd=work, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, env=env)
    why, took = [], ""
    if c.signal_after:
        sig, after = c.signal_after
        time.sleep(after)
        p.send_signal(sig)
    if c.signal_at:
        sig, stage = c.signal_at
        p.stdin.close()
        lines, sent = [], None
        for line in iter(p.stderr.readline, b""):
            lines.append(line)
            if sent is None and line.decode(errors="replace").strip() == f"gaitopt: stage {stage}":
                p.send_signal(sig)
                sent = time.monotonic()
        p.wait(timeout=300)
        out, err = p.stdout.read(), b"".join(lines)
        if sent is None:
            why.append(f"stage {stage} never logged")
        else:
            took = f"ended {time.monotonic() - sent:.2f} s after the signal; "
    elif c.watch:
        why += c.watch(p)
        out, err = p.communicate(timeout=300)
    else:
        out, err = p.communicate(input=(c.stdin or b""), timeout=300)
    err = err.decode("utf-8", "replace")
    if c.signal_at:
        err = "\n".join(ln for ln in err.splitlines() if not ln.startswith("gaitopt: stage "))
    if p.returncode != c.code:
        why.append(f"exit {p.returncode}, expected {c.code}")
    if "Traceback" in err or "internal error" in err:
        why.append("traceback / internal error")
    if c.code == 2 and len([ln for ln in err.splitlines() if ln.startswith("gaitopt: error")]) != 1:
        why.append("not one error line")
    if c.keep and snapshot(work / c.keep) != before:
        why.append(f"{c.keep} changed")
    last = err.strip().splitlines()[-1][:90] if err.strip() else "no message"
    return not why, f"{time.monotonic() - t0:.1f} s; {took}" + ("; ".join(why) + f" ({last})" if why else last)


def good_result(name="good"):
    def setup(w: Path):
        if not (w / name).is_dir():
            subprocess.run([*GAITOPT, "solve", "-q", "--out", str(w / name), *SMALL], check=True, cwd=w)
    return setup


def cases() -> list[Case]:
    cs: list[Case] = []
    sets = {
        "robot.thigh.mass=-1": 2, "robot.thigh.mass=nan": 2, "robot.thigh.mass=inf": 2,
        "robot.thigh.mass=\"heavy\"": 2, "robot.thigh.mass=[1,2]": 2, "robot.thigh.mas=3": 2,
        "gait.step_period=0": 2, "gait.step_period=-0.5": 2, "gait.step_length=10": 2, "gait.alpha_max=1.0": 2,
        "gait.alpha_max=1.5": 2, "gait.alpha_min=0": 2, "cost.name=fastest": 2, "solver.name=newton": 2,
        "solver.intervals_stance=2": 2, "solver.linear_solver=ma57": 2, "constraints.mu=0": 2,
        "constraints.friction=1": 2, "constraints.swing_height=5": 2, "robot.knee.lower=-0.3": 2,
        "robot.hip.lower=3": 2, "preset=olympic": 2, "gaits.x=1": 2, "robot=3": 2,
        "solver.max_iter=0": 2, "solver.tol=-1": 2, "cost.regularization=-1": 2,
    }
    for s, code in sets.items():
        cs.append(Case("bad values and keys (--set)", s, ["solve", "--out", "o", *SMALL, "--set", s], code))
    absurd = ["solver.intervals_stance=1000000", "gait.step_period=1e6", "robot.torso.mass=1e30",
              "robot.shin.length=1e30", "robot.hip.torque_limit=1e30", "solver.max_iter=1000000000",
              "robot.thigh.mass=" + "9" * 100000, "solver.max_time=-1", "robot.knee.upper=1e9"]
    for s in absurd:
        cs.append(Case("absurd sizes (bounded)", s[:40], ["solve", "--out", "o", *SMALL, "--set", s], 2))
    for sets_ in (["robot.thigh.mass=8", "robot.thigh.mass.x=1"], ["robot=3", "robot.thigh.mass=8"],
                  ["robot..mass=1"], ["=1"], ["nonsense"]):
        args = ["solve", "--out", "o", *SMALL]
        for s in sets_:
            args += ["--set", s]
        cs.append(Case("conflicting --set", " ".join(sets_), args, 2))

    def write(name, data: bytes, mode=None):
        def setup(w):
            (w / name).write_bytes(data)
            if mode is not None:
                (w / name).chmod(mode)
        return setup
    files = [
        ("binary garbage", "g.toml", bytes(range(256)) * 8, 2, None),
        ("invalid UTF-8", "u.toml", b"\xff\xfe[gait]\n", 2, None),
        ("not TOML", "n.toml", b"[gait\nstep_length = ", 2, None),
        ("unknown table", "k.toml", b"[gaits]\nx = 1\n", 2, None),
        ("UTF-8 comment, valid", "ok.toml", "# μ, Größe\n[solver]\nmax_iter = 1\n".encode(), 1, None),
    ]
    for name, fname, content, code, mode in files:
        cs.append(Case("config files", name, ["solve", fname, "--out", "o", *SMALL], code,
                       setup=write(fname, content, mode)))
    cs.append(Case("config files", "missing file", ["solve", "nope.toml", "--out", "o"], 2))
    cs.append(Case("config files", "a directory", ["solve", ".", "--out", "o"], 2))
    cs.append(Case("config files", "a device", ["solve", "/dev/zero", "--out", "o"], 2))
    cs.append(Case("config files", "stdin (-), valid", ["solve", "-", "--out", "o", *SMALL], 1,
                   stdin=b"[solver]\nmax_iter = 1\n"))
    cs.append(Case("config files", "stdin (-), invalid", ["solve", "-", "--out", "o"], 2,
                   stdin=b"[gait]\nstep_period = -1\n"))
    if not ROOT:
        cs.append(Case("config files", "unreadable", ["solve", "secret.toml", "--out", "o"], 2,
                       setup=write("secret.toml", b"[gait]\n", 0)))

    def mkfile(w):
        (w / "afile").write_text("x")

    def foreign(w):
        (w / "mine").mkdir(exist_ok=True)
        (w / "mine" / "thesis.tex").write_text("precious")
    outs = [("--out is a file", "afile", mkfile, None), ("--out under a file", "afile/x", mkfile, None),
            ("--out /dev/null", os.devnull, None, None), ("--out empty", "", None, None),
            ("--out . (current dir)", ".", None, None),
            ("--out holds other files", "mine", foreign, "mine")]
    for name, out, setup, keep in outs:
        cs.append(Case("output directory (checked before solving)", name, ["solve", "--out", out, *SMALL], 2,
                       setup=setup, keep=keep))
    g = good_result()
    cs.append(Case("failed or stopped solve over a verified result", "max-iterations",
                   ["solve", "-q", "--out", "good", *SMALL, "--set", "solver.max_iter=2"], 1, setup=g, keep="good"))
    cs.append(Case("failed or stopped solve over a verified result", "time limit",
                   ["solve", "-q", "--out", "good", *SMALL, "--set", "solver.max_time=0.2"], 1, setup=g, keep="good"))
    cs.append(Case("failed or stopped solve over a verified result", "Ctrl-C (SIGINT) at 6 s",
                   ["solve", "-q", "--out", "good", *LONG], 130, setup=g, keep="good", signal_after=(signal.SIGINT, 6)))
    cs.append(Case("failed or stopped solve over a verified result", "SIGTERM at 6 s",
                   ["solve", "-q", "--out", "good", *LONG], 143, setup=g, keep="good",
                   signal_after=(signal.SIGTERM, 6)))
    cs.append(Case("failed or stopped solve over a verified result", "Ctrl-C at 1 s (while importing)",
                   ["solve", "-q", "--out", "good"], 130, setup=g, keep="good", signal_after=(signal.SIGINT, 1)))
    cs.append(Case("failed or stopped solve over a verified result", "kill -9 at 5 s",
                   ["solve", "-q", "--out", "good", *LONG], -9, setup=g, keep="good", signal_after=(signal.SIGKILL, 5)))

    def damaged(edit):
        def setup(w):
            g(w)
            d = w / "bad"
            if d.exists():
                shutil.rmtree(d)
            shutil.copytree(w / "good", d)
            (d / "manifest.json").unlink()
            edit(d)
        return setup

    def js(fn):
        import json

        def edit(d):
            p = d / "solution.json"
            p.write_text(json.dumps(fn(json.loads(p.read_text()))))
        return edit

    def text(name, fn):
        def edit(d):
            p = d / name
            p.write_text(fn(p.read_text()))
        return edit
    edits = {
        "solution.json is 5": js(lambda s: 5), "joints: 5": js(lambda s: s | {"joints": 5}),
        "no config.gait": js(lambda s: s | {"config": {"solver": {}}}),
        "alpha: \"abc\"": js(lambda s: s | {"alpha": "abc"}),
        "mirror: [1, 2]": js(lambda s: s | {"mirror": [1, 2]}),
        "step_period 0": js(lambda s: s | {"config": s["config"] | {"gait": s["config"]["gait"]
                                                                    | {"step_period": 0}}}),
        "iterations: <script>": js(lambda s: s | {"iterations": "<script>alert(1)</script>"}),
        "no schema_version": js(lambda s: {k: v for k, v in s.items() if k != "schema_version"}),
        "empty robot.urdf": text("robot.urdf", lambda t: ""),
        "garbage robot.urdf": text("robot.urdf", lambda t: "garbage"),
        "truncated CSV": text("trajectory.csv", lambda t: t[: len(t) // 2]),
        "empty CSV": text("trajectory.csv", lambda t: ""),
        "all-NaN CSV": text("trajectory.csv", lambda t: "\n".join([t.splitlines()[0]] + [",".join(
            "nan" if i > 2 else f for i, f in enumerate(ln.split(","))) for ln in t.splitlines()[1:]])),
    }
    for name, edit in edits.items():
        for view in ("plot", "report"):
            cs.append(Case("views on damaged files", f"{view}: {name}", [view, "bad"], 2, setup=damaged(edit)))
    cs.append(Case("views on damaged files", "plot: CSV cut short, manifest kept",
                   ["plot", "good.copy"], 2, setup=lambda w: (g(w), shutil.rmtree(w / "good.copy", True),
                                                              shutil.copytree(w / "good", w / "good.copy"),
                                                              (w / "good.copy" / "trajectory.csv").write_text("t\n"))))
    for name, args in {"--dpi 100000": ["plot", "good", "--dpi", "100000"],
                       "animate --steps 100000": ["animate", "good", "--steps", "100000"],
                       "animate 100 steps at 120 fps, speed 0.01": ["animate", "good", "--steps", "100", "--fps", "120",
                                                                    "--speed", "0.01"],
                       "plot --out a file": ["plot", "good", "--out", "afile"],
                       "snapshots --spread nan": ["snapshots", "good", "--spread", "nan"],
                       "plot of a missing DIR": ["plot", "nowhere"]}.items():
        cs.append(Case("view options", name, args, 2, setup=lambda w: (g(w), mkfile(w)), keep="good"))
    cs += damaged_cache_cases() + result_fault_cases(g) + hostile_urdf_cases()
    cs += stage_signal_cases(g) + name_cases() + compiler_cases()
    return cs


def _test_module(name: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, Path(__file__).resolve().parents[1] / "tests" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def stage_signal_cases(good) -> list[Case]:
    """A signal at each stage of a solve over a verified result (sent when the stage's start is
    logged): exit 128 + n, one line naming the stage, the verified result unchanged.  The model
    build is the biped with a 40-link locked arm (tests/test_signal_stages.py), built afresh."""
    group = "a signal at each stage (stopped there; the time from the signal to the exit)"
    arm = _test_module("test_signal_stages").arm_urdf()

    def setup(w: Path):
        good(w)
        (w / "arm.urdf").write_text(arm)
        shutil.rmtree(w / "armcache", ignore_errors=True)
    solve = ["solve", "-q", "--out", "good"]
    out = []
    for stage, sig, extra in [("model", signal.SIGTERM, ["--urdf", "arm.urdf"]),
                              ("model", signal.SIGINT, ["--urdf", "arm.urdf"]),
                              ("transcription", signal.SIGTERM, []), ("nlp setup", signal.SIGINT, []),
                              ("solver", signal.SIGTERM, LONG), ("verification", signal.SIGINT, []),
                              ("writing", signal.SIGTERM, [])]:
        env = {"GAITOPT_CACHE": "{W}/armcache"} if extra[:1] == ["--urdf"] else {}
        out.append(Case(group, f"{signal.Signals(sig).name} at the {stage}", [*solve, *extra], 128 + sig,
                        setup=setup, keep="good", signal_at=(sig, stage), env=env))
    return out


def name_cases() -> list[Case]:
    """Names a config gives with what no writer should have to escape: refused at input; names
    with the characters a name may hold (dots, dashes, slashes): solved, reported, drawn."""
    group = "names (refused at input, or written everywhere)"
    out = []
    hostile = {"newline": "a\nb", "control character": "a\x07b", "quote": 'a"b', "angle brackets": "<b>x</b>",
               "MJCF include": '"/><include file="/etc/passwd"/><x a="', "101 characters": "d" * 101,
               "100 000 characters": "d" * 100_000, "space": "my drive"}
    import json

    for k, (label, name) in enumerate(hostile.items()):
        def setup(w: Path, name=name, k=k):
            quoted = json.dumps(name)
            (w / f"name{k}.toml").write_text(f"[robot.hip]\ndrive = {quoted}\n[robot.drives.{quoted}]\n")
        out.append(Case(group, f"drive name: {label}", ["solve", f"name{k}.toml", "--out", "o", *SMALL], 2,
                        setup=setup))
    names = _test_module("test_names_written")

    def renamed(w: Path):
        text = (Path(__file__).resolve().parents[1] / "examples" / "five_link.urdf").read_text()
        for old, new in names.RENAME.items():
            text = text.replace(f'"{old}"', f'"{new}"')
        (w / "robot_in.urdf").write_text(text)
        (w / "names.toml").write_text(names.config_text())
    out.append(Case(group, "names with . - / : solve --report, verified", ["solve", "names.toml", "-q", "--report",
                                                                         "--out", "named"], 0, setup=renamed))
    out.append(Case(group, "names with . - / : plot (a figure per joint)", ["plot", "named", "--formats", "png",
                                                                          "--dpi", "40"], 0))
    out.append(Case(group, "names with . - / : replay --export-mjcf", ["replay", "named", "--steps", "4",
                                                                     "--export-mjcf", "named.xml"], 0))
    return out


def compiler_cases() -> list[Case]:
    """gaitopt killed (SIGKILL) or stopped (SIGTERM) while gcc compiles a new robot's code: no
    compiler process is left (children.py)."""
    test = _test_module("test_compilers_die_with_gaitopt")
    group = "compilers (none outlives the gaitopt that started it)"

    def watch(sig):
        def during(p) -> list[str]:
            seen, end = set(), time.monotonic() + 240
            while time.monotonic() < end and p.poll() is None:
                seen |= test._descendants(p.pid)
                if "cc1" in test._names(seen):
                    break
                time.sleep(0.02)
            if "cc1" not in test._names(seen):
                return ["gcc's cc1 never seen"]
            p.send_signal(sig)
            p.wait(timeout=120)
            left = test._gone(seen)
            return [f"left running: {', '.join(sorted(test._names(left)))}"] if left else []
        return during
    return [Case(group, f"{signal.Signals(sig).name} while gcc compiles", ["solve", "-q", "--out", "cc"], code,
                 setup=lambda w: shutil.rmtree(w / "cccache", ignore_errors=True), watch=watch(sig),
                 env={"GAITOPT_CACHE": "{W}/cccache", "CC": "gcc"})
            for sig, code in ((signal.SIGKILL, -9), (signal.SIGTERM, 143))]


def hostile_urdf_cases() -> list[Case]:
    """The hostile URDF files of tests/test_urdf_wild.py (HOSTILE: the built-in robot's URDF
    damaged one way each), each given to `gaitopt solve --urdf`: one line, exit 2."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("test_urdf_wild", Path(__file__).resolve().parents[1] / "tests"
                                                  / "test_urdf_wild.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = []
    for k, (name, (text, extra, _)) in enumerate(mod.HOSTILE.items()):
        def setup(w: Path, text=text, k=k):
            (w / f"hostile{k}.urdf").write_text(text)
        out.append(Case("hostile URDF files", name, ["solve", "--urdf", f"hostile{k}.urdf", *extra, "--out", "o",
                                                     *SMALL], 2, setup=setup))
    return out


def _own_cache(w: Path) -> Path:
    """WORK/cache, filled by one small solve."""
    cache = w / "cache"
    if not (cache / "jit").is_dir():
        subprocess.run([*GAITOPT, "solve", "-q", "--out", str(w / "cached"), *SMALL], check=True, cwd=w,
                       env=dict(os.environ, GAITOPT_CACHE=str(cache)))
    return cache


def _damage(how: str, kinds=("jit",)):
    def setup(w: Path):
        cache = _own_cache(w)
        for kind in kinds:
            for p in sorted((cache / kind).glob("*")):
                if p.name.endswith(".sha256") or not p.is_file():
                    continue
                data = p.read_bytes()
                p.unlink()                       # a new file: the damage a later process finds
                if how == "truncated":
                    p.write_bytes(data[: len(data) // 2])
                elif how == "flipped":
                    i = len(data) // 2
                    p.write_bytes(data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1:])
                elif how == "swapped":           # a valid library, another entry's
                    others = [q for q in sorted((cache / kind).glob("*.so")) if q != p]
                    p.write_bytes(others[0].read_bytes() if others else data[::-1])
    return setup


def _leftovers(w: Path):
    cache = _own_cache(w)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    left = cache / "jit" / f"gaitopt-work-{dead.pid}-x"
    left.mkdir(exist_ok=True)
    (left / "piece_0.c").write_text("int x;")


def damaged_cache_cases() -> list[Case]:
    solve = ["solve", "-q", "--out", "o", *SMALL]
    group = "damaged cache (healed: one warning line, the same result)"
    return [Case(group, "compiled libraries truncated", solve, 0, setup=_damage("truncated"), cache=True),
            Case(group, "compiled libraries with a byte flipped", solve, 0, setup=_damage("flipped"), cache=True),
            Case(group, "another library in each one's place", solve, 0, setup=_damage("swapped"), cache=True),
            Case(group, "derivatives and models with a byte flipped", solve, 0,
                 setup=_damage("flipped", ("pieces", "models")), cache=True),
            Case(group, "a killed build's temporary folder", solve, 0, setup=_leftovers, cache=True)]


def result_fault_cases(good) -> list[Case]:
    import json

    def copy(w: Path, name: str) -> Path:
        good(w)
        shutil.rmtree(w / name, True)
        shutil.copytree(w / "good", w / name)
        return w / name

    def nan(w: Path):
        from gaitopt.results.outdir import manifest
        d = copy(w, "nan")
        lines = (d / "trajectory.csv").read_text().splitlines()
        row = lines[3].split(",")
        row[lines[0].split(",").index("q_left_knee")] = "nan"
        lines[3] = ",".join(row)
        (d / "trajectory.csv").write_text("\n".join(lines) + "\n")
        names = list(json.loads((d / "manifest.json").read_text())["files"])
        (d / "manifest.json").write_text(json.dumps(manifest(d, names)))   # past the manifest check

    def folder(w: Path):
        (copy(w, "folder") / "report.html").mkdir()

    def unconverged(w: Path):
        if not (w / "unconverged").is_dir():
            subprocess.run([*GAITOPT, "solve", "-q", "--keep-failed", "--out", str(w / "unconverged"), *SMALL,
                            "--set", "solver.max_iter=3"], cwd=w)
    group = "faults in a result's files"
    return [Case(group, "replay of a NaN in trajectory.csv (manifest matching)", ["replay", "nan", "--steps", "2"], 2,
                 setup=nan),
            Case(group, "report.html is a folder", ["report", "folder"], 1, setup=folder),
            Case(group, "plot of a result that did not converge (a warning)", ["plot", "unconverged"], 0,
                 setup=unconverged)]


TITLE = "Reliability: hostile and careless use of the CLI"
ABOUT = """
Each case runs `gaitopt` in a subprocess, as a user would: bad values and keys, absurd sizes,
damaged and odd config files, unusable output directories, solves stopped by an iteration or time
limit or by a signal over a verified result, views of damaged result files, absurd view options,
a damaged cache, faults in a result's files, hostile URDF files (negative, NaN and huge masses
and inertias, bad origins and axes, hostile names, too many links, duplicate feet, absurd locks),
a signal at each stage of a solve (sent when `GAITOPT_LOG_STAGES=1` logs the stage's start; the
note gives the time from the signal to the exit), hostile names in a config and names with dots,
dashes and slashes written everywhere, and gaitopt killed while gcc compiles (no compiler left).
A case is as expected when the exit code is the one expected for it, an error is one line on
stderr (no traceback, no "internal error"), and a verified result in the output directory is
byte-for-byte unchanged afterwards. These are verdicts, not times: one run, whatever `--repeats`.
""".strip()
QUICK = "the first two cases of each group"
TIMED = False                   # one run: `--repeats` does not apply


def run(repeats: int = 1, quick: bool = False, verbose: bool = False) -> str:
    groups: dict[str, list] = {}
    chosen = cases()
    if quick:                                   # the first two of each group
        chosen = [c for k, c in enumerate(chosen) if [d.group for d in chosen[:k]].count(c.group) < 2]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for c in chosen:
            ok, note = run_case(c, work)
            groups.setdefault(c.group, []).append((c.name, ok, note))
            if verbose or not ok:
                log(f"{'ok  ' if ok else 'FAIL'} {c.group}: {c.name}: {note}")
    rows = []
    for g, rs in groups.items():
        bad = [n for n, ok, _ in rs if not ok]
        rows.append([g, len(rs), len(rs) - len(bad), ", ".join(f"`{n}`" for n in bad) or "–"])
    total = sum(len(r) for r in groups.values())
    good = sum(ok for r in groups.values() for _, ok, _ in r)
    rows.append(["**all**", f"**{total}**", f"**{good}**", ""])
    who = "root (the unreadable-file case left out: root reads it)" if ROOT else "a user other than root"
    lines = [f"Run as {who}.", ""] + table(["group", "cases", "as expected", "not as expected"], rows)
    stops = [(n, re.search(r"ended ([0-9.]+) s after the signal", note), note) for rs in groups.values()
             for n, _, note in rs]
    stops = [(n, m.group(1), note.split("after the signal; ", 1)[1]) for n, m, note in stops if m]
    if stops:
        lines += ["", "The time from the signal to the exit, and the stage the last line names (a short stage may "
                  "end before the signal lands):", ""]
        lines += table(["case", "seconds", "the last line"], [[n, t, f"`{last[:110]}`"] for n, t, last in stops])
    return "\n".join(lines)
