"""Structure-exploiting NLP assembly: per-point pieces with their own exact
derivatives, mapped over the mesh, scattered into the NLP's sparse Jacobian
and Hessian.

A collocation NLP is a few small functions repeated at every point or
interval (dynamics, cost integrand, clearance, Hermite–Simpson rows) plus a
handful of one-off rows (transitions).  A *piece* is one such function: an SX
function of the variables it reads (gathered from x by an index matrix, one
column per instance), the parameters p and per-instance constants c, whose
outputs are rows of g (and optionally a term of the objective).  Its
Jacobian and the Hessian of its Lagrangian term ``λᵀ rows + σ objective``
are generated once, for one instance, as SX (exact, with common
subexpressions), then evaluated for all instances by ``Function.map`` and
scattered into the global patterns by constant index maps (duplicates — a
variable such as α read by every instance — are summed by one sparse
product).  Rows outside pieces (``Constraints.add`` with MX) are
differentiated by casadi's MX AD; they are few and small.

The result is ``nlpsol`` options ``jac_g`` and ``hess_lag`` (casadi's own
names and signatures), so IPOPT sees the same NLP, built in a fraction of the
time that expanding and differentiating the unrolled graph takes, and
evaluated at SX speed.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import casadi as cs
import numpy as np

from ..models.dynamics import valid_function_name
from . import derivcache
from .layout import Constraints, Layout, Parameters

# the pieces' functions with casadi's common-subexpression elimination: the same values (only
# repeated nodes merged), about 10 % fewer instructions (the stance dynamics' Hessian 10 718 ->
# 9 834 per point, its Jacobian 5 046 -> 4 277)
CSE = {"cse": True}




@dataclass
class Piece:
    name: str
    fn: cs.Function            # (z, p, c) → (rows..., objective)
    jac: cs.Function           # (z, p, c) → Jacobian nonzeros of the rows (dense column)
    hess: cs.Function          # (z, p, c, lam, sigma) → selected upper-triangle Hessian nonzeros
    grad: cs.Function          # (z, p, c) → gradient of the objective term
    index: np.ndarray          # n_z × m: x index of each input entry per instance
    consts: np.ndarray         # n_c × m
    rows: np.ndarray           # K × m: g row of each output entry per instance
    jac_rc: tuple              # local (row, col) of each Jacobian nonzero
    hess_rc: tuple             # local (row, col) of each selected Hessian nonzero
    z_mx: object = None        # gathered inputs (MX, n_z × m)
    objective_mx: object = None   # None when the piece has no objective term
    entries: tuple = ()        # positions of its row groups in Constraints._g
    key: str = ""              # what identifies its four functions (derivcache.py)


@dataclass
class Structured:
    """Pieces and generic rows of one NLP; ``nlp()`` and ``derivative_options()`` at the end."""

    layout: Layout
    params: Parameters
    cons: Constraints
    x: cs.MX = None
    p: cs.MX = None
    pieces: list = field(default_factory=list)
    generic_objective: object = 0
    _piece_rows: set = field(default_factory=set)
    _piece_entries: set = field(default_factory=set)   # positions in cons._g that pieces wrote

    def start(self):
        """Call once all variables are declared: fixes x and p."""
        self.x = self.layout.vector()
        self.p = self.params.vector()

    def _pdict(self, p_sx: cs.SX) -> dict:
        out, k = {}, 0
        for name, (rows, _) in self.params.getters.items():
            out[name] = p_sx[k:k + rows]
            k += rows
        return out

    def piece(self, name: str, inputs: list[tuple[str, object]], m: int,
              body: Callable, consts: np.ndarray | None = None) -> dict:
        """Add a piece of ``m`` instances.  ``inputs``: (block name, column per instance)
        pairs (the whole column of that block; a row slice as (name, cols, rows)).
        ``body(vars, params, c)`` gets the physical SX variables (one per input, in
        order), the parameters by name and the instance's constants, and returns
        ``(rows, objective)`` with rows a list of ``(group, SX column, lb, ub)`` and
        objective an SX scalar or None.  Returns group → MX (k × m) of the rows."""
        lay = self.layout
        syms, phys, idx = [], [], []
        for spec in inputs:
            blk, cols = spec[0], spec[1]
            b = lay.blocks[blk]
            r_all = np.arange(b.shape[0])
            rsel = r_all if len(spec) < 3 else r_all[spec[2]]
            cols = np.broadcast_to(np.asarray(cols, int), (m,))
            idx.append(b.offset + rsel[:, None] + b.shape[0] * cols[None, :])
            z = cs.SX.sym(f"{blk}", len(rsel))
            syms.append(z)
            phys.append(b.scale * z)
        index = np.vstack(idx)
        consts = np.zeros((0, 1)) if consts is None else np.atleast_2d(np.asarray(consts, float))
        z = cs.vertcat(*syms)
        c = cs.SX.sym("c", consts.shape[0])
        p = cs.SX.sym("p", self.p.shape[0])
        rows, objective = body(phys, self._pdict(p), c)
        objective = cs.SX(0) if objective is None else cs.SX(objective)
        outs = [cs.vec(cs.SX(r[1])) for r in rows]
        allrows = cs.vertcat(*outs) if outs else cs.SX(0, 1)
        fn = cs.Function(valid_function_name(name), [z, p, c], outs + [objective], CSE)
        jac, grad, hess, (jr, jc), (hr, hc), keep, key = _derivatives(fn, z, p, c, allrows, objective, index, m)
        # the MX graph: gather, map, register the rows
        z_mx = cs.reshape(self.x[index.ravel(order="F").tolist()], index.shape[0], m)
        res = fn.map(m).call([z_mx, self.p, cs.DM(consts)])
        rowmap, out, entries = [], {}, []
        for (group, _, lb, ub), val in zip(rows, res[:-1]):
            start, entry = self.cons.size, len(self.cons._g)
            self.cons.add(group, val, lb, ub)
            if len(self.cons._g) > entry:           # an empty group adds no entry
                entries.append(entry)
                self._piece_entries.add(entry)
            k = val.shape[0]
            rowmap.append(start + np.arange(k)[:, None] + k * np.arange(m)[None, :])
            self._piece_rows.update(range(start, start + k * m))
            out[group] = val
        rows_idx = np.vstack(rowmap) if rowmap else np.zeros((0, m), int)
        pc = Piece(name, fn, jac, hess, grad, index, consts, rows_idx, (jr, jc),
                   (hr[keep], hc[keep]), z_mx, None if objective.is_zero() else cs.sum2(res[-1]),
                   tuple(entries), key)
        self.pieces.append(pc)
        return out

    def add_objective(self, expr) -> None:
        """An objective term outside pieces (MX of x and p)."""
        self.generic_objective = self.generic_objective + expr

    # ------------------------------------------------------------ assembly
    def objective(self):
        # only pieces with an objective term: f then evaluates the cost pieces, not the dynamics
        # (whose objective output is a constant zero that casadi cannot see through)
        return sum((pc.objective_mx for pc in self.pieces if pc.objective_mx is not None), cs.MX(0)) \
            + self.generic_objective

    def _compiled_values(self, pc: Piece, fn: cs.Function) -> None:
        """Re-express piece ``pc``'s rows and objective term through ``fn``, its compiled
        twin, so that IPOPT's f and g run compiled code too (0.5 ms an evaluation each in
        the SX virtual machine on the default problem, 0.04 and 0.4 ms compiled)."""
        res = fn.map(pc.index.shape[1]).call([pc.z_mx, self.p, cs.DM(pc.consts)])
        for entry, val in zip(pc.entries, [r for r in res[:-1] if r.numel()]):
            self.cons._g[entry] = cs.vec(val)
        if pc.objective_mx is not None:
            pc.objective_mx = cs.sum2(res[-1])

    def _generic(self) -> tuple[np.ndarray, cs.MX]:
        """Rows of g outside pieces and their expressions (read from the MX rows
        themselves, so their derivatives never pass through the mapped pieces)."""
        rows, exprs = [], []
        for i, (e, (_, a, b)) in enumerate(zip(self.cons._g, self.cons.groups)):
            if i not in self._piece_entries:
                rows.append(np.arange(a, b))
                exprs.append(e)
        if not rows:
            return np.zeros(0, int), cs.MX(0, 1)
        return np.concatenate(rows), cs.vertcat(*exprs)

    def derivative_options(self, jit: bool = False) -> dict:
        """``grad_f``, ``jac_g`` and ``hess_lag`` Functions for nlpsol (casadi's
        signatures).  ``jit``: the pieces' functions and their derivatives compiled (jit.py);
        the pieces' rows and objective terms in g and f are then calls of compiled functions,
        which have no derivatives of their own (nlpsol is told not to build any: ipopt.py).
        Call it before reading ``cons.vector()`` and ``objective()``."""
        x, p = self.x, self.p
        nx, ng = x.shape[0], self.cons.size
        fns = {pc.name: (pc.jac, pc.hess, pc.grad) for pc in self.pieces}
        if jit:
            from .jit import Compile
            # looked up by the pieces' keys (derivcache.py), so a build found in the cache generates
            # no C code (0.15 s of the default problem's build)
            self.compile = Compile([f for pc in self.pieces for f in (pc.jac, pc.hess, pc.grad, pc.fn)],
                                   "gaitopt_pieces", identity="\0".join(pc.key for pc in self.pieces))
            flat = self.compile.result()
            fns = {pc.name: tuple(flat[4 * i:4 * i + 3]) for i, pc in enumerate(self.pieces)}
            for i, pc in enumerate(self.pieces):
                if flat[4 * i + 3] is not pc.fn:         # compiled (not the fallback)
                    self._compiled_values(pc, flat[4 * i + 3])
        gen, g_gen = self._generic()
        # ---- gradient of the objective
        f = self.objective()
        rows, vals = [], []
        for pc in self.pieces:
            m = pc.index.shape[1]
            if m and pc.objective_mx is not None:
                gz = fns[pc.name][2].map(m).call([pc.z_mx, p, cs.DM(pc.consts)])[0]
                rows.append(pc.index.ravel(order="F"))
                vals.append(cs.vec(gz))
        gg = cs.gradient(self.generic_objective, x) if isinstance(self.generic_objective, cs.MX) \
            else cs.MX(nx, 1)
        grad = _assemble(nx, 1, rows, [np.zeros(len(r), int) for r in rows], vals, duplicates=True)
        grad_f = cs.Function("nlp_grad_f", [x, p], [f, cs.densify(grad + gg)], ["x", "p"], ["f", "grad_f_x"])
        # ---- Jacobian of g
        rows, cols, vals = [], [], []
        for pc in self.pieces:
            m = pc.index.shape[1]
            if not len(pc.jac_rc[0]) or not m:
                continue
            nz = fns[pc.name][0].map(m).call([pc.z_mx, p, cs.DM(pc.consts)])[0]
            jr, jc = pc.jac_rc
            rows.append(pc.rows[jr, :].ravel(order="F"))
            cols.append(pc.index[jc, :].ravel(order="F"))
            vals.append(cs.vec(nz))
        if len(gen):
            Jg = cs.jacobian(g_gen, x)
            r, c = Jg.sparsity().get_triplet()
            rows.append(gen[np.array(r, int)])
            cols.append(np.array(c, int))
            vals.append(Jg.nz[:] if Jg.nnz() else cs.MX(0, 1))
        jac = _assemble(ng, nx, rows, cols, vals, duplicates=False)
        # casadi's signature has g first; IPOPT's Jacobian callback discards it, so it is a
        # structural zero here rather than a second evaluation of every row (0.4 ms a call)
        jac_g = cs.Function("nlp_jac_g", [x, p], [cs.MX(ng, 1), jac], ["x", "p"], ["g", "jac_g_x"])
        # ---- Hessian of the Lagrangian (upper triangle)
        lam_f, lam_g = cs.MX.sym("lam_f"), cs.MX.sym("lam_g", ng)
        rows, cols, vals = [], [], []
        for pc in self.pieces:
            m = pc.index.shape[1]
            if not len(pc.hess_rc[0]) or not m:
                continue
            lam = cs.reshape(lam_g[pc.rows.ravel(order="F").tolist()], pc.rows.shape[0], m)
            nz = fns[pc.name][1].map(m).call([pc.z_mx, p, cs.DM(pc.consts), lam, lam_f])[0]
            hr, hc = pc.hess_rc
            rows.append(pc.index[hr, :].ravel(order="F"))
            cols.append(pc.index[hc, :].ravel(order="F"))
            vals.append(cs.vec(nz))
        lag = lam_f * self.generic_objective
        if len(gen):
            lag = lag + cs.dot(lam_g[gen.tolist()], g_gen)
        Hg = cs.triu(cs.hessian(lag, x)[0])
        if Hg.nnz():
            r, c = Hg.sparsity().get_triplet()
            rows.append(np.array(r, int))
            cols.append(np.array(c, int))
            vals.append(Hg.nz[:])
        hess = _assemble(nx, nx, rows, cols, vals, duplicates=True)
        hess_lag = cs.Function("nlp_hess_l", [x, p, lam_f, lam_g], [hess],
                               ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
        return {"grad_f": grad_f, "jac_g": jac_g, "hess_lag": hess_lag}


def _derivatives(fn, z, p, c, rows, objective, index, m):
    """A piece's Jacobian, gradient and Hessian functions with their local nonzeros, from the
    disk cache (derivcache.py) or derived here (and then stored): jac, grad, hess, (jr, jc),
    (hr, hc) of the whole Hessian, ``keep`` (its upper triangle in the NLP's variable order,
    which ``hess`` returns) and the key of the four functions."""
    k = derivcache.key(fn)
    lam, sigma = cs.SX.sym("lam", rows.shape[0]), cs.SX.sym("sigma")
    for trusted in (True, False):               # the second time, everything derived here
        entry = derivcache.load(k) if trusted else None
        jac = grad = H = None
        if entry is not None:
            jac, grad = derivcache.function(entry["jac"]), derivcache.function(entry["grad"])
        changed = jac is None or grad is None
        if changed:
            J = cs.jacobian(rows, z)
            jr, jc = (np.array(v, int) for v in J.sparsity().get_triplet())
            jac = cs.Function(f"{fn.name()}_jac", [z, p, c],
                              [cs.vertcat(*J.nonzeros()) if J.nnz() else cs.SX(0, 1)], CSE)
            grad = cs.Function(f"{fn.name()}_grad", [z, p, c], [cs.gradient(objective, z)], CSE)
            H = cs.hessian(cs.dot(lam, rows) + sigma * objective, z)[0]
            hr, hc = (np.array(v, int) for v in H.sparsity().get_triplet())
            entry = {"jac": jac.serialize(), "grad": grad.serialize(), "jr": jr, "jc": jc, "hr": hr, "hc": hc,
                     "hess": {}}
        jr, jc, hr, hc = (np.asarray(entry[name], int) for name in ("jr", "jc", "hr", "hc"))
        n_z = index.shape[0]
        if trusted and (any(len(v) and (v.min() < 0 or v.max() >= n_z) for v in (jc, hr, hc))
                        or jac.nnz_out(0) != len(jr) or jac.nnz_in(0) != n_z or len(hr) != len(hc)):
            derivcache.path(k).unlink(missing_ok=True)          # an entry not of this function
            continue
        sel = index[hr, :] <= index[hc, :]
        keep = sel[:, 0] if m else np.zeros(len(hr), bool)
        if not np.all(sel == keep[:, None]):
            if trusted:
                derivcache.path(k).unlink(missing_ok=True)
                continue
            raise AssertionError(f"piece {fn.name()}: variable order differs between instances")
        chosen = derivcache.selection(keep)
        hess = derivcache.function(entry["hess"][chosen]) if chosen in entry["hess"] else None
        if hess is not None and hess.nnz_out(0) != int(keep.sum()):
            derivcache.path(k).unlink(missing_ok=True)          # an entry not of this function
            continue
        if hess is None:
            if H is None:
                H = cs.hessian(cs.dot(lam, rows) + sigma * objective, z)[0]
                if not all(np.array_equal(a, np.array(b, int)) for a, b in zip((hr, hc), H.sparsity().get_triplet())):
                    derivcache.path(k).unlink(missing_ok=True)  # an entry not of this function
                    continue
            hnz = H.nonzeros()
            hess = cs.Function(f"{fn.name()}_hess", [z, p, c, lam, sigma],
                               [cs.vertcat(*[hnz[i] for i in np.flatnonzero(keep)]) if keep.any() else cs.SX(0, 1)],
                               CSE)
            entry["hess"][chosen] = hess.serialize()
            changed = True
        if changed:
            derivcache.store(k, entry)
        return jac, grad, hess, (jr, jc), (hr, hc), keep, f"{k}:{chosen}"
    raise AssertionError(f"piece {fn.name()}: its derivatives could not be made")     # pragma: no cover


def _assemble(nrow, ncol, rows, cols, vals, duplicates: bool):
    """Sparse MX matrix from triplets with MX values (summing duplicates if allowed)."""
    if not rows:
        return cs.MX(nrow, ncol)
    r = np.concatenate(rows).astype(np.int64)
    c = np.concatenate(cols).astype(np.int64)
    v = cs.vertcat(*vals)
    lin = c * nrow + r
    uniq, pos = np.unique(lin, return_inverse=True)
    sp = cs.Sparsity.triplet(nrow, ncol, (uniq % nrow).tolist(), (uniq // nrow).tolist())
    if len(uniq) == len(lin):
        order = np.argsort(lin, kind="stable")
        nz = v[order.tolist()]
    else:
        if not duplicates:
            raise AssertionError("an entry of the Jacobian is written twice")
        A = cs.DM(cs.Sparsity.triplet(len(uniq), len(lin), pos.tolist(), list(range(len(lin)))), 1.0)
        nz = cs.mtimes(A, v)
    return cs.MX(sp, nz)
