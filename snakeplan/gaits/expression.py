"""Expression gaits: one closed-form expression in ``t`` per base variable.

:class:`ExpressionGait` parses the expressions of the paper's notation safely
(:mod:`snakeplan.expressions`) into CasADi and checks that the curve closes when the gait is
made; the paper's Table 1 gaits (:mod:`snakeplan.gaits.builtin`) are of this form.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import casadi as ca

from ..errors import InputError
from ..expressions import parse_expression
from .base import Gait, _check_period


class ExpressionGait(Gait):
    """A gait given by one closed-form expression in ``t`` per base variable.

    The expressions are parsed safely (:func:`snakeplan.expressions.parse_expression`) and
    the curve is checked to close when the gait is made.

    Parameters
    ----------
    expressions : sequence of str
        E.g. ``["pi/4*(2*sin(t) + 1)", "pi/4*(2*sin(t) - 1)"]``; allowed: numbers, ``t``,
        ``pi``, the names in ``params`` and the functions of :mod:`snakeplan.expressions`.
    period : float
        T (s), > 0.
    name : str
        The gait's name.
    params : mapping of str to float, optional
        Extra named constants.

    Attributes
    ----------
    expressions : tuple of str
        The expressions as given, one per base variable (rad).
    params : dict of str to float
        The extra named constants.

    Raises
    ------
    InputError
        ``expressions`` is a string or empty, the period is not a finite number > 0, or an
        expression does not parse.
    GaitNotClosedError
        The curve does not close over the period (within CLOSURE_TOL).
    """

    def __init__(self, expressions: Sequence[str], period: float = 2 * math.pi, name: str = "expression",
                 params: Mapping[str, float] | None = None):
        if isinstance(expressions, str) or len(expressions) < 1:
            raise InputError("an expression gait needs one expression per base variable")
        self.expressions = tuple(expressions)
        self.period = _check_period(period)
        self.name = name
        self.params = dict(params or {})
        self._t = ca.SX.sym("t")
        names = {"t": self._t, **{k: float(v) for k, v in self.params.items()}}
        self._exprs = [
            ca.SX(parse_expression(e, names, what=f"gait {name!r} component {i + 1}"))
            for i, e in enumerate(self.expressions)
        ]
        self.check_closed()

    def expression(self, t):
        """Return r(t) as a CasADi SX column (m, 1): the parsed expressions at ``t``.

        Parameters
        ----------
        t : casadi.SX
            Scalar symbol of time (s).

        Returns
        -------
        casadi.SX
            r(t), shape (m, 1) (rad).
        """
        return ca.substitute(ca.vertcat(*self._exprs), self._t, t)
