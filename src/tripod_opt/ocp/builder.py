"""The NLP's pieces as `GaitOcp` collects them: named variables, parameters and rows, and the relaxation protocol.

Variables are named scaled matrices, one CasADi symbol each (never a flat vector unpacked by stride); rows come
with their bounds; parameters are the numbers a study may change without rebuilding the solver.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import casadi as ca
import numpy as np

from tripod_opt.ocp.constraints import ConstraintBlock


@dataclass
class Variables:
    """Decision variables as named scaled matrices, collected in order (CasADi MX or SX symbols)."""

    kind: type = ca.MX
    syms: list = field(default_factory=list)
    lower: list = field(default_factory=list)
    upper: list = field(default_factory=list)
    init: list = field(default_factory=list)

    def add(self, name: str, shape: tuple[int, int], lower, upper, init) -> ca.MX:
        sym = self.kind.sym(name, *shape)
        for store, value in ((self.lower, lower), (self.upper, upper), (self.init, init)):
            store.append(np.broadcast_to(np.asarray(value, dtype=float), shape).ravel(order="F"))
        self.syms.append(sym)
        return sym

    def vector(self) -> ca.MX:
        return ca.vertcat(*[ca.vec(s) for s in self.syms])

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return np.concatenate(self.lower), np.concatenate(self.upper), np.concatenate(self.init)


@dataclass
class Parameters:
    """NLP parameters: numbers a study may change without rebuilding the solver (weights, margins, scale)."""

    kind: type = ca.MX
    names: list = field(default_factory=list)
    syms: list = field(default_factory=list)
    values: list = field(default_factory=list)

    def add(self, name: str, value: float):
        sym = self.kind.sym(name)
        self.names.append(name)
        self.syms.append(sym)
        self.values.append(float(value))
        return sym

    def vector(self):
        return ca.vertcat(*self.syms) if self.syms else self.kind(0, 1)

    def array(self) -> np.ndarray:
        return np.array(self.values, dtype=float)


@dataclass
class Rows:
    """Constraint rows (scaled) and their bounds, collected in order."""

    expr: list = field(default_factory=list)
    lower: list = field(default_factory=list)
    upper: list = field(default_factory=list)

    def add(self, expr, lower, upper) -> None:
        self.expr.append(expr)
        self.lower.append(np.asarray(lower, dtype=float))
        self.upper.append(np.asarray(upper, dtype=float))

    @property
    def size(self) -> int:
        """Rows collected so far."""
        return sum(lower.size for lower in self.lower)


class Relaxation(Protocol):
    """Turns a block's scaled rows into relaxed rows (elastic diagnosis); `objective` then adds its penalty.
    `starts` lists (variable, expression) pairs: the variable starts at the expression's value at the initial
    guess (the slacks at the violation they relax)."""

    starts: list

    def relax(self, block: ConstraintBlock, row: ca.MX, lower: np.ndarray, upper: np.ndarray,
              variables: Variables, rows: Rows) -> None: ...

    def objective(self, f: ca.MX) -> ca.MX: ...
