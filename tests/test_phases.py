"""Phases as data: ``[gait.phases.NAME]`` tables, the built-in gaits as entries of that form, and
the sequences that cannot be a gait (one line naming the key, exit 2)."""
from __future__ import annotations

import dataclasses

import pytest

from gaitopt import config
from gaitopt.cli import main
from gaitopt.config import Gait
from gaitopt.errors import ConfigError
from gaitopt.problem.schedule import builtin_phases, schedule_of

FEET = ("left_foot", "right_foot")


def _shape(s):
    return [(p.name, p.contacts, p.intervals, tuple(map(float, p.share))) for p in s.phases], \
        s.alpha_fixed, s.alpha_bounds, s.landing


@pytest.mark.parametrize("kind,double", [("run", False), ("walk", False), ("walk", True)])
def test_builtin_gaits_are_phase_tables(kind, double):
    """run, walk and the double-support walk written as [gait.phases] give the built-in schedule."""
    g = Gait(kind=kind, double_support=double, alpha_min=0.3, alpha_max=0.8)
    table = builtin_phases(kind, FEET, g)
    own = schedule_of(dataclasses.replace(g, double_support=False, phases=table), FEET, (40, 8))
    assert _shape(own) == _shape(schedule_of(g, FEET, (40, 8)))


def test_phase_table_from_toml(tmp_path):
    path = tmp_path / "g.toml"
    path.write_text('[gait]\nkind = "walk"\n\n[gait.phases.heel]\ncontacts = ["left_foot", "right_foot"]\n'
                    'duration = 0.08\nintervals = 6\n\n[gait.phases.single]\ncontacts = ["left_foot"]\n')
    cfg = config.load(path)
    assert list(cfg.gait.phases) == ["heel", "single"]
    s = schedule_of(cfg.gait, FEET, (30, 10))
    assert [p.intervals for p in s.phases] == [6, 30] and s.alpha_fixed == 1.0 and s.alpha_bounds is None
    assert [p.fraction(1.0) for p in s.phases] == pytest.approx([0.08, 0.92])


BAD = {
    "durations that cannot sum to T": (
        {"stance": {"contacts": ["left_foot"], "duration": 0.5}, "flight": {"contacts": [], "duration": 0.3}},
        "gait.phases.flight.duration", "sum to 0.8"),
    "bounds that cannot reach T": (
        {"stance": {"contacts": ["left_foot"], "duration_min": 0.2, "duration_max": 0.6},
         "flight": {"contacts": [], "duration": 0.2}},
        "gait.phases.stance.duration_max", "cannot sum"),
    "two flights in a row": (
        {"stance": {"contacts": ["left_foot"]}, "up": {"contacts": [], "duration": 0.1},
         "down": {"contacts": [], "duration": 0.1}},
        "gait.phases.down.contacts", "two flights in a row"),
    "an unknown contact frame": (
        {"stance": {"contacts": ["left_toe"]}, "flight": {"contacts": [], "duration": 0.3}},
        "gait.phases.stance.contacts", "unknown contact frame 'left_toe'"),
    "the landing foot down within the step": (
        {"stance": {"contacts": ["left_foot"], "duration": 0.4}, "flight": {"contacts": [], "duration": 0.2},
         "again": {"contacts": ["right_foot"]}, "last": {"contacts": [], "duration": 0.1}},
        "gait.phases.again.contacts", "the step's landing foot", "skip"),
    "a touchdown and a lift-off at once": (
        {"a": {"contacts": ["left_foot"], "duration": 0.3}, "b": {"contacts": ["right_foot"], "duration": 0.3},
         "c": {"contacts": []}}, "gait.phases.b.contacts", "at the same instant", "hop"),
    "a touchdown within the step labelled a run": (
        {"stance": {"contacts": ["left_foot"], "duration": 0.4}, "flight": {"contacts": [], "duration": 0.1},
         "again": {"contacts": ["left_foot"]}, "last": {"contacts": [], "duration": 0.1}},
        "gait.kind", 'set gait.kind = "skip"'),
    "the landing foot pinned at the end": (
        {"double": {"contacts": ["left_foot", "right_foot"]}}, "gait.phases.double.contacts", "must leave", "walk"),
    "two free durations": (
        {"a": {"contacts": ["left_foot"], "duration_min": 0.3}, "b": {"contacts": [], "duration_max": 0.5}},
        "gait.phases.b.duration", "one timing variable"),
    "a phase name casadi cannot take": (
        {"my__phase": {"contacts": ["left_foot"]}}, "gait.phases.my__phase", "letters, digits", "walk"),
    "a kind that does not label the phases": (
        {"stance": {"contacts": ["left_foot"]}}, "gait.kind", 'set gait.kind = "walk"'),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_phase_tables_fail_in_one_line(case, tmp_path, capsys):
    import tomli_w

    phases, key, words, kind = (BAD[case] + ("run",))[:4]
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps({"gait": {"kind": kind, "phases": phases}}))
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        schedule_of(config.load(path).gait, FEET, (30, 10))
    assert main(["solve", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0] and words in err[0], err
    assert not (tmp_path / "out").exists()


def test_compare_gaits_refuses_a_sequence_of_ones_own(tmp_path, capsys):
    path = tmp_path / "own.toml"
    path.write_text('[gait]\nkind = "walk"\n[gait.phases.stance]\ncontacts = ["left_foot"]\n')
    assert main(["compare-gaits", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "gait.phases" in err[0]


def test_phases_and_double_support_exclude_each_other():
    with pytest.raises(ConfigError, match="gait.double_support"):
        config.from_dict({"gait": {"kind": "walk", "double_support": True,
                                   "phases": {"stance": {"contacts": ["left_foot"]}}}})


def test_a_phase_needs_its_contacts():
    with pytest.raises(ConfigError, match=r"gait\.phases\.stance\.contacts"):
        config.from_dict({"gait": {"phases": {"stance": {"duration": 0.5}}}})


@pytest.mark.slow
def test_walk_with_a_fixed_double_support_solves(tmp_path):
    """A sequence of one's own: a walk whose double support lasts 6 % of T exactly."""
    import gaitopt

    cfg = config.from_dict({"gait": {"kind": "walk", "phases": {
        "double": {"contacts": ["left_foot", "right_foot"], "duration": 0.06},
        "single": {"contacts": ["left_foot"]}}}})
    sol = gaitopt.solve(cfg)
    assert sol.ok, (sol.status, sol.failed_checks)
    assert [p["name"] for p in sol.phases] == ["double", "single"]
    assert sol.phases[0]["duration_s"] == pytest.approx(0.06 * cfg.gait.step_period)
    assert sol.verification["kept_impulse_normal_Ns"] >= -1e-6
