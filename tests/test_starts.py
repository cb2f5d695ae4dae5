"""Where a solve from scratch starts (solver.starts, starts.py): the built-in guess or other
costs' optima, each solved, the lowest converged objective kept, every start recorded."""
import dataclasses
import json

import numpy as np
import pytest

import gaitopt
from gaitopt import config as C
from gaitopt.cli import main
from gaitopt.errors import ConfigError
from gaitopt.costs import COST_NAMES, REGISTRY
from gaitopt.starts import starts_of

SMALL = {"intervals_stance": 20, "intervals_flight": 5}


def _cfg(cost="electrical", **solver):
    base = C.Config()
    return dataclasses.replace(base, cost=dataclasses.replace(base.cost, name=cost),
                               solver=dataclasses.replace(base.solver, **{**SMALL, **solver}))


def test_every_cost_default_starts_end_at_the_guess():
    """Each default start names another cost whose own default starts lead, without a cycle,
    to the built-in guess: a solve from scratch always ends."""
    def walk(name, path, regeneration):
        for start in REGISTRY[name].starts(regeneration):
            if start != "guess":
                assert start in COST_NAMES and start not in path, (path, start)
                walk(start, path + (start,), regeneration)
    for name in COST_NAMES:
        for regeneration in (False, True):
            walk(name, (name,), regeneration)


@pytest.mark.parametrize("starts, field, words", [
    (["bogus"], "solver.starts[0]", "unknown start"),
    (["guess", "electrical"], "solver.starts[1]", "is the cost minimised"),
    (["guess", "guess"], "solver.starts", "twice"),
    ([], "solver.starts", "empty"),
])
def test_bad_starts_name_the_field(starts, field, words):
    with pytest.raises(ConfigError) as e:
        _cfg(starts=starts)
    assert e.value.field == field and words in str(e.value)


def test_starts_belong_to_collocation():
    with pytest.raises(ConfigError) as e:
        C.from_dict({"solver": {"name": "adjoint-cg", "starts": ["guess"]}})
    assert e.value.field == "solver.starts"


def test_starts_from_toml_text_and_defaults():
    cfg = C.from_dict({"cost": {"name": "positive-work"}, "solver": {"starts": "guess, torque-squared"}})
    assert starts_of(cfg) == ("guess", "torque-squared")
    assert starts_of(C.Config()) == ("torque-squared",)          # electrical, no regeneration
    assert starts_of(C.preset("paper")) == ("guess",)            # net work: smooth


@pytest.fixture(scope="module")
def two():
    """Two starts, the clearance at the points only: on this coarse mesh the kept start's swing foot
    breaks a control point between them, and its re-solve with those rows (api.py: _screened)
    would move its objective off the starts' comparison."""
    cfg = _cfg(starts=["guess", "torque-squared"])
    return gaitopt.solve(dataclasses.replace(cfg, constraints=dataclasses.replace(
        cfg.constraints, clearance_between_points=False)))


def test_every_start_is_solved_and_the_lowest_converged_kept(two):
    assert two.ok, (two.status, two.failed_checks)
    assert [r["start"] for r in two.starts] == ["guess", "torque-squared"]
    done = [r for r in two.starts if r["status"] == "optimal"]
    kept = min(done, key=lambda r: r["objective"])
    assert [r["kept"] for r in two.starts] == [r is kept for r in two.starts]
    assert two.objective == kept["objective"] and two.costs["electrical"] == pytest.approx(kept["cost"], rel=1e-12)
    # the counts are every solve made: the guess's, torque-squared's and the one from its optimum
    assert two.iterations == sum(r["iterations"] + r["start_iterations"] for r in two.starts)
    assert two.starts[1]["start_iterations"] > 0 and two.starts[0]["start_iterations"] == 0
    assert "of the 2 of 2 starts that converged" in two.message


def test_an_optimum_shared_by_two_starts_is_solved_once(monkeypatch):
    """positive work from torque-squared's and electrical's optima: electrical starts from
    torque-squared's too, which is solved once; the counts add up over the three problems."""
    import gaitopt.starts as S
    solved, real = [], S.solve_from_starts

    def spy(problem, *args, **kw):
        solved.append(problem.config.cost.name)
        return real(problem, *args, **kw)
    monkeypatch.setattr(S, "solve_from_starts", spy)
    seen = []
    sol = gaitopt.solve(_cfg("positive-work", starts=["torque-squared", "electrical"], max_iter=12),
                        progress=lambda it, f, v: seen.append(it))
    assert solved == ["torque-squared", "electrical"]      # the starts' problems (api calls the first)
    tsq, el = sol.starts
    assert tsq["start_iterations"] > 0 and el["start_iterations"] > 0
    assert sol.iterations == sum(r["iterations"] + r["start_iterations"] for r in sol.starts)
    assert seen == list(range(len(seen))) and len(seen) == sol.iterations + 4    # 4 solves' iteration 0


def test_no_start_converged_says_so_and_keeps_the_first():
    sol = gaitopt.solve(_cfg(starts=["guess", "torque-squared"], max_iter=3))
    assert sol.status == "max-iterations" and not sol.success
    assert [r["kept"] for r in sol.starts] == [True, False]
    assert sol.message.startswith("none of 2 starts converged; kept the first")


def test_a_time_limit_inside_a_start_ends_the_solve_with_what_it_has(tmp_path):
    """The wall-clock limit reached while torque-squared's optimum is solved: the problem's own
    solve is not begun beyond its start point, no other start is made, and the result says so."""
    sol = gaitopt.solve(_cfg(starts=["torque-squared", "guess"], max_time=0.3,
                             intervals_stance=60, intervals_flight=12))
    assert sol.status == "time-limit" and not sol.success
    assert [r["start"] for r in sol.starts] == ["torque-squared"]
    assert sol.starts[0]["iterations"] == 0
    assert "started from torque-squared's optimum (its solve: time-limit, " in sol.message


def test_solver_starts_from_scratch_and_warm_starts_alone():
    solver = gaitopt.Solver(_cfg(starts=["torque-squared"]))
    a = solver.solve()
    assert a.ok and [r["start"] for r in a.starts] == ["torque-squared"]
    assert a.message.startswith("started from torque-squared's optimum (its solve: optimal, ")
    assert a.iterations == a.starts[0]["start_iterations"] + a.starts[0]["iterations"]
    b = solver.solve(step_length=0.52)                          # warm: from a, no starts
    assert b.ok and b.starts == ()
    settings = {"robot": {"knee": {"torque_limit": 120.0}}}
    c = solver.solve(step_length=0.52, guess="cold", settings=settings)
    assert c.ok and c.starts[0]["start"] == "torque-squared"
    assert c.actuator_types["knee"]["peak_torque_Nm"] <= 120.0 * (1 + 1e-6)


def test_the_starts_are_printed_written_and_reported(two, tmp_path, capsys, monkeypatch):
    """The CLI's summary names each start and the kept one; solution.json lists them; the
    report shows them; a bad --starts is one line naming the field."""
    import gaitopt.api
    from gaitopt.cli import print_summary
    from gaitopt.views.report import summary

    print_summary(two)
    text = capsys.readouterr().out
    assert "starts: built-in guess: " in text and "from torque-squared's optimum: " in text
    assert text.count(", kept") == 1
    monkeypatch.setattr(gaitopt.api, "solve", lambda cfg, progress=None: two)
    out = tmp_path / "out"
    assert main(["solve", "--starts", "guess,torque-squared", "--out", str(out), "--quiet"]) == 0
    data = json.loads((out / "solution.json").read_text())
    assert [r["start"] for r in data["starts"]] == ["guess", "torque-squared"]
    assert sum(r["kept"] for r in data["starts"]) == 1
    assert "torque-squared&#x27;s optimum" in summary(data) and "<b> kept</b>" in summary(data)
    data["starts"] = ["junk", {"start": 3}]                   # a damaged file is shown, not fatal
    assert "3&#x27;s optimum" in summary(data)
    assert main(["solve", "--starts", "guess,nowhere", "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err
    assert "solver.starts[1]: unknown start 'nowhere'" in err and "Traceback" not in err


def test_a_stop_after_a_converged_start_keeps_it_but_says_stopped():
    """Stopped (a signal) in the second start: the first start's converged gait is kept, but the
    result is not called a success: not every start the user asked for was solved."""
    from gaitopt import api
    from gaitopt.problem.gait import GaitProblem
    from gaitopt.starts import solve_from_starts

    problem = GaitProblem(_cfg(starts=["guess", "torque-squared"]))
    tr, nlp, _ = api._built(problem)
    real, made = api._runner(nlp, tr, tr.parameter_values(problem), None), []

    def run(x0, first):
        made.append(real(x0, first))
        return made[-1] if len(made) == 1 else dataclasses.replace(made[-1], status="interrupted", success=False)

    def built(cost):
        other = problem.with_cost(cost)
        other_tr, other_nlp, _ = api._built(other)
        return other, other_tr, api._runner(other_nlp, other_tr, other_tr.parameter_values(other), None)
    res, records = solve_from_starts(problem, tr, run, built)
    assert made[0].success and res.status == "interrupted" and not res.success
    assert res.f == made[0].f and [r["kept"] for r in records] == [True, False]
    assert "stopped (interrupted) before its 2 starts were all solved" in res.note


def test_the_config_command_names_the_starts_an_unset_key_resolves_to(tmp_path, capsys):
    f = tmp_path / "pw.toml"
    f.write_text('[cost]\nname = "positive-work"\n')
    assert main(["config", str(f)]) == 0
    out = capsys.readouterr().out
    assert '# starts = ["guess", "torque-squared"]  (unset: derived from the other settings)' in out
    printed = tmp_path / "printed.toml"
    printed.write_text(out)
    assert C.load(printed).solver.starts is None                 # a comment: it stays unset


def test_a_start_is_solved_on_two_thirds_of_the_mesh():
    """starts.START_SHARE: ⌈2/3 N⌉ intervals per phase, never under the 4 a phase needs nor over N."""
    from gaitopt.problem.gait import GaitProblem
    from gaitopt.starts import start_problem

    pb = GaitProblem(C.from_dict({"solver": {"intervals_stance": 60, "intervals_flight": 5}}))
    other = start_problem(pb, "torque-squared")
    assert [ph.intervals for ph in other.phases] == [40, 4]
    assert (other.config.solver.intervals_stance, other.config.solver.intervals_flight) == (40, 4)
    assert other.config.cost.name == "torque-squared" and pb.config.cost.name == "electrical"
    assert [ph.intervals for ph in pb.phases] == [60, 5]
    # from a mesh of the problem's (a Solver's, refine.py's): its intervals
    mesh = {"stance": np.linspace(0, 1, 31), "flight": np.linspace(0, 1, 13)}
    assert [ph.intervals for ph in start_problem(pb, "torque-squared", mesh).phases] == [20, 8]
