"""Any robot, any gait: the built-in biped as a URDF file, walking (Kelly's
five-link walker), compare-gaits, Bolt."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

import gaitopt
from gaitopt import config

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.slow
def test_builtin_biped_as_urdf_file_gives_the_same_solution(default_solution, tmp_path):
    from gaitopt.cli import main

    assert main(["solve", str(EXAMPLES / "five_link_urdf.toml"), "--quiet", "--out", str(tmp_path)]) == 0
    d = json.loads((tmp_path / "solution.json").read_text())
    ref = default_solution
    assert d["alpha"] == pytest.approx(ref.alpha, abs=1e-7)
    for name, c in d["costs"].items():
        assert c["value"] == pytest.approx(ref.costs[name], rel=1e-6), name
    assert d["actuator_types"].keys() == ref.actuator_types.keys()
    for kind, row in d["actuator_types"].items():
        for key, val in row.items():
            assert val == pytest.approx(ref.actuator_types[kind][key], rel=1e-6, abs=1e-6), (kind, key)
    assert d["config"]["robot"]["urdf"].endswith("five_link.urdf")


@pytest.fixture(scope="module")
def kelly_walk():
    return gaitopt.solve(config.load(EXAMPLES / "kelly_walker.toml"))


def test_kelly_walker_walks_with_torque_squared(kelly_walk, tmp_path):
    sol = kelly_walk
    assert sol.ok, (sol.status, sol.failed_checks)
    # a count, not a time: 18 measured; 744 (2 min) while the swing foot's clearance row at the
    # first point repeated the previous support's zero height (multipliers ~2e8)
    assert sol.iterations < 100
    assert sol.cost_name == "torque-squared" and sol.alpha == 1.0 and sol.gait == "walk"
    assert [p["name"] for p in sol.phases] == ["stance"] and sol.phases[0]["duration_s"] == pytest.approx(0.7)
    assert sol.verification["min_release_speed_m_s"] >= -1e-6       # the old stance foot leaves the ground
    gaitopt.write_outputs(sol, tmp_path)
    from gaitopt.views.data import load_run, state_at
    run = load_run(tmp_path)
    q, k, phase = state_at(run, 0.9)   # in the second step: the other foot is pinned
    assert k == 1 and run.is_pinned(phase)


def test_walk_needs_no_flight_phase_in_files(kelly_walk, tmp_path):
    from gaitopt.results.io import read_trajectory
    gaitopt.write_outputs(kelly_walk, tmp_path)
    tr = read_trajectory(tmp_path / "trajectory.csv")
    assert set(tr["phase"]) == {"stance"} and set(tr["stance_foot"]) == {"left_foot"}


def test_compare_gaits_names_the_cheaper_gait_only_between_verified_results(capsys):
    from gaitopt.cli import main

    code = main(["compare-gaits", str(EXAMPLES / "kelly_walker.toml"), "--costs", "torque-squared",
                 "--set", "solver.intervals_stance=20", "--set", "solver.intervals_flight=6"])
    out = capsys.readouterr().out
    assert "only results that converged and verified are compared" in out
    line = next(ln for ln in out.splitlines() if ln.startswith("torque-squared"))
    starred = "*" in line.split("  cheaper")[0].split("no verdict")[0]
    cols = [c for c in line.split() if c != "*"]
    walk, run = float(cols[1]), float(cols[2])
    if code == 0:
        assert not starred and cols[3] == ("walk" if walk < run else "run")
    else:
        assert code == 1 and "no verdict:" in line and "walk" not in cols[3:4] and "run" not in cols[3:4]


def test_compare_gaits_offers_no_gait_option(capsys):
    from gaitopt.cli import main

    with pytest.raises(SystemExit) as info:
        main(["compare-gaits", "--gait", "walk"])
    assert info.value.code == 2 and "--gait" in capsys.readouterr().err


def test_summary_prints_robot_mirror_map_and_phases():
    import io

    from gaitopt.cli import print_summary

    cfg = config.load(EXAMPLES / "kelly_walker.toml")
    coarse = config.from_dict(config.to_dict(cfg) | {"solver": config.to_dict(cfg)["solver"]
                                                      | {"intervals_stance": 16, "intervals_flight": 4}})
    buf = io.StringIO()
    print_summary(gaitopt.solve(coarse), buf)     # the text, not the optimum: a coarse mesh will do
    out = buf.getvalue()
    assert "mirror map: left_hip <-> right_hip; left_knee <-> right_knee; left_foot <-> right_foot" in out
    assert "gait: walk, phases stance (left_foot, 0.7 s) -> touchdown of right_foot" in out
    assert "(fixed by the gait)" in out and "upward speed of the foot released at touchdown" in out


def test_config_documents_link_com_and_inertia(capsys):
    from gaitopt.cli import main

    assert main(["config"]) == 0
    out = capsys.readouterr().out
    assert "torso: com: metres from the hip joints (the torso's bottom end) up the torso" in out
    assert "here com = 0.3 m" in out


def test_implausible_inertia_warns(tmp_path, capsys, monkeypatch):
    import gaitopt.api
    from gaitopt.cli import main

    def refuse(cfg, progress=None):      # only the warning matters here: stop before solving
        raise gaitopt.errors.ConfigError("test", "stop")
    monkeypatch.setattr(gaitopt.api, "solve", refuse)
    assert main(["solve", str(EXAMPLES / "kelly_walker.toml"), "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "robot.shin: radius of gyration" in err and "robot.thigh" not in err
