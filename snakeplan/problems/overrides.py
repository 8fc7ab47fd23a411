"""``--set`` and overrides: one dotted key set in problem-file data, and a command-line value read as TOML.

:func:`set_key` sets ``data[a][b]`` for ``a.b``: an unknown key is refused with a suggestion
and the valid keys, a whole table, a key of a robot table and an IPOPT option the allowlist
refuses (:mod:`snakeplan.schema.ipopt`) with their reasons; the other values are checked
when the data is validated (:mod:`snakeplan.problems.conversion`). :func:`parse_value` reads
a ``--set`` VALUE as TOML, else as a bare string.
"""

from __future__ import annotations

import difflib
import tomllib

from ..errors import InputError, shown, shown_key
from ..schema.ipopt import check_ipopt_options
from ..schema.keys import KEYS
from .reader import _too_long


def _suggest(dotted: str) -> str:
    """Return `` (did you mean 'a.b'?)`` for an unknown dotted key, or ``""`` when nothing is close.

    The closest key of its table, the closest table, or the table that has a key of that
    name (``intervals`` -> ``transcription.intervals``).
    """

    def close(name, valid):
        found = difflib.get_close_matches(name, list(valid), n=1, cutoff=0.6)
        return found[0] if found else None

    parts = dotted.split(".")
    tables = [t for t in KEYS if t]
    head, rest = parts[0], ".".join(parts[1:])
    if len(parts) == 1:
        guess = close(head, KEYS[""]) or next((f"{t}.{head}" for t in tables if head in KEYS[t]), None)
    elif head in tables:
        key = close(parts[1], KEYS[head])
        guess = f"{head}.{key}" if key else None
    else:
        table = close(head, tables)
        guess = f"{table}.{rest}" if table else None
    return f" (did you mean {shown(guess, 60)}?)" if guess else ""


#: How the keys of a table are set one by one, for a --set that gives a whole table.
_ONE_BY_ONE = {"system": "; parameters: system.params.NAME=VALUE", "solver": "; IPOPT options: solver.ipopt.NAME=VALUE"}


def set_key(data: dict, dotted: str, value, source: str = "--set") -> None:
    """Set ``data[a][b] = value`` for ``dotted = "a.b"`` (creating tables).

    The key must be valid for its table. ``system.params.NAME`` sets one parameter and
    ``solver.ipopt.NAME`` one IPOPT option (checked against the allowlist here, so that a
    refused option names itself). A table (``solver``) takes its keys one by one: a whole
    table as its value is refused with that reason. Other values are checked when the data
    is validated (:func:`problem_from_dict`).

    Parameters
    ----------
    data : dict
        Problem-file data, changed in place.
    dotted : str
        The dotted key (``transcription.intervals``, ``system.params.L``, ``name``).
    value : object
        The value (as TOML gives it).
    source : str
        Names the origin of the value in errors.

    Raises
    ------
    InputError
        If the key is unknown (with a suggestion and the valid keys), is a table, is a key
        of a robot table, crosses a value that is not a table, or sets a refused or invalid
        IPOPT option.
    """
    parts = dotted.split(".")
    tables = [k for k in KEYS if k]
    ipopt = parts[:2] == ["solver", "ipopt"] and len(parts) == 3
    ok = (parts[:2] == ["system", "params"] and len(parts) == 3) or ipopt or (
        len(parts) == 2 and parts[0] in tables and parts[1] in KEYS[parts[0]]) or (
        len(parts) == 1 and parts[0] in KEYS[""] and parts[0] not in tables)
    if not ok:
        if len(parts) == 1 and parts[0] in tables:
            raise InputError(f"{source}: key {dotted}: is a table, whose keys are set one by one "
                             f"({dotted}.KEY=VALUE{_ONE_BY_ONE.get(dotted, '')}); valid keys of [{dotted}]: "
                             f"{', '.join(KEYS[dotted])}")
        if parts[:2] == ["system", "robot"]:
            raise InputError(f"{source}: key {shown_key(dotted, 60)}: a robot table is set whole "
                             "(system.robot = {base = [...], ...}), not key by key")
        prefix = parts[0] if len(parts) > 1 and parts[0] in tables else ""
        where = f" of [{prefix}]" if prefix else ""
        raise InputError(f"{source}: unknown key {shown(dotted, 60)}{_suggest(dotted)}; valid keys{where}: "
                         f"{', '.join(KEYS[prefix])}")
    if ipopt:
        value = check_ipopt_options({parts[2]: value}, source)[parts[2]]
    node = data
    for t in parts[:-1]:
        node = node.setdefault(t, {})
        if not isinstance(node, dict):
            raise InputError(f"{source}: key {shown_key(dotted, 60)}: {t} is not a table")
    node[parts[-1]] = value


def parse_value(text: str):
    """Return a --set VALUE as TOML (numbers, booleans, arrays, quoted strings), else a bare string.

    Parameters
    ----------
    text : str
        The value as given on the command line.

    Returns
    -------
    object
        The TOML value, or ``text`` itself when it is not a TOML value (or its arrays are
        nested too deeply).

    Raises
    ------
    InputError
        If it holds an integer beyond Python's int-to-str limit.
    """
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:  # arrays nested thousands deep: not a value any key takes
        return text
    except ValueError as exc:
        raise InputError(f"value {shown(text, 40)}: {_too_long(exc)}") from None
