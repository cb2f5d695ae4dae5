"""gaitopt's benchmarks: each writes its section (tables of medians, the machine, the command)
into docs/benchmarks.md, replacing that section's previous contents.

    .venv/bin/python bench/run.py [--only NAME[,NAME]] [--repeats N] [--quick] [--out FILE]
    make bench                                  # all of them, the defaults

Each section of the page lies between ``<!-- bench:NAME -->`` and ``<!-- /bench:NAME -->``; a
run replaces the sections of the benchmarks it ran and keeps the rest of the page (the other
sections, the introduction) as it is.  Each benchmark runs in a process of its own (no cache,
compiled library or patched solver of one carries over to the next), and the page is written
after each one, so a run stopped halfway keeps what it finished.  ``--out -`` prints the sections
instead of writing the page.  ``--list`` names the benchmarks.
"""
from __future__ import annotations

import argparse
import datetime
import importlib
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import ROOT, log, machine, software  # noqa: E402

# name → (module bench/MODULE.py, what it measures), in the page's order
BENCHMARKS = {
    "speed": ("speed", "wall time of `gaitopt.solve` on five problems, a warm-started second speed, "
                       "the CLI from a cold process"),
    "mesh": ("mesh_convergence", "the default gait's cost and actuator figures on four meshes and the adaptive one"),
    "holdout": ("holdout", "the defaults on twenty gaits no option was chosen on: verdict, iterations, time"),
    "replay": ("replay", "the optimal gaits in MuJoCo: Floquet multipliers, what the simulation did, its speed"),
    "reliability": ("reliability", "hostile and careless use of the CLI: exit codes, one-line errors, results kept"),
    "sweep": ("sweep", "20-point speed sweeps with 1 and 2 workers, with and without continuation, against "
                       "one solve (wall and CPU time)"),
    "walkrun": ("walk_run", "walk/run cost of transport at the optimal stride from 0.3 to 3 m/s, their crossover "
                            "and its Froude number"),
    "three_d": ("three_d", "the solve from the planar five-link biped to Bolt in 3-D and a humanoid's legs: "
                           "size, iterations, time per iteration, total time"),
    "adjoint": ("adjoint_vs_collocation", "the paper's adjoint/CG method against the collocation on the paper's case"),
}
PAGE = ROOT / "docs" / "benchmarks.md"
DEFAULT_REPEATS = 3

INTRO = """# Benchmarks

What gaitopt's speed, accuracy and robustness look like on one machine, measured by the scripts in
`bench/` and written here by them. `make bench` (`.venv/bin/python bench/run.py`) runs them all;
each section below is one benchmark's, replaced whole when it runs again:

```sh
.venv/bin/python bench/run.py                      # every benchmark (make bench)
.venv/bin/python bench/run.py --only speed,mesh    # these sections only; the others stay as they are
.venv/bin/python bench/run.py --repeats 5          # timed runs per median (default 3)
.venv/bin/python bench/run.py --quick              # fewer cases, for a check of the scripts
.venv/bin/python bench/run.py --list               # the benchmarks' names
```

Times are medians of several runs in one process, after one untimed run (which builds the
problem's NLP and compiles its derivatives), unless a section says otherwise; iterations, costs
and verdicts do not depend on the machine's load, times do. Each section names the machine and
software it ran on, the date and the command that reproduces it: compare times only between
sections run on the same machine. A `--quick` run says so in its section. The reliability table is
of verdicts, not times: it runs once.

| benchmark | what it measures | script |
|---|---|---|
{table}

Studies that are not part of `make bench` (they print their tables; each script's docstring says
how to run it): `bench/mesh_convergence.py --cases default,2ms,slow --rate 3000` (the mesh study
of three gaits under a torque-rate limit), `bench/strategies.py` (IPOPT's inertia correction
against the carried Hessian shift, the KKT system whole or split over two cores, on 46 problems),
`bench/starts.py` (where a solve from scratch starts, `solver.starts`) and `bench/warm_start.py`
(22 warm starts of `gaitopt.Solver`, with IPOPT options to compare).
"""


def intro() -> str:
    """The page's introduction, for a page that does not exist yet (an existing page keeps its own)."""
    rows = "\n".join(f"| `{name}` | {what} | `bench/{module}.py` |" for name, (module, what) in BENCHMARKS.items())
    return INTRO.replace("{table}", rows)


def begin(name: str) -> str:
    return f"<!-- bench:{name} -->"


def end(name: str) -> str:
    return f"<!-- /bench:{name} -->"


def replace_section(page: str, name: str, section: str) -> str:
    """``page`` with the section ``name`` (markers included) replaced by ``section``; a section
    not on the page yet goes before the next benchmark's in BENCHMARKS' order, else at the end."""
    pattern = re.compile(re.escape(begin(name)) + r".*?" + re.escape(end(name)), re.S)
    if pattern.search(page):
        return pattern.sub(lambda _: section, page, count=1)
    order = list(BENCHMARKS)
    for later in order[order.index(name) + 1:]:
        at = page.find(begin(later))
        if at >= 0:
            return page[:at] + section + "\n\n" + page[at:]
    return page.rstrip("\n") + "\n\n" + section + "\n"


def write_atomically(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def timed(name: str) -> bool:
    """Whether the benchmark ``name`` takes medians of ``--repeats`` runs (the reliability table
    is of verdicts: one run)."""
    return getattr(importlib.import_module(BENCHMARKS[name][0]), "TIMED", True)


def command(name: str, repeats: int, quick: bool) -> str:
    """The command that reproduces the section ``name``."""
    exe = Path(sys.executable)
    exe = exe.relative_to(ROOT) if exe.is_relative_to(ROOT) else exe
    return f"{exe} bench/run.py --only {name}{f' --repeats {repeats}' if timed(name) else ''}" \
           f"{' --quick' if quick else ''}"


def section(name: str, body: str, repeats: int, quick: bool, where: dict) -> str:
    mod = importlib.import_module(BENCHMARKS[name][0])
    when = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    quick_note = f"quick run (`--quick`: {mod.QUICK}); " if quick else ""
    return "\n".join([
        begin(name), f"## {mod.TITLE}", "", mod.ABOUT.strip(), "",
        f"- **Run:** {when}; {quick_note}"
        + (f"{repeats} timed run{'s' if repeats != 1 else ''} per median." if timed(name) else "one run."),
        f"- **Machine:** {where['machine']}.",
        f"- **Software:** {where['software']}.",
        f"- **Reproduce:** `{command(name, repeats, quick)}`", "",
        body.strip(), end(name)])


def work(name: str, repeats: int, quick: bool, result: Path) -> int:
    """The worker: run one benchmark, write its Markdown body to ``result``."""
    mod = importlib.import_module(BENCHMARKS[name][0])
    body = mod.run(repeats=repeats, quick=quick)
    result.write_text(body)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", default=None, metavar="NAME[,NAME]",
                    help=f"run these benchmarks only ({', '.join(BENCHMARKS)}); the page's other sections are kept")
    ap.add_argument("--repeats", type=int, default=DEFAULT_REPEATS, metavar="N",
                    help=f"timed runs per median (default {DEFAULT_REPEATS})")
    ap.add_argument("--quick", action="store_true", help="fewer cases (each section says which): a check")
    ap.add_argument("--out", default=str(PAGE), help="the page to update (default docs/benchmarks.md; - prints)")
    ap.add_argument("--list", action="store_true", help="name the benchmarks and stop")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--result", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        return work(a.worker, a.repeats, a.quick, Path(a.result))
    if a.list:
        for name, (module, what) in BENCHMARKS.items():
            print(f"{name:12s} bench/{module}.py: {what}")
        return 0
    if a.repeats < 1:
        ap.error("--repeats: at least 1")
    names = list(BENCHMARKS) if a.only is None else [n.strip() for n in a.only.split(",") if n.strip()]
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown or not names:
        ap.error(f"--only: unknown benchmark {', '.join(unknown) or '(none given)'}; choose from "
                 f"{', '.join(BENCHMARKS)}")
    where = {"machine": machine(), "software": software()}
    out = None if a.out == "-" else Path(a.out)
    failed = []
    for name in names:
        log(f"== {name} (bench/{BENCHMARKS[name][0]}.py{f', {a.repeats} repeats' if timed(name) else ''}"
            f"{', quick' if a.quick else ''})")
        with tempfile.TemporaryDirectory(prefix="gaitopt-bench-") as tmp:
            result = Path(tmp) / "section.md"
            cmd = [sys.executable, __file__, "--worker", name, "--repeats", str(a.repeats),
                   "--result", str(result)] + (["--quick"] if a.quick else [])
            rc = subprocess.run(cmd, cwd=ROOT, stdout=sys.stderr).returncode
            if rc != 0 or not result.is_file():
                log(f"== {name} failed (exit {rc}); its section is left as it was")
                failed.append(name)
                continue
            text = section(name, result.read_text(), a.repeats, a.quick, where)
        if out is None:
            print(text + "\n")
            continue
        page = out.read_text() if out.is_file() else intro()
        write_atomically(out, replace_section(page, name, text))
        log(f"== {name}: section written to {out}")
    if failed:
        log(f"failed: {', '.join(failed)}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
