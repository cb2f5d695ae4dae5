"""Stopping a solve on request: Ctrl-C (SIGINT), SIGTERM, or a wall-clock limit.

While a ``Stopper`` is active (a solve; the ``gaitopt`` command as a whole), the first SIGINT or
SIGTERM is acted on according to the stage in progress (``timing.stage``):

- in IPOPT's iterations (stage ``solver``; the adjoint method's loops too), which run in C++ where
  Python's KeyboardInterrupt cannot reach, the signal is recorded: the solver's iteration callback
  asks ``reason()`` at every iteration and the solve ends cleanly with status ``interrupted``
  (``time-limit`` when the deadline passed); the iterate it has is the result, and it says so;
- at every other stage (model build, transcription, NLP set-up, results, verification, writing,
  and between stages), nothing half-made can be returned: the handler raises the signal's
  exception at once, at Python's next instruction (between two links of the model build, two
  casadi calls of the transcription): :class:`Interrupted` for SIGINT (a ``KeyboardInterrupt``),
  :class:`Terminated` for SIGTERM (a ``SystemExit`` with code 143).  Its ``stage`` says where.

If a C extension swallows that exception (casadi's SWIG layer does when the signal lands in
its argument conversion: it reports a wrong argument type, or goes on with the next overload),
it is raised again as the next stage begins (no stage starts after the signal), or else when the
solve's block ends, with what became of it as its cause.

A second signal means "leave now": it raises the same exception wherever Python runs, and since
casadi swallows exceptions raised inside IPOPT's callback, ``NlpSolver.solve`` raises it again
once IPOPT has returned (``hard``).  ``last_signal()`` tells the CLI which signal it was (exit
code 128 + n).  A signal is acted on when control is back in Python: a single casadi or
Pinocchio call is not cut short (each takes well under a second on the models gaitopt accepts).

A stop request outlives the solve it stopped: that solve returns what it has (status
``interrupted``), and the *next* solve of the process raises the signal's exception before it
starts, so a script looping over solves ends at the signal instead of taking it as one solve's
business and carrying on.  A caller that has handled the interruption itself (the CLI: it writes
the files and exits) calls ``acknowledge()``.  A stop that no later solve honoured and nobody
acknowledged ends the process by the same signal when the interpreter exits (after the other
exit handlers): a script whose last solve was interrupted exits 130 or 143, not 0.
"""
from __future__ import annotations

import atexit
import os
import signal
import sys
import threading
import time

from . import timing

_active: "Stopper | None" = None
_last_signal: int | None = None
_pending: int | None = None      # a signal that stopped a solve, not yet acknowledged


# the stages whose loops poll ``reason()``: a first signal there is recorded, not raised
POLLED = frozenset({"solver"})


class Interrupted(KeyboardInterrupt):
    """SIGINT (Ctrl-C) stopped gaitopt at ``stage`` (a stage of ``timing``, or None between them)."""

    signal_number = signal.SIGINT

    def __init__(self, stage: str | None = None):
        super().__init__(f"interrupted by SIGINT{where(stage)}")
        self.stage = stage


class Terminated(SystemExit):
    """SIGTERM stopped gaitopt at ``stage``; as a SystemExit, an uncaught one exits with status 143."""

    signal_number = signal.SIGTERM

    def __init__(self, stage: str | None = None):
        super().__init__(128 + signal.SIGTERM)
        self.stage = stage


STOPS = (Interrupted, Terminated)


def where(stage: str | None) -> str:
    """The words " during the STAGE" (a readable name), or "" when no stage is known."""
    return f" during the {STAGE_NAMES.get(stage, stage)}" if stage else ""


STAGE_NAMES = {"model": "model build", "nlp setup": "NLP set-up", "results": "results (samples, costs)"}


def exception(sig: int, stage: str | None = None) -> BaseException:
    """The exception that signal ``sig`` raises (Terminated for SIGTERM, Interrupted otherwise)."""
    return Terminated(stage) if sig == signal.SIGTERM else Interrupted(stage)


class Stopper:
    """Context manager: handles SIGINT/SIGTERM (in the main thread) and a deadline."""

    def __init__(self, max_time: float | None = None, *, command: bool = False):
        """``command``: the Stopper of a whole command (the CLI's), around its solves: a solve
        begun inside it after an unacknowledged stop raises, as one begun outside any would."""
        self.command = command
        self.deadline = None if max_time is None else time.monotonic() + max_time
        self.signal_number: int | None = None
        self.hard = False                 # a second signal came: leave without writing anything
        self._raised: BaseException | None = None     # the stop exception the handler raised
        self._old: dict[int, object] = {}

    def reason(self) -> str | None:
        """``"interrupted"``, ``"time-limit"`` or None (keep going)."""
        if self.signal_number is not None:
            return "interrupted"
        if self.deadline is not None and time.monotonic() >= self.deadline:
            return "time-limit"
        return None

    def remaining(self) -> float | None:
        return None if self.deadline is None else max(0.0, self.deadline - time.monotonic())

    def _handle(self, signum, frame):
        global _last_signal, _pending
        if self.signal_number is None:
            self.signal_number = _last_signal = _pending = signum
            where = timing.current_stage()
            if where in POLLED:
                return                    # the solver's loop ends the solve at its next iteration
            _pending = None               # honoured now
            self._raised = exception(signum, where)
            raise self._raised
        self.hard = True
        self.leave()

    def leave(self) -> None:
        """Raise what the second signal asks for (KeyboardInterrupt, or SystemExit for SIGTERM)."""
        global _pending
        _pending = None           # honoured now
        self._restore()
        raise exception(self.signal_number or signal.SIGINT, timing.current_stage())

    def _restore(self) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old.clear()

    def __enter__(self) -> "Stopper":
        global _active, _last_signal, _pending
        if _pending is not None and (_active is None or _active.command):
            # an earlier solve was stopped by a signal that nobody acknowledged: honour it now
            sig, _pending = _pending, None
            raise exception(sig, "start of the next solve")
        _last_signal = None
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        self._outer, _active = _active, self
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        global _active
        self._restore()
        _active = self._outer
        lost = self._raised
        if lost is not None and exc is not lost and not isinstance(exc, STOPS):
            # the handler's exception was raised inside a C extension's call, which swallowed it
            # (SWIG's overload dispatch turns it into "Wrong number or type of arguments", or
            # tries the next overload and goes on): the stop, with what became of it as its cause
            self._raised = None
            raise lost from exc


def _raise_swallowed(stage: str) -> None:
    """Before a stage begins: the stop exception the handler raised, if a C extension swallowed it
    (the solve went on; were it propagating, no stage would begin but in a handler of it)."""
    s = _active
    if s is not None and s._raised is not None and sys.exc_info()[1] is not s._raised:
        lost, s._raised = s._raised, None
        raise lost


timing.entry_checks.append(_raise_swallowed)


def current() -> Stopper | None:
    """The Stopper of the solve in progress (None outside one)."""
    return _active


def reason() -> str | None:
    """Why the solve in progress should stop now, or None."""
    return _active.reason() if _active is not None else None


def acknowledge() -> None:
    """The interruption of the latest solve has been handled (the next solve runs normally)."""
    global _pending
    _pending = None


def pending() -> int | None:
    """The signal that stopped a solve and has not been acknowledged (None if none)."""
    return _pending


def last_signal() -> int | None:
    """The signal that stopped the latest solve (None if none did)."""
    return _last_signal


@atexit.register
def _exit_by_the_pending_signal() -> None:
    """At interpreter exit: a solve was stopped by a signal that nobody honoured or acknowledged
    (the script took the interrupted Solution and ended), or an :class:`Interrupted` ended the
    script uncaught (Python ends by SIGINT only for a KeyboardInterrupt itself, and exits 1 for a
    subclass): end by that signal, so that the exit status says so (128 + n in a shell)."""
    sig = _pending
    if sig is None and isinstance(getattr(sys, "last_value", None), Interrupted):
        sig = signal.SIGINT
    if sig is None:
        return
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    signal.signal(sig, signal.SIG_DFL)
    os.kill(os.getpid(), sig)
