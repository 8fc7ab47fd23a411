"""The built-in gaits: the paper's Table 1 closed-form gaits, exactly as printed.

:data:`TABLE1` holds the expressions; :func:`table1` makes one of them an
:class:`~snakeplan.gaits.expression.ExpressionGait`, and :func:`names` and :func:`get` list
and look up the built-in gaits by name (``"table1-<key>"``).
"""

from __future__ import annotations

import math

from ..errors import unknown_name
from .base import Gait
from .expression import ExpressionGait


#: The paper's Table 1 closed-form gaits, exactly as printed (t in [0, 2 pi]).
#: Keys are "<family>-<row>"; the purely kinematic column holds polygons, not formulas.
TABLE1: dict[str, tuple[str, str]] = {
    "dynamic-1": ("pi/4*(1 - sin(t) - 2*sin(t)^2)", "pi/4*(1 + sin(t) - 2*sin(t)^2)"),
    "dynamic-2": ("pi/10*(2*sin(3*t) - 5)", "pi/6*(sin(t) - 3)"),
    "dynamic-3": ("pi/4*(2*sin(t) + 1)", "pi/4*(2*sin(t) - 1)"),
    "kinodynamic-1": ("-1/sqrt(2)*(pi/2*sin(t) + pi/4*cos(t))", "1/sqrt(2)*(-pi/2*sin(t) + pi/4*cos(t))"),
    "kinodynamic-2": ("1/sqrt(2)*(pi/2*sin(2*t) + pi/4*sin(t))", "-1/sqrt(2)*(pi/2*sin(2*t) - pi/4*sin(t))"),
    "kinodynamic-3": ("1/sqrt(2)*(pi/3*sin(2*t) + pi/3*sin(t))", "1/sqrt(2)*(-pi/3*sin(2*t) + pi/3*sin(t))"),
}


def table1(key: str) -> ExpressionGait:
    """Return a Table 1 gait by key (``"dynamic-1"``) or full name (``"table1-dynamic-1"``).

    The gait is made from :data:`TABLE1` with the period 2 pi s and the name
    ``"table1-<key>"``.

    Parameters
    ----------
    key : str
        A key of :data:`TABLE1`, with or without the prefix ``table1-``.

    Returns
    -------
    ExpressionGait
        The gait, exactly as printed in the paper.

    Raises
    ------
    InputError
        An unknown key; the message lists the valid names.
    """
    k = key.removeprefix("table1-")
    if k not in TABLE1:
        raise unknown_name("Table 1 gait", key, [f"table1-{n}" for n in TABLE1])
    return ExpressionGait(TABLE1[k], 2 * math.pi, name=f"table1-{k}")


def names() -> list[str]:
    """Return the names of the built-in gaits.

    The built-in gaits are the paper's Table 1 gaits, named ``"table1-<key>"``.

    Returns
    -------
    list of str
        The names, in the order of :data:`TABLE1`.
    """
    return [f"table1-{k}" for k in TABLE1]


def get(name: str) -> Gait:
    """Return a built-in gait by name; unknown names list the valid ones.

    Parameters
    ----------
    name : str
        One of :func:`names`.

    Returns
    -------
    Gait
        The gait.

    Raises
    ------
    InputError
        An unknown name; the message lists the valid ones.
    """
    if name not in names():
        raise unknown_name("gait", name, names())
    return table1(name)
