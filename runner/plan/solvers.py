"""Solvers as data: explicit Runge-Kutta methods are Butcher tables; an embedded pair adds error weights.

Fixed-step methods take the table's (A, b, c); variable-step ones also use ``b_err`` (b - b_hat) and ``order``
(the lower order of the pair, for step-size control)."""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction as F

from quadflow.blocks.core.errors import ParameterError


@dataclass(frozen=True)
class ButcherTable:
    name: str
    a: tuple[tuple, ...]     # strictly lower-triangular rows
    b: tuple
    c: tuple
    order: int
    b_err: tuple | None = None   # b - b_hat for embedded pairs (variable step)
    doc: str = ""

    @property
    def stages(self) -> int:
        return len(self.b)

    @property
    def adaptive(self) -> bool:
        return self.b_err is not None


def _table(name, a, b, c, order, b_hat=None, doc=""):
    b_err = tuple(F(x) - F(y) for x, y in zip(b, b_hat)) if b_hat is not None else None
    return ButcherTable(name, tuple(tuple(F(v) for v in row) for row in a), tuple(F(v) for v in b),
                        tuple(F(v) for v in c), order, b_err, doc)


SOLVERS = {t.name: t for t in [
    _table("euler", [[]], [1], [0], 1, doc="forward Euler, order 1"),
    _table("heun", [[], [1]], [F(1, 2), F(1, 2)], [0, 1], 2, doc="Heun's method (explicit trapezoid), order 2"),
    _table("midpoint", [[], [F(1, 2)]], [0, 1], [0, F(1, 2)], 2, doc="explicit midpoint, order 2"),
    _table("ralston", [[], [F(2, 3)]], [F(1, 4), F(3, 4)], [0, F(2, 3)], 2, doc="Ralston's method, order 2"),
    _table("rk3", [[], [F(1, 2)], [-1, 2]], [F(1, 6), F(2, 3), F(1, 6)], [0, F(1, 2), 1], 3,
           doc="Kutta's third-order method"),
    _table("rk4", [[], [F(1, 2)], [0, F(1, 2)], [0, 0, 1]], [F(1, 6), F(1, 3), F(1, 3), F(1, 6)],
           [0, F(1, 2), F(1, 2), 1], 4, doc="classical Runge-Kutta, order 4"),
    _table("rk38", [[], [F(1, 3)], [F(-1, 3), 1], [1, -1, 1]], [F(1, 8), F(3, 8), F(3, 8), F(1, 8)],
           [0, F(1, 3), F(2, 3), 1], 4, doc="Kutta's 3/8 rule, order 4"),
    _table("bs23", [[], [F(1, 2)], [0, F(3, 4)], [F(2, 9), F(1, 3), F(4, 9)]],
           [F(2, 9), F(1, 3), F(4, 9), 0], [0, F(1, 2), F(3, 4), 1], 2,
           b_hat=[F(7, 24), F(1, 4), F(1, 3), F(1, 8)], doc="Bogacki-Shampine 3(2), variable step (ode23)"),
    _table("dopri5",
           [[], [F(1, 5)], [F(3, 40), F(9, 40)], [F(44, 45), F(-56, 15), F(32, 9)],
            [F(19372, 6561), F(-25360, 2187), F(64448, 6561), F(-212, 729)],
            [F(9017, 3168), F(-355, 33), F(46732, 5247), F(49, 176), F(-5103, 18656)],
            [F(35, 384), 0, F(500, 1113), F(125, 192), F(-2187, 6784), F(11, 84)]],
           [F(35, 384), 0, F(500, 1113), F(125, 192), F(-2187, 6784), F(11, 84), 0],
           [0, F(1, 5), F(3, 10), F(4, 5), F(8, 9), 1, 1], 4,
           b_hat=[F(5179, 57600), 0, F(7571, 16695), F(393, 640), F(-92097, 339200), F(187, 2100), F(1, 40)],
           doc="Dormand-Prince 5(4), variable step with error control (ode45)"),
]}
ALIASES = {"ode45": "dopri5", "dp45": "dopri5", "ode23": "bs23", "rk45": "dopri5"}


def get_solver(name: str) -> ButcherTable:
    key = ALIASES.get(name.lower(), name.lower())
    if key not in SOLVERS:
        raise ParameterError(f"solver.method: unknown method '{name}'; expected one of "
                             f"{', '.join(list(SOLVERS) + list(ALIASES))}")
    return SOLVERS[key]
