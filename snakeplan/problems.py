"""Named planning problems: strict loading of ``snakeplan.problem/1`` TOML files.

The named problems live in the top-level ``problems/`` folder, installed with the package as
``snakeplan._problems``, so they load after ``pip install`` from any working directory. Any
other path to a TOML file loads too. Loading is strict: an unknown key lists the valid keys;
a wrong type or an out-of-range value names the file, the key and the reason.

A problem file is untrusted input: reading it runs no code and writes nothing. Only a
regular file is opened (a directory, FIFO or device is refused from its ``stat``), at most
:data:`~snakeplan.bounds.MAX_PROBLEM_BYTES` (1 MiB) of it, as UTF-8 text; every value is
checked by its key (:mod:`snakeplan.schema`: the length of every list, the type, every number
finite and in range) and every size against :mod:`snakeplan.bounds` before anything is built,
and the ``[solver] ipopt`` table against the allowlist of :mod:`snakeplan.schema.ipopt`
(no option may name a file or a library). A message shows a value cut to one short line.
"""

from __future__ import annotations

import difflib
import math
import os
import stat
import sys
import tomllib
from importlib import resources
from pathlib import Path

from . import systems
from .bounds import MAX_PROBLEM_BYTES
from .errors import InputError, did_you_mean, input_error, shown, shown_key
from .schema.ipopt import check_ipopt_options
from .schema.keys import _BOX, _NUMBER, KEYS, SCHEMA, TYPES, check_choice, check_value  # noqa: F401 - re-exported
from .schema.problem import Limits, Objective, Problem
from .schema.values import check_period, check_sizes


def _packaged() -> dict[str, Path]:
    """Return the shipped problem files by name.

    The installed ``snakeplan._problems`` package data, or the top-level ``problems/``
    folder when snakeplan is imported from a source checkout (there the source
    ``snakeplan/`` folder shadows the installed package).
    """
    try:
        folder = resources.files("snakeplan._problems")
    except ModuleNotFoundError:
        folder = Path(__file__).resolve().parents[1] / "problems"
    return {Path(p.name).stem: Path(str(p)) for p in folder.iterdir() if p.name.endswith(".toml")}


def names() -> list[str]:
    """Return the names of the shipped problems.

    Returns
    -------
    list of str
        The names (file stems of the shipped ``.toml`` files), sorted.
    """
    return sorted(_packaged())


def describe() -> list[tuple[str, str]]:
    """Return (name, one-line description) of every shipped problem.

    Planning problems (with a [goal] table, for `snakeplan plan`) are marked.

    Returns
    -------
    list of (str, str)
        The name and the file's ``description`` of each shipped problem, sorted by name; a
        planning problem's description starts with ``[plan]``.

    Raises
    ------
    InputError
        If a shipped file cannot be read or is not valid TOML.
    """
    out = []
    for n in names():
        data, _, _ = load_problem_data(n)
        out.append((n, ("[plan] " if "goal" in data else "") + str(data.get("description", ""))))
    return out


def is_plan(name_or_path) -> bool:
    """Tell whether a problem has a [goal] table (a motion planning problem).

    Parameters
    ----------
    name_or_path : str or path-like
        A named problem or the path of a problem file (:func:`problem_path`).

    Returns
    -------
    bool
        True for a file whose top-level table has a ``goal`` table.

    Raises
    ------
    InputError
        If the problem is unknown, or its file cannot be read or is not valid TOML.
    """
    data, _, _ = load_problem_data(name_or_path)
    return isinstance(data, dict) and "goal" in data


def _shown(path) -> str:
    """Return a path as messages show it: as is, or quoted when it holds a control character.

    So that a message stays one line.
    """
    text = str(path)
    return text if text.isprintable() else repr(text)


def read_problem_text(path, source: str | None = None) -> str:
    """Return the text of a problem file, read as untrusted input.

    Only a regular file is opened: a directory, FIFO, device or socket is refused from its
    ``stat`` (opening a FIFO would block, reading a device might never end). The size is
    checked before reading, then at most ``MAX_PROBLEM_BYTES + 1`` bytes are read (the file may
    grow meanwhile). NUL bytes (a binary file) and bytes that are not UTF-8 are one-line
    errors naming the file.

    Parameters
    ----------
    path : str or path-like
        The problem file.
    source : str, optional
        How messages name the file (default: the path, quoted if it holds a control
        character).

    Returns
    -------
    str
        The UTF-8 text, without a leading byte-order mark.

    Raises
    ------
    InputError
        If the file does not exist or cannot be read, is not a regular file, is larger than
        MAX_PROBLEM_BYTES (1 MiB), holds a NUL byte or is not UTF-8.
    """
    source = _shown(path) if source is None else source
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputError(f"{source}: no such problem file") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the path
        raise InputError(f"{source}: cannot read ({getattr(exc, 'strerror', None) or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{source}: is a directory, not a problem file")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{source}: not a regular file (a FIFO, device or socket): refused without opening it")
    if st.st_size > MAX_PROBLEM_BYTES:
        raise InputError(f"{source}: {st.st_size} bytes is more than snakeplan reads ({MAX_PROBLEM_BYTES} bytes)")
    try:
        # O_NONBLOCK: should the path have become a FIFO since the stat, the open does not
        # wait for a writer, and the fstat below refuses it
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise InputError(f"{source}: not a regular file (a FIFO, device or socket)")
            raw = f.read(MAX_PROBLEM_BYTES + 1)
    except OSError as exc:
        raise InputError(f"{source}: cannot read ({exc.strerror})") from None
    if len(raw) > MAX_PROBLEM_BYTES:
        raise InputError(f"{source}: more than snakeplan reads ({MAX_PROBLEM_BYTES} bytes)")
    nul = raw.find(b"\0")
    if nul >= 0:
        raise InputError(f"{source}: a binary file, not TOML text (a NUL byte at offset {nul})")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{source}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})") from None
    return text.removeprefix("\ufeff")  # a byte-order mark, as some editors write


def parse_toml(text: str, source: str) -> dict:
    """Parse TOML text; a one-line InputError names ``source`` if it is not valid.

    Parameters
    ----------
    text : str
        The TOML text.
    source : str
        Names the file in errors.

    Returns
    -------
    dict
        The parsed document.

    Raises
    ------
    InputError
        If the text is not valid TOML, its arrays or tables are nested too deeply, or it has
        an integer beyond Python's int-to-str limit.
    """
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source}: not valid TOML ({' '.join(str(exc).split())})") from None
    except RecursionError:  # tomllib parses nested arrays and tables recursively
        raise InputError(f"{source}: not valid TOML (arrays or tables nested too deeply)") from None
    except ValueError as exc:  # an integer literal beyond Python's int-to-str limit
        raise InputError(f"{source}: {_too_long(exc)}") from None


def _too_long(exc: ValueError) -> str:
    """Return the reason of a ValueError tomllib raised besides a TOMLDecodeError, in one line.

    Such an error is an integer of more than sys.get_int_max_str_digits() digits.
    """
    if "integer string conversion" in str(exc):
        return f"an integer of more than {sys.get_int_max_str_digits()} digits (far beyond any number a key takes)"
    return f"not valid TOML ({shown(' '.join(str(exc).split()), 200)})"


def problem_path(name_or_path) -> Path:
    """Return the file a problem name or path reads.

    A named problem's installed file first (as ``snakeplan list`` names them), else the
    path itself, when it ends in ``.toml`` or exists.

    Parameters
    ----------
    name_or_path : str or path-like
        A named problem (``"vis-kinematic-x"``) or a path.

    Returns
    -------
    pathlib.Path
        The file (not checked to exist for a path ending in ``.toml``).

    Raises
    ------
    InputError
        If it is neither a named problem nor a path that ends in ``.toml`` or exists (the
        message suggests the closest name and lists the valid ones).
    """
    text = str(name_or_path)
    shipped = _packaged()
    if text in shipped:
        return shipped[text]
    if text.endswith(".toml") or "\0" in text or os.path.lexists(text):
        return Path(text)
    raise InputError(f"unknown problem {shown(text)}{did_you_mean(text, shipped)}; valid: {', '.join(sorted(shipped))} "
                     "(or a path to a .toml file)")


def load_problem_data(name_or_path, overrides=None) -> tuple[dict, str, str]:
    """Return (parsed TOML data, source path, default name) of a named problem or a problem file.

    With ``overrides`` ({dotted key: value}, as ``--set``) applied to the data; the data is
    not validated here (:func:`problem_from_dict`).

    Parameters
    ----------
    name_or_path : str or path-like
        A named problem or the path of a problem file (:func:`problem_path`).
    overrides : dict, optional
        {dotted key: value} set in the data (:func:`set_key`).

    Returns
    -------
    data : dict
        The parsed TOML with the overrides set.
    source : str
        The file's path as messages show it.
    name : str
        The file's stem: the problem's name when the file gives none.

    Raises
    ------
    InputError
        If the problem is unknown, its file cannot be read or is not valid TOML, or an
        override's key is not valid.
    """
    path = problem_path(name_or_path)
    source = _shown(path)
    data = parse_toml(read_problem_text(path, source), source)
    for key, value in (overrides or {}).items():
        set_key(data, key, value, source)
    return data, source, path.stem


def load_problem(name_or_path, overrides=None) -> Problem:
    """Load a named problem (``"vis-kinematic-x"``) or a problem file (any path ending in .toml).

    ``overrides`` maps dotted keys to values (``{"transcription.intervals": 40}``) applied to
    the file's data before validation, as ``snakeplan solve --set KEY=VALUE`` does.

    Parameters
    ----------
    name_or_path : str or path-like
        A named problem or the path of a problem file.
    overrides : dict, optional
        {dotted key: value} applied before validation.

    Returns
    -------
    Problem
        The validated gait problem.

    Raises
    ------
    InputError
        If the problem cannot be read or is not valid (the message names the file, the key
        and the reason), or it is a planning problem (with a ``[goal]`` table: see
        :func:`snakeplan.planning.load_plan_problem`).
    """
    data, source, stem = load_problem_data(name_or_path, overrides)
    if isinstance(data, dict) and "goal" in data:
        raise InputError(f"{source}: a planning problem (it has a [goal] table): use `snakeplan plan {name_or_path}`")
    return problem_from_dict(data, source, default_name=stem)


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


def _check_data(data: dict, source: str) -> None:
    """Check that every key of the data is known and every value by its key (:mod:`snakeplan.schema`)."""

    def check_table(table: dict, prefix: str):
        valid = KEYS[prefix]
        for key, value in table.items():
            dotted = f"{prefix}.{key}" if prefix else key
            if key not in valid:
                raise InputError(f"{source}: unknown key {shown(dotted, 60)}{did_you_mean(key, valid)}; "
                                 f"valid keys{' of [' + prefix + ']' if prefix else ''}: {', '.join(valid)}")
            if dotted not in TYPES:  # a sub-table
                if not isinstance(value, dict):
                    raise input_error(source, dotted, f"must be a table, got {shown(value)}")
                check_table(value, key)
            else:
                check_value(dotted, value, source)

    check_table(data, "")
    if data.get("schema") != SCHEMA:
        raise input_error(source, "schema", f"must be {SCHEMA!r}, got {shown(data.get('schema'))}")


def _check_for_system(data: dict, system, source: str) -> None:
    """Check the values of one entry per base variable, once the system is known.

    Exactly ``m`` of them, and a configuration inside the joint box.
    """
    m, names = system.m, ", ".join(system.base_names)
    lim = data.get("limits", {})
    for k in ("alpha", "alpha_dot", "alpha_ddot"):
        box = lim.get(k)
        if box and isinstance(box[0], list) and len(box) != m:
            raise input_error(source, f"limits.{k}", f"gives {len(box)} pairs; {system.name} has {m} base variables "
                                                     f"({names}): give one pair for all or one per base variable")
    joints = Limits(**({"alpha": lim["alpha"]} if "alpha" in lim else {})).bounds("alpha", m)
    for key in ("gait.rest_at", "goal.junction"):
        table, leaf = key.split(".")
        values = data.get(table, {}).get(leaf)
        if values is None:
            continue
        if len(values) != m:
            raise input_error(source, key, f"must have {m} values, one per base variable of {system.name} "
                                           f"({names}), got {len(values)}")
        for i, (v, lo, hi) in enumerate(zip(values, *joints)):
            if not lo <= v <= hi:
                raise input_error(source, f"{key}[{i}]", f"{v:g} rad is outside the joint box limits.alpha "
                                                          f"[{lo:g}, {hi:g}] of {system.base_names[i]}")


def problem_from_dict(data: dict, source: str = "<problem>", default_name: str = "custom") -> Problem:
    """Validate a problem given as data (the parsed TOML) and build the :class:`Problem`.

    Every key must be known and every value is checked by its key, the sizes and IPOPT
    options before anything is built; then the system (a named system with its
    parameters, or a robot defined in the file) and the per-base-variable values.

    Parameters
    ----------
    data : dict
        The problem-file data.
    source : str
        Names the file in errors.
    default_name : str
        The problem's name when the data gives none.

    Returns
    -------
    Problem
        The problem, its defaults filled in.

    Raises
    ------
    InputError
        If the data is not a table, a key is unknown or required and missing, or a value is
        not valid (the message names the source, the key and the reason).
    """

    def fail(key, reason):
        return input_error(source, key, reason)

    if not isinstance(data, dict):
        raise InputError(f"{source}: a problem file must be a TOML table")
    _check_data(data, source)
    gait, tr, solver = data.get("gait", {}), data.get("transcription", {}), data.get("solver", {})
    # sizes and solver options first, under the file's key names, before anything is built
    if "period" in gait:
        check_period(gait["period"], "gait.period", source)
    check_sizes(tr.get("intervals", 60), tr.get("degree", 3), gait.get("cycles", 1), solver.get("starts", 0), source,
                keys=("transcription.intervals", "transcription.degree", "gait.cycles", "solver.starts"))
    ipopt = check_ipopt_options(solver.get("ipopt", {}), source)
    sysd = data.get("system", {})
    if "name" not in sysd:
        raise fail("system.name", "is required")
    robot = sysd.get("robot")
    if robot is not None:
        from .systems.custom import robot_from_data

        if "params" in sysd:
            raise fail("system.params", "a robot defined in the file takes its parameters in system.robot.params")
        system = robot_from_data(sysd["name"], robot, source=source)
        sys_name, params = sysd["name"], dict(system.params)
    else:
        try:
            spec = systems.spec(sysd["name"])
        except InputError as exc:
            raise fail("system.name", str(exc)) from None
        params = sysd.get("params", {})
        for k, v in params.items():  # one by one, so that the message names the parameter
            key = f"system.params.{shown_key(k)}"
            if not (isinstance(v, (int, float)) and not isinstance(v, bool)):
                raise fail(key, f"must be {_NUMBER}, got {shown(v)}")
            try:
                spec.resolve({k: v})
            except InputError as exc:
                raise fail(key, str(exc)) from None
        params = spec.resolve(params)
        sys_name = spec.name
        system = systems.get(sys_name, params)  # cheap: the reduction is built when first used
    _check_for_system(data, system, source)

    def build(table, cls):
        fields = {k: (tuple(v) if isinstance(v, list) else v) for k, v in data.get(table, {}).items()}
        try:
            return cls(**fields)
        except InputError as exc:
            raise InputError(f"{source}: [{table}]: {exc}") from None

    objective = build("objective", Objective)
    limits = build("limits", Limits)
    kwargs = dict(
        system=sys_name, params=params, robot=robot, family=gait.get("family", "kinematic"),
        period=gait.get("period", 2 * math.pi), cycles=gait.get("cycles", 1), rho0=gait.get("rho0", 0.0),
        steady=gait.get("steady", False), retrace=gait.get("retrace", False),
        kinodynamic_fraction=gait.get("kinodynamic_fraction", 0.1), rest_at=gait.get("rest_at"),
        intervals=tr.get("intervals", 60), degree=tr.get("degree", 3), scheme=tr.get("scheme", "radau"),
        objective=objective, limits=limits, starts=solver.get("starts", 0), seed=solver.get("seed", 0),
        solver=ipopt, name=data.get("name", default_name), description=data.get("description", ""),
    )
    try:
        return Problem(**kwargs)
    except InputError as exc:
        raise InputError(f"{source}: {exc}") from None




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
