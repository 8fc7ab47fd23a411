"""Safe parsing of closed-form expressions into CasADi expressions.

Gaits in the paper's notation (``pi/4*(1 - sin(t) - 2*sin(t)^2)``) and robot geometry in
problem files are strings. They are parsed with :mod:`ast` and translated node by node;
nothing is ever passed to ``eval``. Only numbers, the names given by the caller, ``pi``
and ``e``, the arithmetic operators and a small set of functions are allowed; ``^`` means
power and binds like ``**``. Anything else is an :class:`~snakeplan.errors.InputError`
that lists what is allowed.

The text is untrusted (a problem file, a flag), so the parser refuses it, with one line that
names the bound or the cause, before it can exhaust the stack, memory or float range:

* more than :data:`~snakeplan.bounds.MAX_EXPRESSION_CHARS` characters (checked before
  parsing), more than :data:`~snakeplan.bounds.MAX_EXPRESSION_DEPTH` levels of nesting or
  more than :data:`~snakeplan.bounds.MAX_EXPRESSION_NODES` nodes (measured without
  recursion before the translation starts);
* arithmetic on constants that overflows, divides by zero, leaves the reals or gives an
  infinity or a NaN (``9**9**9``, ``1/0``, ``(-8)^0.5``, ``log(0)``), and integer
  literals too large for a float;
* a character that is not ASCII. Python's parser reads an identifier in its NFKC form, so the
  fullwidth ``Ｌ`` would silently mean the parameter ``L``; names are ASCII identifiers, and
  the names a caller gives are matched in their NFKC form (two that normalise alike clash).

Messages show a value with :func:`snakeplan.errors.shown`: cut to one short line, whatever
the value holds (a million entries, an integer of a million digits).

Depth counts nesting as a reader sees it: a chain ``a + b - c + ...`` (or ``a * b / c ...``)
is one level however long, so long sums are limited by the node bound only; the
translation walks such a chain in a loop, so its recursion never goes deeper than the
measured depth.
"""

from __future__ import annotations

import ast
import math
import unicodedata
from collections.abc import Mapping

import casadi as ca

from .bounds import MAX_EXPRESSION_CHARS, MAX_EXPRESSION_DEPTH, MAX_EXPRESSION_NODES
from .errors import InputError, shown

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

#: Python's left-associative binary operators by precedence level: a chain of one level
#: (``a + b - c``) is flat, for the depth bound and for the translation's loop. ``**`` is
#: right-associative and nests.
_CHAIN_LEVEL = {
    ast.Add: 0, ast.Sub: 0,
    ast.Mult: 1, ast.Div: 1, ast.FloorDiv: 1, ast.Mod: 1, ast.MatMult: 1,
    ast.LShift: 2, ast.RShift: 2,
    ast.BitAnd: 3, ast.BitXor: 4, ast.BitOr: 5,
}

#: AST nodes that are not nodes of the expression (operator tokens, load contexts).
_NOT_COUNTED = (ast.expr_context, ast.operator, ast.unaryop, ast.cmpop, ast.boolop)


def _quoted(name: str) -> str:
    """``repr(name)``, cut to 40 characters (an unknown name may be thousands long)."""
    return repr(name if len(name) <= 40 else name[:37] + "...")


def _level(node) -> int | None:
    """Return the precedence level of a left-associative BinOp, else None."""
    return _CHAIN_LEVEL.get(type(node.op)) if isinstance(node, ast.BinOp) else None


def _measure(tree) -> tuple[int, int]:
    """Depth and node count of ``tree``, iteratively (an untrusted tree may be deep).

    The left operand of a chain link of the same precedence level stays at its parent's
    depth, so ``a + b + c`` has depth 2 (the sum and its operands), like ``a + b``.
    """
    depth = nodes = 0
    stack = [(tree, 1)]
    while stack:
        node, d = stack.pop()
        nodes += 1
        depth = max(depth, d)
        if nodes > MAX_EXPRESSION_NODES or depth > MAX_EXPRESSION_DEPTH:
            break  # refused anyway: stop before walking the rest of a huge tree
        level = _level(node)
        for child in ast.iter_child_nodes(node):
            if isinstance(child, _NOT_COUNTED):
                continue
            flat = level is not None and child is node.left and _level(child) == level
            stack.append((child, d if flat else d + 1))
    return depth, nodes


def _chain(node):
    """Return ``(first, [(link, op, operand), ...])`` of a left-associative chain ``first op operand ...``.

    The links are collected in a loop (a chain may have thousands of links); ``link`` is the
    BinOp that ends with ``operand`` (its source is the chain up to there).
    """
    level, links = _level(node), []
    while _level(node) == level:
        links.append((node, node.op, node.right))
        node = node.left
    links.reverse()
    return node, links


def _non_ascii(source: str) -> str:
    """Why an expression text with a non-ASCII character is refused (the first one)."""
    i = next(k for k, ch in enumerate(source) if not ch.isascii())
    ch = source[i]
    if ("_" + ch).isidentifier():  # a letter or digit of a name
        start, end = i, i + 1
        while start > 0 and ("_" + source[start - 1]).isidentifier():
            start -= 1
        while end < len(source) and ("_" + source[end]).isidentifier():
            end += 1
        word = source[start:end]
        nfkc = unicodedata.normalize("NFKC", word)
        read = f" (Python would read it as {_quoted(nfkc)})" if nfkc != word and nfkc.isascii() else ""
        return f"the name {_quoted(word)} is not ASCII{read}; names must be ASCII identifiers"
    return f"the character {ch!r} (U+{ord(ch):04X}) at offset {i} is not ASCII; an expression is ASCII text"


def _normalised(names: Mapping[str, object], what: str) -> dict:
    """Return the caller's names keyed by their NFKC form, as Python's parser reads identifiers.

    Two names of one form are an InputError (an expression could not tell them apart).
    """
    out, seen = {}, {}
    for name, value in names.items():
        key = unicodedata.normalize("NFKC", name) if isinstance(name, str) else name
        if key in seen:
            raise InputError(f"{what}: the names {_quoted(seen[key])} and {_quoted(name)} are the same name "
                             "after Unicode normalisation (NFKC); names must be ASCII identifiers")
        seen[key] = name
        out[key] = value
    return out


def parse_expression(text: str, names: Mapping[str, object], *, what: str = "expression"):
    """Translate ``text`` into a CasADi expression.

    The text is parsed with :mod:`ast` and translated node by node, within the bounds and
    rules of the module docstring; ``^`` is rewritten to ``**`` before parsing, so that it
    binds like a power.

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
        On a syntax error, an unknown name or function, a disallowed construct, a text
        beyond the bounds of :mod:`snakeplan.bounds`, or arithmetic on constants that does
        not give a finite real number. Nothing else escapes, whatever the text.
    """
    if not isinstance(text, str):
        raise InputError(f"{what} must be a string, got {type(text).__name__}")
    quoted = shown(text)
    if len(text) > MAX_EXPRESSION_CHARS:
        raise InputError(f"{what} {quoted} is longer than {MAX_EXPRESSION_CHARS} characters "
                         "(snakeplan's bound on an expression)")
    # "^" is a power, as in the paper's notation; it must bind like "**" (tighter than
    # "*" and unary minus), so it is rewritten before parsing rather than mapped from XOR.
    source = text.strip().replace("^", "**")
    if not source:
        raise InputError(f"{what} is empty")
    if not source.isascii():
        raise InputError(f"{what} {quoted}: {_non_ascii(source)}")
    try:
        tree = ast.parse(source, mode="eval")
    except SyntaxError as exc:
        if "integer string conversion" in str(exc.msg):  # a decimal literal of > 4300 digits
            raise InputError(f"{what} {quoted}: an integer literal is too large for a float") from None
        raise InputError(f"{what} {quoted} is not a valid expression: {exc.msg}") from None
    except ValueError as exc:  # e.g. null bytes, on some Python versions
        raise InputError(f"{what} {quoted} is not a valid expression: {exc}") from None
    except (RecursionError, MemoryError):
        # Python's own parser gives up on deep nesting (some thousand levels, or a long flat
        # chain, which its tree nests); both are far beyond the bounds below.
        raise InputError(
            f"{what} {quoted} is nested deeper than {MAX_EXPRESSION_DEPTH} levels or has more than "
            f"{MAX_EXPRESSION_NODES} nodes (snakeplan's bounds on an expression)"
        ) from None
    depth, nodes = _measure(tree.body)
    if depth > MAX_EXPRESSION_DEPTH:
        raise InputError(f"{what} {quoted} is nested deeper than {MAX_EXPRESSION_DEPTH} levels "
                         "(snakeplan's bound on an expression)")
    if nodes > MAX_EXPRESSION_NODES:
        raise InputError(f"{what} {quoted} has more than {MAX_EXPRESSION_NODES} nodes "
                         "(snakeplan's bound on an expression)")
    allowed = dict(CONSTANTS)
    allowed.update(_normalised(names, what))

    def fail(reason: str):
        names_list = ", ".join(sorted(allowed))
        funcs = ", ".join(sorted(FUNCTIONS))
        return InputError(
            f"{what} {quoted}: {reason}; allowed names: {names_list}; allowed functions: {funcs}"
        )

    def segment(node) -> str:
        # whitespace collapsed: a segment inside brackets may span lines, a message may not
        part = " ".join((ast.get_source_segment(source, node) or type(node).__name__).split())
        return part if len(part) <= 40 else part[:37] + "..."

    def arithmetic(node, cause: str):
        return InputError(f"{what} {quoted}: {segment(node)} {cause}")

    def checked(node, value, overflow: bool):
        """Return ``value`` if it is a finite real number or a symbolic expression, not a constant inf or NaN.

        CasADi folds constants as they are built, so every constant subexpression passes here.
        ``overflow``: an infinity means the float range was left (arithmetic, a literal), not a
        pole (``log(0)``).
        """
        if isinstance(value, complex):
            raise arithmetic(node, "is not a real number")
        if isinstance(value, float):
            bad = value if not math.isfinite(value) else None
        elif isinstance(value, ca.SX) and value.is_constant():
            bad = next((v for v in ca.evalf(value).nonzeros() if not math.isfinite(v)), None)
        else:
            return value
        if bad is None:
            return value
        raise arithmetic(node, "overflows a float" if overflow and not math.isnan(bad) else f"is not finite ({bad})")

    def is_zero(value) -> bool:
        if isinstance(value, float):
            return value == 0.0
        return isinstance(value, ca.SX) and value.is_zero()

    def apply(node, op, fn, *args):
        """``fn(*args)``, with float errors on constants turned into InputErrors."""
        if isinstance(op, ast.Div) and is_zero(args[1]):
            raise arithmetic(node, "divides by zero")
        try:
            value = fn(*args)
        except OverflowError:
            raise arithmetic(node, "overflows a float") from None
        except ZeroDivisionError:
            cause = "raises zero to a negative power" if isinstance(op, ast.Pow) else "divides by zero"
            raise arithmetic(node, cause) from None
        except (ValueError, ArithmeticError, RuntimeError, NotImplementedError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise arithmetic(node, f"cannot be evaluated ({reason[:80]})") from None
        return checked(node, value, overflow=not isinstance(node, ast.Call))

    def number(node):
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            text_value = repr(value)
            raise fail(f"constant {text_value if len(text_value) <= 43 else text_value[:40] + '...'} is not a number")
        try:
            value = float(value)  # an int may be too large (a long hexadecimal literal)
        except OverflowError:
            raise arithmetic(node, "is too large for a float") from None
        return checked(node, value, overflow=True)  # a float literal past the range, e.g. 1e400, is inf

    def walk(node):
        if isinstance(node, ast.Constant):
            return number(node)
        if isinstance(node, ast.Name):
            if node.id not in allowed:
                raise fail(f"unknown name {_quoted(node.id)}")
            return allowed[node.id]
        if isinstance(node, ast.BinOp):
            first, links = _chain(node) if _level(node) is not None else (node.left, [(node, node.op, node.right)])
            value = walk(first)
            for link, op, operand in links:
                fn = _BINOPS.get(type(op))
                if fn is None:
                    raise fail(f"operator {type(op).__name__} is not allowed")
                value = apply(link, op, fn, value, walk(operand))
            return value
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return -walk(node.operand)
            if isinstance(node.op, ast.UAdd):
                return walk(node.operand)
            raise fail(f"operator {type(node.op).__name__} is not allowed")
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
                name = node.func.id if isinstance(node.func, ast.Name) else segment(node.func)
                raise fail(f"unknown function {_quoted(name)}")
            if node.keywords:
                raise fail("keyword arguments are not allowed")
            args = [walk(a) for a in node.args]
            expected = 2 if node.func.id == "atan2" else 1
            if len(args) != expected:
                raise fail(f"{node.func.id} takes {expected} argument(s), got {len(args)}")
            return apply(node, None, FUNCTIONS[node.func.id], *args)
        raise fail(f"{type(node).__name__} is not allowed")

    return walk(tree.body)


def constant(text: str) -> float:
    """Return the value of a constant expression such as ``"pi/4"`` or ``"-0.5"`` (same grammar).

    The grammar of :func:`parse_expression`; the only names are ``pi`` and ``e`` (``t`` parses,
    then is refused).

    Parameters
    ----------
    text : str
        The expression.

    Returns
    -------
    float
        Its value, finite.

    Raises
    ------
    InputError
        As :func:`parse_expression`, or when the expression uses ``t``.
    """
    t = ca.SX.sym("t")
    expr = parse_expression(text, {"t": t}, what="number")
    if ca.depends_on(ca.SX(expr), t):
        raise InputError(f"{shown(text)} is not a constant")
    value = float(ca.evalf(ca.SX(expr)))
    if not math.isfinite(value):  # parse_expression refuses these; kept as the last guard
        raise InputError(f"number {shown(text)} is not finite")
    return value
