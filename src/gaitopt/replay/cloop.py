"""The replay's physics loop compiled (``loop.c``): the controller, MuJoCo's step and the log
rows of each physics step in C, the same numbers to the bit as the Python loop in
simulate.py (tested), at about a tenth of its time (the default gait's 101 000 steps: 9 s in
Python, where MuJoCo's own step takes 0.8 s).

The file is compiled once per compiler and MuJoCo version (its headers give mjData's
layout) and cached in ``$GAITOPT_CACHE/replay``; MuJoCo's functions are passed in as pointers
from the library the ``mujoco`` module loaded.  Without a compiler, or if it fails,
:func:`library` is None and the replay runs its Python loop: the same numbers, slower.
``GAITOPT_REPLAY_LOOP=python`` asks for the Python loop."""
from __future__ import annotations

import ctypes
import os
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).with_name("loop.c")
ENV = "GAITOPT_REPLAY_LOOP"
CHUNK = 20000            # physics steps per call: Python sees a Ctrl-C at least this often
MAX_JOINTS = 61          # loop.c's stack buffer for the measured joint angles
CODES = {0: "chunk", 1: "pause", 2: "end", 3: "steps", 4: "stalled", 5: "fell-base", 6: "fell-segment",
         7: "fell-pitch"}
_STATE: dict = {}

_P = ctypes.POINTER
_d, _i, _q = ctypes.c_double, ctypes.c_int, ctypes.c_int64
_FN = ctypes.c_void_p


class _Fixed(ctypes.Structure):
    _fields_ = [("n", _i), ("mode", _i), ("qa", _P(_i)), ("va", _P(_i)), ("aa", _P(_i)),
                ("tab", _P(_d) * 2), ("ncol", _i), ("nm1", _i), ("x0", _d), ("dx", _d),
                ("kp", _P(_d)), ("kd", _P(_d)), ("lo", _P(_d)), ("hi", _P(_d)), ("env_on", _i), ("fric_on", _i),
                ("kg", _P(_d)), ("rw", _P(_d)), ("vr", _P(_d)), ("pk", _P(_d)), ("cf", _P(_d)), ("bf", _P(_d)),
                ("wc", _P(_d)),
                ("torque_scale", _d), ("T", _d), ("p_mid", _d), ("stall_time", _d), ("fall_height", _d),
                ("base_low", _d), ("pitch_lo", _d), ("pitch_hi", _d), ("min_step", _d), ("airborne", _d), ("swaps", _i),
                ("hop_on", _i), ("hop_x", _d), ("hop_height", _d), ("hop_min", _d),
                ("noise", _P(_d)), ("push_on", _i), ("torso", _i),
                ("push_t0", _d), ("push_t1", _d), ("push_f", _d), ("fsite", _i * 2), ("fbody", _i * 2),
                ("seg", _P(_i)), ("nseg", _i), ("steps", _i), ("nmax", _i), ("step", _FN), ("rne_post", _FN)]


class _State(ctypes.Structure):
    _fields_ = [("i", _q), ("k", _q), ("odd", _q), ("swing", _q), ("pending", _q), ("ntd", _q), ("aloft", _q),
                ("hop_due", _q), ("hop_aloft", _q), ("hops", _q), ("stance_x", _d), ("t_step0", _d)]


class _Logs(ctypes.Structure):
    _fields_ = [(k, _P(_d)) for k in ("t", "q", "v", "vn", "tau", "raw", "p", "qref")] + [("step", _P(_q))] + \
               [(k, _P(_d)) for k in ("fw", "fp", "fr", "td_t", "td_x")] + [("td_i", _P(_q)), ("hop_t", _P(_d))]


def _mujoco_library() -> Path | None:
    """The MuJoCo shared library the ``mujoco`` module loaded (its package folder's)."""
    import mujoco

    here = Path(mujoco.__file__).parent
    found = sorted(p for p in here.glob("libmujoco.so*") if "filament" not in p.name)
    return found[0] if found else None


def library():
    """(loop function, mj_step, mj_rnePostConstraint) or None when the loop cannot be compiled
    or loaded (``problem()`` says why) or the Python loop is asked for."""
    if os.environ.get(ENV, "").strip().lower() == "python":
        return None
    if "lib" not in _STATE:
        _STATE["lib"], _STATE["problem"] = _load()
    return _STATE["lib"]


def problem() -> str:
    """Why :func:`library` is None ("" when it is not, or before it was asked)."""
    if os.environ.get(ENV, "").strip().lower() == "python":
        return f"{ENV}=python"
    return _STATE.get("problem", "")


def _load():
    import mujoco

    from ..transcription.jit import c_library

    include = Path(mujoco.__file__).parent / "include"
    headers = [include / "mujoco" / h for h in ("mjdata.h", "mjmodel.h", "mjtype.h")]
    mj = _mujoco_library()
    if not SOURCE.exists() or mj is None or not all(h.exists() for h in headers[:2]):
        return None, "MuJoCo's headers or library are not where the mujoco package should have them"
    key = SOURCE.read_bytes() + b"".join(h.read_bytes() for h in headers if h.exists()) + mujoco.__version__.encode()
    lib, why = c_library(SOURCE, "replay", "replay_loop", key, flags=("-ffp-contract=off", f"-I{include}"),
                         libs=("-lm",))
    if lib is None:
        return None, why
    try:
        mjlib = ctypes.CDLL(str(mj))
        fns = (ctypes.cast(mjlib.mj_step, _FN).value, ctypes.cast(mjlib.mj_rnePostConstraint, _FN).value)
    except (OSError, AttributeError) as exc:
        return None, f"MuJoCo's library: {exc}"
    run = lib.gaitopt_replay_run
    run.restype = ctypes.c_int
    run.argtypes = [ctypes.c_void_p, ctypes.c_void_p, _P(_Fixed), _P(_State), _P(_Logs), _q, _d]
    return (run, *fns), ""


def _ptr(a: np.ndarray, kind):
    return a.ctypes.data_as(_P(kind))


class Loop:
    """One replay's compiled loop over ``model``/``data``: :meth:`run` steps until a pause
    (a video frame is due), a chunk's end, or the end of the replay, and returns the code's
    name (CODES).  ``arrays`` keeps every array the C side points to alive."""

    def __init__(self, lib, model, data, *, ctrl, qa, va, aa, T, p_mid, stall_time, fall_height, base_low,
                 pitch_lo, pitch_hi, min_step, noise, push, torso, fsites, fbodies, seg_sites, steps, nmax,
                 logs: dict, stance_x: float, td_cap: int, swaps: bool, airborne: float, hop_x: float | None,
                 hop_height: float, hop_min: float):
        run, step, rne = lib
        self._run, self.model, self.data = run, model, data
        n = len(aa)
        if n > MAX_JOINTS:
            raise ValueError(f"the compiled replay loop takes at most {MAX_JOINTS} joints")
        keep = {}

        def arr(name, a, dtype):
            keep[name] = np.ascontiguousarray(a, dtype=dtype)
            return keep[name]

        mode = {"phase": 0, "clock": 1, "open-loop": 2}[ctrl.mode]
        tabs = [arr(f"tab{j}", t, np.float64) for j, t in enumerate(ctrl._tabs)]
        F = _Fixed(n=n, mode=mode, ncol=tabs[0].shape[1], nm1=int(ctrl._nm1), x0=float(ctrl._x0), dx=float(ctrl._dx),
                   torque_scale=float(ctrl.torque_scale), T=float(T), p_mid=float(p_mid),
                   stall_time=float(stall_time), fall_height=float(fall_height), base_low=float(base_low),
                   pitch_lo=float(pitch_lo), pitch_hi=float(pitch_hi), min_step=float(min_step),
                   airborne=float(airborne), swaps=int(bool(swaps)), hop_on=int(hop_x is not None),
                   hop_x=float(hop_x or 0.0), hop_height=float(hop_height), hop_min=float(hop_min),
                   push_on=int(push is not None), torso=int(torso), steps=int(steps), nmax=int(nmax),
                   nseg=len(seg_sites), step=step, rne_post=rne)
        for name, a in (("qa", qa), ("va", va), ("aa", aa), ("seg", seg_sites)):
            setattr(F, name, _ptr(arr(name, a if len(a) else [0], np.int32), _i))
        for name, a in (("kp", ctrl._kp_s), ("kd", ctrl._kd_s), ("lo", ctrl._lo), ("hi", ctrl._hi)):
            setattr(F, name, _ptr(arr(name, a, np.float64), _d))
        env = ctrl.envelope
        F.env_on = int(env is not None)
        F.fric_on = int(bool(env and env["friction"]))
        for name, key in (("kg", "kg"), ("rw", "R"), ("vr", "vr"), ("pk", "pk"), ("cf", "c"), ("bf", "b"),
                          ("wc", "wc")):
            setattr(F, name, _ptr(arr(name, env[key] if env else np.zeros(n), np.float64), _d))
        F.tab[0], F.tab[1] = _ptr(tabs[0], _d), _ptr(tabs[1], _d)
        F.noise = _ptr(arr("noise", noise, np.float64), _d) if noise is not None else None
        if push is not None:
            F.push_t0, F.push_t1, F.push_f = float(push[0]), float(push[0] + push[1]), float(push[2])
        for j in range(2):
            F.fsite[j], F.fbody[j] = int(fsites[j]), int(fbodies[j])
        self.td_t, self.td_x, self.td_i = np.empty(td_cap), np.empty(td_cap), np.empty(td_cap, np.int64)
        self.hop_t = np.empty(td_cap)
        L = _Logs(td_t=_ptr(self.td_t, _d), td_x=_ptr(self.td_x, _d), td_i=_ptr(self.td_i, _q),
                  hop_t=_ptr(self.hop_t, _d))
        for k, name in (("t", "t"), ("q", "q"), ("v", "v"), ("vn", "v_next"), ("tau", "tau"), ("raw", "raw"),
                        ("p", "p"), ("qref", "q_ref"), ("fw", "fw"), ("fp", "foot_pos"), ("fr", "foot_rot")):
            a = logs[name]
            assert a.flags.c_contiguous and a.dtype == np.float64
            setattr(L, k, _ptr(a, _d))
        assert logs["step"].dtype == np.int64 and logs["step"].flags.c_contiguous
        L.step = _ptr(logs["step"], _q)
        self.F, self.L, self.S, self._keep = F, L, _State(swing=1 if swaps else 0, stance_x=float(stance_x),
                                                 hop_due=int(hop_x is not None)), keep

    def run(self, pause_at: float = np.inf) -> str:
        code = self._run(self.model._address, self.data._address, ctypes.byref(self.F), ctypes.byref(self.S),
                         ctypes.byref(self.L), CHUNK, float(pause_at))
        if code not in CODES:
            raise RuntimeError(f"the compiled replay loop returned {code}")
        return CODES[code]

    @property
    def i(self) -> int:
        return int(self.S.i)

    def hops(self) -> list[float]:
        """The times of a skip's landings of the stance foot within its steps so far."""
        return [float(t) for t in self.hop_t[:int(self.S.hops)]]

    def touchdowns(self) -> list[tuple]:
        k = int(self.S.ntd)
        return [(float(self.td_t[j]), float(self.td_x[j]), int(self.td_i[j])) for j in range(k)]
