"""Named blocks of the NLP decision vector and of its constraint vector.

One object owns, per named block, the symbols, bounds, scaling and initial
guess, so no code does index arithmetic on the flat vector::

    lay = Layout()
    Q = lay.add("stance.q", 7, 41, lb=..., ub=..., guess=..., scale=1.0)
    ...
    x = lay.vector()            # flat MX (or SX with Layout(cs.SX))
    lay.view(x_opt, "stance.q") # the 7×41 numpy block, unscaled

``Parameters`` does the same for the NLP's parameter vector p (values that
can change between solves of one built NLP: step length and period, friction,
weights)."""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as cs
import numpy as np


@dataclass
class Block:
    name: str
    shape: tuple[int, int]
    offset: int
    scale: float


@dataclass
class Layout:
    kind: type = cs.MX                            # casadi symbol type of the decision variables
    blocks: dict[str, Block] = field(default_factory=dict)
    _sym: list = field(default_factory=list)
    _lb: list = field(default_factory=list)
    _ub: list = field(default_factory=list)
    _x0: list = field(default_factory=list)
    size: int = 0

    def add(self, name: str, rows: int, cols: int = 1, lb=-np.inf, ub=np.inf, guess=0.0,
            scale: float = 1.0):
        """A new rows×cols block; returns the *unscaled* expression (scale · symbol).

        Bounds and guess are in physical units and broadcast over columns when
        given per row."""
        sym = self.kind.sym(name, rows * cols)        # a column: a valid NLP input for MX too
        def full(v):
            a = np.asarray(v, float)
            if a.ndim == 1 and a.size == rows and cols != rows:
                a = a[:, None]
            return np.broadcast_to(a, (rows, cols)).astype(float)
        self.blocks[name] = Block(name, (rows, cols), self.size, scale)
        self._sym.append(sym)
        self._lb.append(full(lb).ravel(order="F") / scale)
        self._ub.append(full(ub).ravel(order="F") / scale)
        self._x0.append(full(guess).ravel(order="F") / scale)
        self.size += rows * cols
        return scale * cs.reshape(sym, rows, cols)

    def vector(self):
        return cs.vertcat(*self._sym)

    @property
    def lb(self) -> np.ndarray:
        return np.concatenate(self._lb)

    @property
    def ub(self) -> np.ndarray:
        return np.concatenate(self._ub)

    @property
    def guess(self) -> np.ndarray:
        return np.concatenate(self._x0)

    def view(self, x: np.ndarray, name: str) -> np.ndarray:
        b = self.blocks[name]
        n = b.shape[0] * b.shape[1]
        return b.scale * np.asarray(x, float).ravel()[b.offset:b.offset + n].reshape(b.shape, order="F")


@dataclass
class Parameters:
    """Named NLP parameters: ``add`` returns the symbol, ``vector`` the flat p and
    ``values(problem)`` its numbers for a problem (each name's getter)."""

    kind: type = cs.MX
    getters: dict = field(default_factory=dict)   # name → (rows, problem → values)
    _sym: list = field(default_factory=list)

    def add(self, name: str, rows: int, getter):
        sym = self.kind.sym(name, rows)
        self.getters[name] = (rows, getter)
        self._sym.append(sym)
        return sym

    def vector(self):
        return cs.vertcat(*self._sym) if self._sym else self.kind(0, 1)

    def values(self, problem) -> np.ndarray:
        out = [np.broadcast_to(np.asarray(get(problem), float), (rows,)) for rows, get in self.getters.values()]
        return np.concatenate(out) if out else np.zeros(0)


@dataclass
class Constraints:
    """Named groups of constraints g with lbg ≤ g ≤ ubg."""

    groups: list = field(default_factory=list)   # (name, start, stop)
    _g: list = field(default_factory=list)
    _lb: list = field(default_factory=list)
    _ub: list = field(default_factory=list)
    size: int = 0

    def add(self, name: str, expr, lb=0.0, ub=0.0) -> None:
        e = cs.vec(expr if isinstance(expr, (cs.SX, cs.MX)) else cs.DM(expr))
        n = e.shape[0]
        if n == 0:
            return
        self.groups.append((name, self.size, self.size + n))
        self._g.append(e)
        self._lb.append(np.broadcast_to(np.asarray(lb, float), (n,)).copy())
        self._ub.append(np.broadcast_to(np.asarray(ub, float), (n,)).copy())
        self.size += n

    def vector(self):
        return cs.vertcat(*self._g)

    @property
    def lb(self) -> np.ndarray:
        return np.concatenate(self._lb)

    @property
    def ub(self) -> np.ndarray:
        return np.concatenate(self._ub)

    def worst(self, g: np.ndarray) -> tuple[str, float]:
        """Name and size of the largest violation of g's bounds."""
        g = np.asarray(g, float).ravel()
        viol = np.maximum(self.lb - g, 0) + np.maximum(g - self.ub, 0)
        name, worst = "none", 0.0
        for gname, a, b in self.groups:
            v = float(viol[a:b].max()) if b > a else 0.0
            if v > worst:
                name, worst = gname, v
        return name, worst
