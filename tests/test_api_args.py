"""The Python API checks its arguments before any work starts (apiargs.py): a wrong type is a
TypeError naming the argument, a wrong value a ConfigError naming the field, never a KeyError,
IndexError or a solve of something else."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import gaitopt
from gaitopt import config as C
from gaitopt.errors import ConfigError

COARSE = {"solver": {"intervals_stance": 10, "intervals_flight": 4, "jit": False}}


@pytest.fixture(scope="module")
def solver():
    return gaitopt.Solver(COARSE)


@pytest.mark.parametrize("mesh, error, field", [
    (5, TypeError, "mesh"),
    ({"stance": np.linspace(0, 1, 11)}, ConfigError, "mesh"),                         # no flight
    ({"stance": np.linspace(0, 1, 11), "flight": [0.0, 1.0]}, ConfigError, "mesh.flight"),  # 1 interval
    ({"stance": np.linspace(0, 1, 11), "flight": [0, 0.5, 0.4, 0.8, 1]}, ConfigError, "mesh.flight"),
    ({"stance": ["a"] * 6, "flight": np.linspace(0, 1, 5)}, ConfigError, "mesh.stance"),
    ({"stance": np.linspace(0, 2, 11), "flight": np.linspace(0, 1, 5)}, ConfigError, "mesh.stance"),
])
def test_a_bad_mesh_is_refused_before_the_nlp_is_built(mesh, error, field):
    with pytest.raises(error) as e:
        gaitopt.Solver(COARSE, mesh=mesh)
    assert (e.value.field if error is ConfigError else str(e.value).split(":")[0]) == field


@pytest.mark.parametrize("kw, error, field", [
    ({"step_length": True}, TypeError, "step_length"),          # a bool is not 1 m
    ({"step_length": "0.5"}, TypeError, "step_length"),
    ({"step_length": -0.5}, ConfigError, "step_length"),
    ({"step_period": math.nan}, ConfigError, "step_period"),
    ({"step_period": math.inf}, ConfigError, "step_period"),
    ({"guess": 5}, TypeError, "guess"),
    ({"guess": "warm"}, ConfigError, "guess"),
    ({"guess": {}}, ConfigError, "guess"),
    ({"guess": {"alpha": 0.8, "stance": {}}}, ConfigError, "guess"),            # a walk's phases
    ({"progress": 5}, TypeError, "progress"),
    ({"settings": "robot.torso.mass=3"}, TypeError, "settings"),
    ({"settings": {"preset": "paper"}}, ConfigError, "settings.preset"),
])
def test_solver_solve_refuses_bad_arguments_naming_them(solver, kw, error, field):
    with pytest.raises(error) as e:
        solver.solve(**kw)
    got = e.value.field if error is ConfigError else str(e.value).split(":")[0]
    assert got == field
    assert "\n" not in str(e.value)


def test_a_walks_raw_solution_cannot_start_a_run(solver):
    with pytest.raises(ConfigError, match="a walk cannot start a run"):
        solver.solve(guess={"alpha": 1.0, "impulse": np.zeros(2), "stance": {"q": np.zeros((7, 3))}})


def test_solve_refuses_a_progress_that_is_not_callable():
    with pytest.raises(TypeError, match="^progress: "):
        gaitopt.solve(COARSE, progress="yes")


def test_write_outputs_refuses_what_is_not_a_solution_or_a_path(tmp_path):
    with pytest.raises(TypeError, match="^sol: "):
        gaitopt.write_outputs({"status": "optimal"}, tmp_path / "x")
    with pytest.raises(TypeError, match="^out_dir: "):
        gaitopt.write_outputs(object.__new__(gaitopt.Solution), 5)


GARBAGE = st.one_of(st.integers(), st.floats(allow_nan=True), st.text(max_size=8), st.binary(max_size=8),
                    st.lists(st.integers(), max_size=3), st.booleans(), st.complex_numbers(),
                    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(which=st.sampled_from(["step_length", "step_period", "guess", "settings", "progress"]), value=GARBAGE)
def test_garbage_arguments_are_a_type_or_config_error(solver, which, value):
    if which in ("step_length", "step_period") and isinstance(value, (int, float)) and not isinstance(value, bool) \
            and math.isfinite(value) and value > 0:
        value = -abs(value) - 1.0                    # a valid length would solve: make it invalid
    if which == "guess" and value == "cold":
        value = "hot"
    if which == "settings" and isinstance(value, dict):
        value = {**value, "preset": "paper"}
    with pytest.raises((TypeError, ConfigError)) as e:
        solver.solve(**{which: value})
    assert str(e.value).split(":")[0].split(".")[0] == which


def test_a_valid_call_still_solves(solver):
    sol = solver.solve(step_length=0.5, step_period=0.5, settings={"robot": {"knee": {"torque_limit": 380.0}}})
    assert sol.status == "optimal", sol.message
    assert sol.config.gait.step_length == 0.5 and sol.config.robot.knee.torque_limit == 380.0
    assert isinstance(sol.config, C.Config)
    again = solver.solve(step_length=0.52, guess=sol)                       # a Solution of ours as the guess
    assert again.status == "optimal" and again.config.gait.step_length == 0.52
    raw = solver.solve(step_length=0.5, guess=dict(sol.raw))                # its raw arrays as a dict
    assert raw.status == "optimal"


def test_a_progress_callback_that_raises_ends_the_solve_with_its_own_error():
    """Not "interrupted" as if Ctrl-C: the caller's exception, from the iteration it raised at."""
    seen = []

    def progress(it, f, v):
        seen.append(it)
        if it == 3:
            raise ValueError("the caller's own bug")
    with pytest.raises(ValueError, match="the caller's own bug"):
        gaitopt.solve(COARSE, progress=progress)
    assert seen == [0, 1, 2, 3]
    assert gaitopt.solve(COARSE, progress=lambda *a: None).status == "optimal"     # the next solve is clean


def test_a_script_whose_last_solve_was_stopped_by_sigterm_exits_by_it(tmp_path):
    """The interrupted Solution is returned, and the script's exit status is still the signal's."""
    import signal
    import subprocess
    import sys
    import time

    script = ("import gaitopt, sys\n"
              "sol = gaitopt.solve({'solver': {'intervals_stance': 240, 'intervals_flight': 48}},\n"
              "                    progress=lambda *a: (print('iterating', flush=True) if a[0] == 1 else None))\n"
              "print('status', sol.status, flush=True)\n")
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "iterating"      # in IPOPT's iterations now
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=300)
    assert "status interrupted" in out, (out, err[-2000:])
    assert proc.returncode == -signal.SIGTERM, (proc.returncode, err[-2000:])
