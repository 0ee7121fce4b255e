"""A small NLP container over CasADi SX: named variable sets with bounds and initial
values, named parameters, constraint families and costs; compiled once into an nlpsol."""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np


@dataclass
class Block:
    """A contiguous slice of the decision vector, parameter vector or constraint vector."""

    name: str
    start: int
    size: int

    @property
    def slice(self) -> slice:
        return slice(self.start, self.start + self.size)


@dataclass
class NlpBuilder:
    x: list = field(default_factory=list)
    lbx: list = field(default_factory=list)
    ubx: list = field(default_factory=list)
    p: list = field(default_factory=list)
    g: list = field(default_factory=list)
    lbg: list = field(default_factory=list)
    ubg: list = field(default_factory=list)
    costs: dict = field(default_factory=dict)
    cost_terms: dict = field(default_factory=dict)  # the addends of each cost, as added
    variables: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    constraints: dict = field(default_factory=dict)
    _nx: int = 0
    _np: int = 0
    _ng: int = 0

    def variable(self, name: str, shape: tuple[int, ...], lb=-np.inf, ub=np.inf) -> ca.SX:
        """A variable set of ``shape`` (rows, cols), column-major in the decision vector."""
        rows, cols = (shape[0], 1) if len(shape) == 1 else shape
        sym = ca.SX.sym(name, rows, cols)
        n = rows * cols
        self.x.append(ca.vec(sym))
        self.lbx.append(np.broadcast_to(np.asarray(lb, dtype=float), (n,)).copy())
        self.ubx.append(np.broadcast_to(np.asarray(ub, dtype=float), (n,)).copy())
        self.variables[name] = Block(name, self._nx, n)
        self._nx += n
        return sym

    def parameter(self, name: str, shape: tuple[int, ...]) -> ca.SX:
        rows, cols = (shape[0], 1) if len(shape) == 1 else shape
        sym = ca.SX.sym(name, rows, cols)
        self.p.append(ca.vec(sym))
        self.parameters[name] = Block(name, self._np, rows * cols)
        self._np += rows * cols
        return sym

    def constrain(self, family: str, expr: ca.SX, lb, ub) -> None:
        """Add rows ``lb <= expr <= ub`` to the constraint family ``family``."""
        expr = ca.vec(expr)
        n = expr.numel()
        if n == 0:
            return
        self.g.append(expr)
        self.lbg.append(np.broadcast_to(np.asarray(lb, dtype=float), (n,)).copy())
        self.ubg.append(np.broadcast_to(np.asarray(ub, dtype=float), (n,)).copy())
        self.constraints.setdefault(family, []).append(Block(family, self._ng, n))
        self._ng += n

    def add_cost(self, name: str, expr: ca.SX) -> None:
        """Add ``expr`` to the cost ``name``. Adding a cost term by term (one per interval)
        keeps it separable by stage (:mod:`lgrhp_planner.to.stages`)."""
        self.costs[name] = self.costs.get(name, 0) + expr
        self.cost_terms.setdefault(name, []).append(expr)

    @property
    def num_variables(self) -> int:
        return self._nx

    @property
    def num_constraints(self) -> int:
        return self._ng

    @property
    def num_parameters(self) -> int:
        return self._np

    def vectors(self):
        x = ca.vertcat(*self.x)
        p = ca.vertcat(*self.p)
        g = ca.vertcat(*self.g) if self.g else ca.SX(0, 1)
        f = sum(self.costs.values()) if self.costs else ca.SX(0)
        return x, p, g, f

    def bounds(self):
        return (np.concatenate(self.lbx), np.concatenate(self.ubx),
                np.concatenate(self.lbg), np.concatenate(self.ubg))

    def family_rows(self, family: str) -> np.ndarray:
        return np.concatenate([np.arange(b.start, b.start + b.size) for b in self.constraints.get(family, [])]).astype(int)
