"""Safe parsing of closed-form expressions into CasADi expressions.

Gaits in the paper's notation (``pi/4*(1 - sin(t) - 2*sin(t)^2)``) and robot geometry in
problem files are strings. They are parsed with :mod:`ast` and translated node by node;
nothing is ever passed to ``eval``. Only numbers, the names given by the caller, ``pi``
and ``e``, the arithmetic operators and a small set of functions are allowed; ``^`` means power and binds like ``**``. Anything else is an :class:`~snakeplan.errors.InputError`
that lists what is allowed.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Mapping

import casadi as ca

from .errors import InputError

#: Functions an expression may call, by name.
FUNCTIONS = {
    "sin": ca.sin,
    "cos": ca.cos,
    "tan": ca.tan,
    "sqrt": ca.sqrt,
    "exp": ca.exp,
    "log": ca.log,
    "atan": ca.atan,
    "atan2": ca.atan2,
    "asin": ca.asin,
    "acos": ca.acos,
    "sinh": ca.sinh,
    "cosh": ca.cosh,
    "tanh": ca.tanh,
    "abs": ca.fabs,
}

#: Constants every expression may use.
CONSTANTS = {"pi": math.pi, "e": math.e}

_BINOPS = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}


def parse_expression(text: str, names: Mapping[str, object], *, what: str = "expression"):
    """Translate ``text`` into a CasADi expression.

    Parameters
    ----------
    text : str
        The expression, e.g. ``"pi/4*(2*sin(t) + 1)"``.
    names : mapping of str to casadi.SX or float
        The variables and parameters the expression may use (e.g. ``{"t": t}``).
    what : str
        How to call the expression in error messages.

    Returns
    -------
    casadi.SX or float
        The expression (a float when it uses no symbol).

    Raises
    ------
    InputError
        On a syntax error, an unknown name or function, or a disallowed construct.
    """
    if not isinstance(text, str):
        raise InputError(f"{what} must be a string, got {type(text).__name__}")
    # "^" is a power, as in the paper's notation; it must bind like "**" (tighter than
    # "*" and unary minus), so it is rewritten before parsing rather than mapped from XOR.
    source = text.strip().replace("^", "**")
    if not source:
        raise InputError(f"{what} is empty")
    try:
        tree = ast.parse(source, mode="eval")
    except SyntaxError as exc:
        raise InputError(f"{what} {text!r} is not a valid expression: {exc.msg}") from None
    allowed = dict(CONSTANTS)
    allowed.update(names)

    def fail(reason: str):
        names_list = ", ".join(sorted(allowed))
        funcs = ", ".join(sorted(FUNCTIONS))
        return InputError(
            f"{what} {text!r}: {reason}; allowed names: {names_list}; allowed functions: {funcs}"
        )

    def walk(node):
        if isinstance(node, ast.Expression):
            return walk(node.body)
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise fail(f"constant {node.value!r} is not a number")
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id not in allowed:
                raise fail(f"unknown name {node.id!r}")
            return allowed[node.id]
        if isinstance(node, ast.BinOp):
            op = _BINOPS.get(type(node.op))
            if op is None:
                raise fail(f"operator {type(node.op).__name__} is not allowed")
            return op(walk(node.left), walk(node.right))
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return -walk(node.operand)
            if isinstance(node.op, ast.UAdd):
                return walk(node.operand)
            raise fail(f"operator {type(node.op).__name__} is not allowed")
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
                name = getattr(node.func, "id", ast.dump(node.func))
                raise fail(f"unknown function {name!r}")
            if node.keywords:
                raise fail("keyword arguments are not allowed")
            args = [walk(a) for a in node.args]
            expected = 2 if node.func.id == "atan2" else 1
            if len(args) != expected:
                raise fail(f"{node.func.id} takes {expected} argument(s), got {len(args)}")
            return FUNCTIONS[node.func.id](*args)
        raise fail(f"{type(node).__name__} is not allowed")

    return walk(tree)


def constant(text: str) -> float:
    """The value of a constant expression such as ``"pi/4"`` or ``"-0.5"`` (same grammar)."""
    t = ca.SX.sym("t")
    expr = parse_expression(text, {"t": t}, what="number")
    if ca.depends_on(ca.SX(expr), t):
        raise InputError(f"{text!r} is not a constant")
    return float(ca.evalf(ca.SX(expr)))
