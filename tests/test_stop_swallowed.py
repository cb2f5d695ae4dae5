"""A signal's stop exception that a C extension swallows (casadi's SWIG layer does, when the
signal lands in its argument conversion) still stops the solve: raised again as the next stage
begins, or as the Stopper's block ends, with what became of it as its cause."""
from __future__ import annotations

import os
import signal

import pytest

from gaitopt import stop, timing


def _swallowing_call():
    """What SWIG's overload dispatch does with an exception raised while it converts arguments."""
    try:
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(1000):          # the handler runs at the next bytecode
            pass
    except BaseException:               # noqa: BLE001 - the swallowing under test
        raise NotImplementedError("Wrong number or type of arguments for function 'Function_call'") from None


@pytest.mark.parametrize("goes_on", [False, True], ids=["reported-as-another-error", "swallowed-whole"])
def test_a_swallowed_stop_still_stops_the_solve_with_its_stage(goes_on):
    with pytest.raises(stop.Interrupted) as got:
        with stop.Stopper():
            with timing.stage("transcription"):
                try:
                    _swallowing_call()
                except NotImplementedError:
                    if not goes_on:
                        raise
            # swallowed whole: the block goes on to its end
    assert got.value.stage == "transcription"
    if not goes_on:
        assert isinstance(got.value.__cause__, NotImplementedError)
    stop.acknowledge()


def test_a_stop_that_propagates_is_raised_once():
    with pytest.raises(stop.Terminated) as got:
        with stop.Stopper():
            with timing.stage("model"):
                os.kill(os.getpid(), signal.SIGTERM)
                for _ in range(1000):
                    pass
    assert got.value.stage == "model" and got.value.__cause__ is None
    stop.acknowledge()


def test_a_swallowed_stop_is_raised_before_the_next_stage_begins():
    began = []
    with pytest.raises(stop.Interrupted) as got:
        with stop.Stopper():
            with timing.stage("nlp setup"):
                try:
                    _swallowing_call()
                except NotImplementedError:
                    pass                          # swallowed whole: the solve goes on
            with timing.stage("solver"):
                began.append("solver")
    assert began == [] and got.value.stage == "nlp setup"
    stop.acknowledge()
