"""The NLP's exact derivatives — the structure-exploiting Jacobian and
Lagrangian Hessian that IPOPT is given (transcription/structured.py) —
against central finite differences of g and f, Crocoddyl-style: tolerance
≈ ε^(1/3) relative; and against casadi's own AD of the whole graph."""
from __future__ import annotations

import dataclasses
import warnings

import casadi as cs
import numpy as np
import pytest

from gaitopt import config as C
from gaitopt.problem.gait import GaitProblem
from gaitopt.transcription.collocation import build


@pytest.fixture(scope="module")
def nlp():
    base = C.Config()
    # uncompiled: casadi's AD of the whole graph is the reference, and compiled pieces have no
    # derivatives of their own (compiled == uncompiled is tested below)
    cfg = dataclasses.replace(base, solver=dataclasses.replace(base.solver, intervals_stance=6,
                                                               intervals_flight=4, jit=False))
    tr = build(GaitProblem(cfg))
    x, p = tr.x, tr.p
    pv = tr.parameter_values()
    f = cs.Function("f", [x, p], [tr.objective])
    g = cs.Function("g", [x, p], [tr.g])
    jac_g, hess_lag, grad_f = (tr.derivatives[k] for k in ("jac_g", "hess_lag", "grad_f"))
    grad = cs.Function("grad", [x, p], [cs.gradient(tr.objective, x)])
    lam = cs.MX.sym("lam", tr.g.shape[0])
    lag = tr.objective + cs.dot(lam, tr.g)
    lag_grad = cs.Function("dL", [x, p, lam], [cs.gradient(lag, x)])
    auto_hess = cs.Function("H", [x, p, lam], [cs.hessian(lag, x)[0]])
    auto_jac = cs.Function("J", [x, p], [cs.jacobian(tr.g, x)])

    def hess(x0, lam0):          # the full symmetric matrix from its upper triangle
        U = np.array(cs.densify(hess_lag(x0, pv, 1.0, lam0)))
        return U + U.T - np.diag(np.diag(U))
    rng = np.random.default_rng(3)
    x0 = tr.layout.guess * (1 + 0.05 * rng.standard_normal(tr.layout.size))
    return dict(f=lambda x: f(x, pv), g=lambda x: g(x, pv), jac=lambda x: jac_g(x, pv)[1],
                grad=lambda x: grad(x, pv), hess=hess, lag_grad=lambda x, lam: lag_grad(x, pv, lam),
                auto_hess=lambda x, lam: auto_hess(x, pv, lam), auto_jac=lambda x: auto_jac(x, pv),
                structured_grad=lambda x: grad_f(x, pv)[1], x0=x0, rng=rng, ng=tr.g.shape[0])


def _fd(fun, x, i, h):
    e = np.zeros_like(x)
    e[i] = h
    return (np.array(fun(x + e)).ravel() - np.array(fun(x - e)).ravel()) / (2 * h)


def test_constraint_jacobian_matches_finite_differences(nlp):
    x0 = nlp["x0"]
    J = np.array(cs.densify(nlp["jac"](x0)))
    cols = nlp["rng"].choice(x0.size, 40, replace=False)
    for i in cols:
        h = 1e-6 * max(1.0, abs(x0[i]))
        fd = _fd(nlp["g"], x0, i, h)
        assert np.allclose(J[:, i], fd, rtol=1e-5, atol=1e-6 * max(1.0, np.abs(fd).max())), i


def test_objective_gradient_matches_finite_differences(nlp):
    x0 = nlp["x0"]
    grad = np.array(nlp["grad"](x0)).ravel()
    for i in nlp["rng"].choice(x0.size, 40, replace=False):
        h = 1e-6 * max(1.0, abs(x0[i]))
        assert grad[i] == pytest.approx(_fd(nlp["f"], x0, i, h)[0], rel=1e-5, abs=1e-6)


def test_lagrangian_hessian_matches_finite_differences_of_its_gradient(nlp):
    x0 = nlp["x0"]
    lam = nlp["rng"].standard_normal(nlp["ng"])
    H = nlp["hess"](x0, lam)
    for i in nlp["rng"].choice(x0.size, 15, replace=False):
        h = 1e-5 * max(1.0, abs(x0[i]))
        fd = _fd(lambda x: nlp["lag_grad"](x, lam), x0, i, h)
        assert np.allclose(H[:, i], fd, rtol=1e-4, atol=1e-5 * max(1.0, np.abs(fd).max())), i


def test_structured_derivatives_equal_casadi_ad_of_the_whole_graph(nlp):
    """Same numbers and same sparsity as differentiating the assembled MX graph."""
    x0 = nlp["x0"]
    lam = nlp["rng"].standard_normal(nlp["ng"])
    gs, ga = np.array(nlp["structured_grad"](x0)).ravel(), np.array(nlp["grad"](x0)).ravel()
    assert np.allclose(gs, ga, rtol=1e-12, atol=1e-10 * np.abs(ga).max())
    J, Ja = (np.array(cs.densify(m)) for m in (nlp["jac"](x0), nlp["auto_jac"](x0)))
    assert np.allclose(J, Ja, rtol=1e-12, atol=1e-10 * np.abs(Ja).max())
    H, Ha = nlp["hess"](x0, lam), np.array(cs.densify(nlp["auto_hess"](x0, lam)))
    assert np.allclose(H, Ha, rtol=1e-12, atol=1e-10 * np.abs(Ha).max())


@pytest.mark.parametrize("cc", ["tcc", "gcc"])
def test_compiled_derivatives_give_the_same_numbers(tmp_path, monkeypatch, cc):
    """solver.jit: the pieces' functions and derivatives compiled to C (cached on disk) give
    the same f, g, gradient, Jacobian and Hessian as the SX ones, with either compiler."""
    import shutil
    if shutil.which(cc) is None:
        pytest.skip(f"no {cc}")
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", cc)
    base = C.Config()
    cfgs = [dataclasses.replace(base, solver=dataclasses.replace(base.solver, intervals_stance=6,
                                                                 intervals_flight=4, jit=j)) for j in (False, True)]
    a, b = (build(GaitProblem(c)) for c in cfgs)
    assert list((tmp_path / "jit").glob("*.so"))
    rng = np.random.default_rng(5)
    x0 = a.layout.guess * (1 + 0.05 * rng.standard_normal(a.layout.size))
    lam = rng.standard_normal(a.g.shape[0])
    pv = a.parameter_values()
    fa, fb = ({"f": cs.Function("f", [tr.x, tr.p], [tr.objective]), "g": cs.Function("g", [tr.x, tr.p], [tr.g]),
               **tr.derivatives} for tr in (a, b))
    # with jit, g calls the pieces' compiled twins (IPOPT's f and g evaluations run compiled code)
    called = {f.name(): f.class_name() for f in fb["g"].find_functions()}
    assert called["stance_dynamics"] == "External"
    assert {f.name(): f.class_name() for f in fa["g"].find_functions()}["stance_dynamics"] == "SXFunction"
    for key, args in (("f", (x0, pv)), ("g", (x0, pv)), ("grad_f", (x0, pv)), ("jac_g", (x0, pv)),
                      ("hess_lag", (x0, pv, 0.7, lam))):
        ra, rb = fa[key](*args), fb[key](*args)
        ra, rb = (ra[-1], rb[-1]) if isinstance(ra, (list, tuple)) else (ra, rb)
        assert np.allclose(np.array(cs.densify(ra)), np.array(cs.densify(rb)), rtol=1e-12, atol=1e-12), key


def _small(jit: bool):
    base = C.Config()
    return dataclasses.replace(base, solver=dataclasses.replace(base.solver, intervals_stance=6,
                                                                intervals_flight=4, jit=jit))


def test_jit_is_on_by_default():
    assert C.Config().solver.jit is True


def test_without_a_compiler_jit_warns_and_uses_the_sx_functions(tmp_path, monkeypatch):
    from gaitopt.transcription import jit
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    monkeypatch.setattr(jit, "compilers", lambda: [])
    monkeypatch.setattr(jit, "_NO_COMPILER_SAID", [])
    with pytest.warns(RuntimeWarning, match="no C compiler"):
        tr = build(GaitProblem(_small(True)))
    assert not (tmp_path / "jit").exists()
    with warnings.catch_warnings():                 # said once per process, not per compile
        warnings.simplefilter("error")
        x = cs.SX.sym("x")
        jit.compiled([cs.Function("f", [x], [2 * x])], "again")
    ref = build(GaitProblem(_small(False)))
    x0, pv = ref.layout.guess, ref.parameter_values()
    assert np.array_equal(np.array(tr.derivatives["jac_g"](x0, pv)[1].nonzeros()),
                          np.array(ref.derivatives["jac_g"](x0, pv)[1].nonzeros()))


def test_a_failing_compile_warns_and_uses_the_sx_functions(tmp_path, monkeypatch):
    from gaitopt.transcription import jit
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    monkeypatch.setattr(jit, "compilers", lambda: ["false"])    # a "compiler" that always fails
    with pytest.warns(RuntimeWarning, match="compiling gaitopt_pieces failed"):
        tr = build(GaitProblem(_small(True)))
    assert not list((tmp_path / "jit").glob("*.so"))
    assert tr.derivatives["hess_lag"].name() == "nlp_hess_l"


def _compiled_quietly(f):
    """``f`` through jit.compiled, which must warn about nothing: an External equal to ``f``."""
    import warnings

    from gaitopt.transcription import jit
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        (g,) = jit.compiled([f], "gaitopt_test")
    assert g.class_name() == "External"
    assert np.allclose(np.array(g([0.3, -1.2])), np.array(f([0.3, -1.2])), rtol=1e-14)
    return g


def test_a_compiler_that_fails_hands_the_code_to_the_next_without_a_warning(tmp_path, monkeypatch):
    """tcc first (fastest to compile), gcc when tcc fails: compiled all the same, no warning."""
    from gaitopt.transcription import jit
    real = jit.compiler()
    if real is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    monkeypatch.setattr(jit, "compilers", lambda: ["false", real])
    x = cs.SX.sym("x", 2)
    f = cs.Function("f_fallback", [x], [cs.sin(x) * x[0]])
    _compiled_quietly(f)
    assert len(list((tmp_path / "jit").glob("*.so"))) == 1
    assert [p for p in (tmp_path / "jit").iterdir() if p.is_dir()] == []


def test_a_library_that_does_not_load_is_removed_and_the_next_compiler_used(tmp_path, monkeypatch):
    """A "compiler" that exits 0 but writes no loadable library: its file leaves the cache, and
    the next compiler's library is used, without a warning."""
    from gaitopt.transcription import jit
    real = jit.compiler()
    if real is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    junk = tmp_path / "junkcc"
    junk.write_text('#!/bin/sh\nwhile [ "$1" != "-o" ]; do shift; done\necho junk > "$2"\n')
    junk.chmod(0o755)
    monkeypatch.setattr(jit, "compilers", lambda: [str(junk), real])
    x = cs.SX.sym("x", 2)
    f = cs.Function("f_junk", [x], [cs.cos(x) * x[1]])
    _compiled_quietly(f)
    libs = list((tmp_path / "jit").glob("*.so"))
    assert len(libs) == 1 and b"junk" not in libs[0].read_bytes()[:8]


def test_a_damaged_library_in_the_cache_is_compiled_again(tmp_path, monkeypatch):
    from gaitopt.transcription import jit
    if jit.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    x = cs.SX.sym("x", 2)
    f = cs.Function("f_damaged", [x], [cs.exp(x) * x[0]])
    jit.compiled([f], "gaitopt_test")           # its functions dropped: the library is unloaded
    (lib,) = (tmp_path / "jit").glob("*.so")
    lib.unlink()                                # a new file, not the mapped one rewritten
    lib.write_bytes(b"not a library")
    from gaitopt.diskcache import CacheRepaired
    with pytest.warns(CacheRepaired, match="was damaged"):   # found by its seal, never loaded
        (g,) = jit.compiled([f], "gaitopt_test")
    assert g.class_name() == "External"
    assert np.allclose(np.array(g([0.3, -1.2])), np.array(f([0.3, -1.2])), rtol=1e-14)
    assert lib.read_bytes()[:4] == b"\x7fELF"


def test_the_compilers_tried_are_cc_alone_or_tcc_then_gcc(monkeypatch):
    from gaitopt.transcription import jit
    monkeypatch.setattr(jit.shutil, "which", lambda name: f"/usr/bin/{name}")
    monkeypatch.delenv("CC", raising=False)
    assert jit.compilers() == ["/usr/bin/tcc", "/usr/bin/gcc"]
    monkeypatch.setenv("CC", "clang")
    assert jit.compilers() == ["/usr/bin/clang"]
    monkeypatch.setattr(jit.shutil, "which", lambda name: None)
    assert jit.compilers() == [] and jit.compiler() is None


def test_the_code_is_split_into_balanced_parts_each_function_once():
    from gaitopt.transcription.jit import _parts
    x = cs.SX.sym("x", 3)
    fs = [cs.Function(f"f{i}", [x], [cs.sin(x) ** i + cs.cos(x) * i]) for i in range(7)]
    parts = _parts(fs, 2)
    assert sorted(i for p in parts for i in p) == list(range(7))
    loads = [sum(fs[i].n_instructions() for i in p) for p in parts]
    assert max(loads) - min(loads) <= max(f.n_instructions() for f in fs)
    assert _parts(fs[:1], 4) == [[0]]                  # no empty parts


def test_cached_libraries_are_reused_and_a_lost_part_is_rebuilt_alone(tmp_path, monkeypatch):
    import subprocess

    from gaitopt.transcription import jit
    if jit.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    monkeypatch.setattr(jit.os, "cpu_count", lambda: 2)
    build(GaitProblem(_small(True)))
    libs = sorted((tmp_path / "jit").glob("*.so"))
    assert len(libs) == 2
    calls = []
    real = subprocess.Popen
    monkeypatch.setattr(jit.subprocess, "Popen", lambda *a, **k: calls.append(a) or real(*a, **k))
    build(GaitProblem(_small(True)))
    assert calls == []                                 # both parts from the cache
    libs[1].unlink()
    tr = build(GaitProblem(_small(True)))
    assert len(calls) == 1 and libs[1].exists()        # only the lost part compiled again
    ref = build(GaitProblem(_small(False)))
    x0, pv = ref.layout.guess, ref.parameter_values()
    assert np.allclose(np.array(tr.derivatives["hess_lag"](x0, pv, 1.0, np.ones(ref.g.shape[0])).nonzeros()),
                       np.array(ref.derivatives["hess_lag"](x0, pv, 1.0, np.ones(ref.g.shape[0])).nonzeros()),
                       rtol=1e-12, atol=1e-12)


def test_the_library_cache_keeps_the_newest(tmp_path):
    import os

    from gaitopt.diskcache import prune
    for i in range(5):
        f = tmp_path / f"lib{i}.so"
        f.write_bytes(b"")
        os.utime(f, (1000 + i, 1000 + i))
    prune(tmp_path, "*.so", keep=2)
    assert sorted(p.name for p in tmp_path.glob("*.so")) == ["lib3.so", "lib4.so"]


def test_the_verifier_compiled_gives_the_same_figures(default_solution):
    """results/verify.py compiles its right-hand side when solver.jit is on: the same figures."""
    from gaitopt.results.verify import verify

    raw = {k: (dict(v) if hasattr(v, "keys") else v) for k, v in default_solution.raw.items()}
    base = C.Config()
    figs = [verify(GaitProblem(dataclasses.replace(base, solver=dataclasses.replace(base.solver, jit=j))), raw)
            for j in (False, True)]
    assert figs[0].keys() == figs[1].keys()
    for k in figs[0]:
        assert figs[1][k] == pytest.approx(figs[0][k], rel=1e-12, abs=1e-15), k


def test_the_verifier_compile_begins_before_the_solve_and_verify_collects_it(tmp_path, monkeypatch):
    """results.verify.prepare starts the verifier's compile in the background (it runs beside
    IPOPT on a model's first solve); the right-hand side verify then uses is the compiled one."""
    from gaitopt.results import verify as V
    from gaitopt.transcription import jit
    if jit.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    problem = GaitProblem(_small(True))
    monkeypatch.setitem(problem.dyn.__dict__, "_verify_rhs", {})
    V.prepare(problem)
    begun = problem.dyn.__dict__["_verify_rhs"]
    assert len(begun) == 2 and all(isinstance(c, jit.Compile) for c in begun.values())   # stance, flight
    for contact, _ in list(begun):
        fn = V._rhs_one(problem.dyn, contact, True)
        assert fn.class_name() == "External"
        sx = V._rhs_one(problem.dyn, contact, False)
        args = [np.linspace(0.1, 0.9, sx.size1_in(i)) for i in range(sx.n_in())]
        assert np.allclose(np.array(fn(*args)), np.array(sx(*args)), rtol=1e-12, atol=1e-12)
    assert len(list((tmp_path / "jit").glob("gaitopt_verify_*.so"))) == 2
    assert [p for p in (tmp_path / "jit").iterdir() if p.is_dir()] == []    # no compile folder left


def _slow_compile(tmp_path, monkeypatch, name: str):
    """A jit.Compile whose "compiler" sleeps for 30 s."""
    from gaitopt.transcription import jit
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    slow = tmp_path / "slowcc"
    slow.write_text("#!/bin/sh\nsleep 30\n")
    slow.chmod(0o755)
    monkeypatch.setattr(jit, "compilers", lambda: [str(slow)])
    x = cs.SX.sym("x", 2)
    return jit.Compile([cs.Function(name, [x], [cs.sin(x)])], "gaitopt_test")


def test_a_compile_never_collected_leaves_no_compiler_running_and_no_folder(tmp_path, monkeypatch):
    import gc

    c = _slow_compile(tmp_path, monkeypatch, "f_never")
    jobs = [job for _, _, job in c._jobs]
    assert jobs and all(job.poll() is None for job in jobs)
    assert [p for p in (tmp_path / "jit").iterdir() if p.is_dir()]
    del c
    gc.collect()
    assert all(job.poll() is not None for job in jobs)          # killed, not waited for
    assert [p for p in (tmp_path / "jit").iterdir() if p.is_dir()] == []
    assert not list((tmp_path / "jit").glob("*.so"))


def test_an_interrupt_while_waiting_for_the_compiler_kills_it(tmp_path, monkeypatch):
    c = _slow_compile(tmp_path, monkeypatch, "f_interrupted")
    job = c._jobs[0][2]

    def ctrl_c(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr(job, "communicate", ctrl_c)
    with pytest.raises(KeyboardInterrupt):
        c.result()
    assert job.poll() is not None
    assert [p for p in (tmp_path / "jit").iterdir() if p.is_dir()] == []
