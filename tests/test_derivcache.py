"""The pieces' derivatives kept on disk (transcription/derivcache.py): a build found in the
cache has the same functions as one derived afresh, a damaged entry is derived again, and a
compiled build found in the cache generates no C code."""
from __future__ import annotations

import dataclasses
import json

import casadi as cs
import numpy as np
import pytest

from gaitopt import config as C
from gaitopt.problem.gait import GaitProblem
from gaitopt.transcription import derivcache, jit, structured
from gaitopt.transcription.collocation import build


def _cfg(jit_on: bool = False, cost: str = "electrical") -> C.Config:
    base = C.Config()
    return dataclasses.replace(base, cost=dataclasses.replace(base.cost, name=cost),
                               solver=dataclasses.replace(base.solver, intervals_stance=6, intervals_flight=4,
                                                          jit=jit_on))


class _Pieces:
    """Records what each piece's derivatives came to (structured._derivatives), and counts
    casadi's symbolic differentiation of SX expressions (the pieces'; the few rows outside
    pieces are MX)."""

    def __init__(self, monkeypatch):
        self.made, self.derived = [], 0
        orig = structured._derivatives

        def record(*a, **k):
            out = orig(*a, **k)
            jac, grad, hess, jrc, hrc, keep, key = out
            self.made.append(([f.serialize() for f in (jac, grad, hess)], [*jrc, *hrc, keep], key))
            return out
        monkeypatch.setattr(structured, "_derivatives", record)
        for name in ("jacobian", "hessian", "gradient"):
            fn = getattr(cs, name)

            def counted(ex, *a, _fn=fn, **k):
                self.derived += isinstance(ex, cs.SX)
                return _fn(ex, *a, **k)
            monkeypatch.setattr(cs, name, counted)

    def build(self, cfg):
        self.made, self.derived = [], 0
        return build(GaitProblem(cfg)), self.made


def test_a_build_from_the_cache_has_the_functions_a_fresh_one_derives(tmp_path, monkeypatch):
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    spy = _Pieces(monkeypatch)
    fresh, made = spy.build(_cfg())
    assert spy.derived > 0
    assert len(sorted((tmp_path / "pieces").glob("piece_*.json"))) == len(made)
    again, loaded = spy.build(_cfg())
    assert spy.derived == 0                           # nothing differentiated: all from the cache
    assert len(loaded) == len(made)
    for (fa, ra, ka), (fb, rb, kb) in zip(loaded, made):
        assert fa == fb and ka == kb
        assert all(np.array_equal(u, v) for u, v in zip(ra, rb))
    # the numbers: the whole NLP's derivatives at one point
    x0, pv = fresh.layout.guess, fresh.parameter_values()
    lam = np.linspace(-1, 1, fresh.g.shape[0])
    for name, args, out in (("jac_g", (x0, pv), 1), ("hess_lag", (x0, pv, 0.7, lam), 0), ("grad_f", (x0, pv), 1)):
        u, v = (np.array(cs.densify(tr.derivatives[name](*args)[out])) for tr in (again, fresh))
        np.testing.assert_array_equal(u, v)


def test_the_pieces_cache_derives_nothing_it_has(tmp_path, monkeypatch):
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    calls = []
    orig = derivcache.store
    monkeypatch.setattr(derivcache, "store", lambda k, e: (calls.append(k), orig(k, e)))
    build(GaitProblem(_cfg()))
    first = len(calls)
    assert first > 0
    build(GaitProblem(_cfg()))
    assert len(calls) == first                       # nothing new to store
    # another cost shares the dynamics pieces and adds its own
    build(GaitProblem(_cfg(cost="torque-squared")))
    new = calls[first:]
    assert 0 < len(new) < first


DAMAGES = ("not json", "truncated", "bad function", "missing hessian", "foreign pattern")


def test_a_damaged_entry_is_derived_again_and_rewritten(tmp_path, monkeypatch):
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    spy = _Pieces(monkeypatch)
    _, made = spy.build(_cfg())
    entries = sorted((tmp_path / "pieces").glob("piece_*.json"))
    assert len(entries) >= len(DAMAGES)
    for i, p in enumerate(entries):                   # each kind of damage, on some of the entries
        damage, text = DAMAGES[i % len(DAMAGES)], p.read_text()
        if damage == "not json":
            p.write_text("{{{ garbage")
        elif damage == "truncated":
            p.write_text(text[: len(text) // 2])
        else:
            d = json.loads(text)
            if damage == "bad function":
                d["jac"] = "not a casadi function"
                d["hess"] = {k: "nor this" for k in d["hess"]}
            elif damage == "missing hessian":
                d["hess"] = {}
            elif i % 2:                               # another function's Hessian pattern
                d["hess"], d["hr"], d["hc"] = {}, d["hr"][:-1], d["hc"][:-1]
            else:                                     # ... beside its own Hessian
                d["hr"], d["hc"] = d["hr"][:-1], d["hc"][:-1]
            p.write_text(json.dumps(d))
    from gaitopt.diskcache import CacheRepaired
    with pytest.warns(CacheRepaired, match="was damaged"):     # each found by its checksum
        again, loaded = spy.build(_cfg())
    assert spy.derived > 0
    assert [m[0] for m in loaded] == [m[0] for m in made]
    for p in entries:                                 # rewritten whole
        entry = derivcache.load(p.stem.removeprefix("piece_"))
        assert entry is not None and derivcache.function(entry["jac"]) is not None and entry["hess"]
    spy.build(_cfg())
    assert spy.derived == 0


def test_a_read_only_cache_costs_speed_not_results(tmp_path, monkeypatch):
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path / "nowhere" / "x"))
    (tmp_path / "nowhere").write_text("a file where the cache's folder should be")
    spy = _Pieces(monkeypatch)
    _, made = spy.build(_cfg())
    _, again = spy.build(_cfg())
    assert spy.derived > 0 and [m[0] for m in again] == [m[0] for m in made]


def test_a_compiled_build_found_in_the_cache_generates_no_code(tmp_path, monkeypatch):
    if jit.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    first = build(GaitProblem(_cfg(jit_on=True)))
    assert first.compiled is not None and first.compiled.result() is not first.compiled.functions
    generated = []
    orig = cs.CodeGenerator.generate
    monkeypatch.setattr(cs.CodeGenerator, "generate", lambda self, *a: (generated.append(1), orig(self, *a))[1])
    again = build(GaitProblem(_cfg(jit_on=True)))
    funcs = again.compiled.result()
    assert generated == []
    assert [f.name() for f in funcs] == [f.name() for f in first.compiled.result()]
    x0, pv = again.layout.guess, again.parameter_values()
    lam = np.linspace(-1, 1, again.g.shape[0])
    u, v = (np.array(cs.densify(tr.derivatives["hess_lag"](x0, pv, 0.7, lam))) for tr in (again, first))
    np.testing.assert_array_equal(u, v)
    # a library lost from the cache is compiled again from the code, generated then
    for lib in (tmp_path / "jit").glob("gaitopt_pieces_*.so"):
        lib.unlink()
    third = build(GaitProblem(_cfg(jit_on=True)))
    assert third.compiled.result() is not third.compiled.functions
    assert generated


def test_a_function_read_once_is_kept_for_the_process_by_its_text(monkeypatch):
    """derivcache.function: the same serialised text gives the same Function without reading it
    again; another text (a rewritten entry) is read anew, and garbage is None, not a stale one."""
    x = cs.SX.sym("x", 2)
    a, b = (cs.Function("f", [x], [k * cs.sin(x)]).serialize() for k in (1, 2))
    reads = []
    orig = cs.Function.deserialize
    monkeypatch.setattr(cs.Function, "deserialize", staticmethod(lambda t: reads.append(t) or orig(t)))
    fa = derivcache.function(a)
    assert derivcache.function(a) is fa and reads == [a]
    fb = derivcache.function(b)
    assert fb is not fa and reads == [a, b]
    assert float(fb(cs.DM([1.0, 0.0]))[0]) == pytest.approx(2 * np.sin(1.0))
    assert derivcache.function(a[: len(a) // 2]) is None and derivcache.function(None) is None
