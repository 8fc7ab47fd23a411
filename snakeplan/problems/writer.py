"""The TOML writer: a resolved problem as the text of a ``snakeplan.problem/1`` file.

:func:`problem_to_toml` writes the tables of
:meth:`~snakeplan.schema.problem.Problem.to_dict` with tomli-w and escapes every character
that is not printable, so that ``snakeplan show`` never prints a terminal escape sequence,
a bidi control or a line break of a hostile name.
"""

from __future__ import annotations

from ..schema.keys import SCHEMA
from ..schema.problem import Problem


def problem_to_toml(problem: Problem) -> str:
    r"""Return the resolved problem (defaults filled in) as a ``snakeplan.problem/1`` TOML text.

    The tables are :meth:`Problem.to_dict`'s, written by tomli-w; keys without a value
    (None) are left out, a robot given as data replaces the parameters, and custom
    constraints and costs (code) and ``Problem.unchecked_ipopt`` are not written. Every
    character that is not printable is escaped (``\uXXXX``; tomli-w escapes only those TOML
    requires), so that ``snakeplan show`` never prints a terminal escape sequence, a bidi
    control or a line break of a hostile name.

    Parameters
    ----------
    problem : Problem
        The problem.

    Returns
    -------
    str
        The TOML text (line breaks kept; every other character that is not printable
        escaped as ``\uXXXX`` or ``\UXXXXXXXX``).
    """
    import tomli_w

    data = problem.to_dict()
    doc = {"schema": SCHEMA, "name": data["name"], "description": data["description"]}
    for table in ("system", "gait", "objective", "limits", "transcription", "solver"):
        doc[table] = {k: v for k, v in data[table].items() if v is not None}
    if problem.robot is not None:
        doc["system"].pop("params", None)
    text = tomli_w.dumps(doc)
    # tomli-w writes every string as a basic string ("..."), where \uXXXX is an escape
    return "".join(ch if ch.isprintable() or ch == "\n" else _escaped(ch) for ch in text)


def _escaped(ch: str) -> str:
    return f"\\u{ord(ch):04X}" if ord(ch) <= 0xFFFF else f"\\U{ord(ch):08X}"
