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
    """The shipped problem files: the installed ``snakeplan._problems`` package data, or the
    top-level ``problems/`` folder when snakeplan is imported from a source checkout (there
    the source ``snakeplan/`` folder shadows the installed package)."""
    try:
        folder = resources.files("snakeplan._problems")
    except ModuleNotFoundError:
        folder = Path(__file__).resolve().parents[1] / "problems"
    return {Path(p.name).stem: Path(str(p)) for p in folder.iterdir() if p.name.endswith(".toml")}


def names() -> list[str]:
    """Names of the shipped problems."""
    return sorted(_packaged())


def describe() -> list[tuple[str, str]]:
    """(name, one-line description) of every shipped problem; planning problems (with a
    [goal] table, for `snakeplan plan`) are marked."""
    out = []
    for n in names():
        data, _, _ = load_problem_data(n)
        out.append((n, ("[plan] " if "goal" in data else "") + str(data.get("description", ""))))
    return out


def is_plan(name_or_path) -> bool:
    """Whether a problem has a [goal] table (a motion planning problem)."""
    data, _, _ = load_problem_data(name_or_path)
    return isinstance(data, dict) and "goal" in data


def _shown(path) -> str:
    """A path as messages show it: as is, or quoted when it holds a control character (a
    message stays one line)."""
    text = str(path)
    return text if text.isprintable() else repr(text)


def read_problem_text(path, source: str | None = None) -> str:
    """The text of a problem file, read as untrusted input.

    Only a regular file is opened: a directory, FIFO, device or socket is refused from its
    ``stat`` (opening a FIFO would block, reading a device might never end). The size is
    checked before reading, then at most ``MAX_PROBLEM_BYTES + 1`` bytes are read (the file may
    grow meanwhile). NUL bytes (a binary file) and bytes that are not UTF-8 are one-line
    errors naming the file.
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
    """Parsed TOML, or a one-line InputError naming ``source``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source}: not valid TOML ({' '.join(str(exc).split())})") from None
    except RecursionError:  # tomllib parses nested arrays and tables recursively
        raise InputError(f"{source}: not valid TOML (arrays or tables nested too deeply)") from None
    except ValueError as exc:  # an integer literal beyond Python's int-to-str limit
        raise InputError(f"{source}: {_too_long(exc)}") from None


def _too_long(exc: ValueError) -> str:
    """The reason of a ValueError tomllib raised besides a TOMLDecodeError (an integer of
    more than sys.get_int_max_str_digits() digits), in one line."""
    if "integer string conversion" in str(exc):
        return f"an integer of more than {sys.get_int_max_str_digits()} digits (far beyond any number a key takes)"
    return f"not valid TOML ({shown(' '.join(str(exc).split()), 200)})"


def problem_path(name_or_path) -> Path:
    """The file a problem name or path reads: a named problem's installed file first (as
    ``snakeplan list`` names them), else the path itself."""
    text = str(name_or_path)
    shipped = _packaged()
    if text in shipped:
        return shipped[text]
    if text.endswith(".toml") or "\0" in text or os.path.lexists(text):
        return Path(text)
    raise InputError(f"unknown problem {shown(text)}{did_you_mean(text, shipped)}; valid: {', '.join(sorted(shipped))} "
                     "(or a path to a .toml file)")


def load_problem_data(name_or_path, overrides=None) -> tuple[dict, str, str]:
    """(parsed TOML data, source path, default name) of a named problem or a problem file,
    with ``overrides`` ({dotted key: value}, as ``--set``) applied to the data."""
    path = problem_path(name_or_path)
    source = _shown(path)
    data = parse_toml(read_problem_text(path, source), source)
    for key, value in (overrides or {}).items():
        set_key(data, key, value, source)
    return data, source, path.stem


def load_problem(name_or_path, overrides=None) -> Problem:
    """A named problem (``"vis-kinematic-x"``) or a problem file (any path ending in .toml).

    ``overrides`` maps dotted keys to values (``{"transcription.intervals": 40}``) applied to
    the file's data before validation, as ``snakeplan solve --set KEY=VALUE`` does."""
    data, source, stem = load_problem_data(name_or_path, overrides)
    if isinstance(data, dict) and "goal" in data:
        raise InputError(f"{source}: a planning problem (it has a [goal] table): use `snakeplan plan {name_or_path}`")
    return problem_from_dict(data, source, default_name=stem)


def _suggest(dotted: str) -> str:
    """`` (did you mean 'a.b'?)`` for an unknown dotted key: the closest key of its table, the
    closest table, or the table that has a key of that name (``intervals`` ->
    ``transcription.intervals``); ``""`` when nothing is close."""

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
    """Set ``data[a][b] = value`` for ``dotted = "a.b"`` (creating tables); the key must be
    valid for its table. ``system.params.NAME`` sets one parameter and ``solver.ipopt.NAME``
    one IPOPT option (checked against the allowlist here, so that a refused option names
    itself). A table (``solver``) takes its keys one by one: a whole table as its value is
    refused with that reason."""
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
    """A --set VALUE as TOML (numbers, booleans, arrays, quoted strings), else a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:  # arrays nested thousands deep: not a value any key takes
        return text
    except ValueError as exc:
        raise InputError(f"value {shown(text, 40)}: {_too_long(exc)}") from None


def _check_data(data: dict, source: str) -> None:
    """Every key of the data known and every value checked by its key (:mod:`snakeplan.schema`)."""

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
    """The values of one entry per base variable, once the system is known: exactly ``m``
    of them, and a configuration inside the joint box."""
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
    """Validate a problem given as data (the parsed TOML) and build the :class:`Problem`."""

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
    """The resolved problem (defaults filled in) as a ``snakeplan.problem/1`` TOML text.

    The tables are :meth:`Problem.to_dict`'s, written by tomli-w; keys without a value
    (None) are left out, a robot given as data replaces the parameters, and custom
    constraints and costs (code) and ``Problem.unchecked_ipopt`` are not written. Every
    character that is not printable is escaped (``\\uXXXX``; tomli-w escapes only those TOML
    requires), so that ``snakeplan show`` never prints a terminal escape sequence, a bidi
    control or a line break of a hostile name.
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
