"""Robots defined in data (problem files): the planar builder's data form.

A robot table names its base variables, parameters, bodies and wheels; geometry is given as
expressions in the base names and the parameters (parsed safely, see
:mod:`snakeplan.expressions`)::

    [system.robot]
    base = ["alpha1", "alpha2"]
    params = { R = 1.0, L = 0.4 }
    bodies = [ { name = "tip 1", mass = 1.5, inertia = 1.5,
                 position = ["L + R*cos(alpha1)", "R*sin(alpha1)"], orientation = "alpha1" }, ... ]
    wheels = [ { name = "wheels 1", contact = ["L + R*cos(alpha1)", "R*sin(alpha1)"], heading = "alpha1" }, ... ]
    links = [ { start = [-0.4, 0.0], end = [0.4, 0.0] }, ... ]        # drawing only, optional

The table is untrusted: names must be ASCII identifiers (Python reads a non-ASCII identifier
in its NFKC form, so the fullwidth ``Ｌ`` would be ``L``) that clash with nothing (another base
variable or parameter, ``pi``/``e``, a function of the expression language, ``t``, a column
of a motion's samples), each list holds at most :data:`MAX_ROBOT_ITEMS` entries, and every
number is finite and within :data:`MAX_ROBOT_NUMBER` (masses and inertias also >= 0); a
violation is one InputError line naming the key.
"""

from __future__ import annotations

import json
import keyword
import math
import unicodedata

import casadi as ca

from ..errors import InputError, shown, shown_key
from ..expressions import CONSTANTS, FUNCTIONS
from ..mechanics.planar import Body, Link, PlanarRobot, Wheel
from ..mechanics.system import MixedSystem
from . import MAX_PARAMETER

ROBOT_KEYS = ("base", "params", "bodies", "wheels", "links")
BODY_KEYS = ("name", "mass", "inertia", "position", "orientation")
WHEEL_KEYS = ("name", "contact", "heading")
LINK_KEYS = ("start", "end")

#: Entries of each list of a robot table (base variables, bodies, wheels, links) and
#: parameters. A robot of the paper has 2 base variables and 2-4 bodies and wheels; every
#: entry adds symbolic work to the reduction (a Jacobian and constraint rows per body or
#: wheel, a dimension per base variable), so an absurd count in an untrusted file would run
#: for hours before failing. 64 is far above any planar snake one would model.
MAX_ROBOT_ITEMS = 64
#: Characters of the name of a base variable or a parameter.
MAX_NAME_CHARS = 100
#: Characters of the name of a body or a wheel (it labels pictures and reports).
MAX_LABEL_CHARS = 200
#: Largest magnitude of a number in a robot table (a mass, an inertia, a parameter, a
#: coordinate): the bound of the built-in systems' parameters, for the same reason (beyond
#: it the reduced mass matrix overflows or loses rank in floating point).
MAX_ROBOT_NUMBER = MAX_PARAMETER
#: Columns of a motion's samples (solution and plan files), which a base variable's name
#: would overwrite: the time, the pose, the momentum and the transcription's states. Each
#: base variable ``b`` also has the columns ``b_dot`` and ``b_ddot``.
SAMPLE_COLUMNS = ("t", "x", "y", "theta", "rho", "eta",
                  "I_geo1", "I_geo2", "I_geo3", "I_dyn1", "I_dyn2", "I_dyn3")

_CACHE: dict[str, MixedSystem] = {}


def _number(value, where, low=None) -> float:
    """``value`` as a float: finite, of magnitude <= MAX_ROBOT_NUMBER, and >= ``low`` if given."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    try:
        v = float(value) if ok else math.nan
    except OverflowError:  # an integer beyond the float range: out of range, not "not finite"
        v = math.inf if low is not None else MAX_ROBOT_NUMBER * 2
    if low is not None:
        if not low <= v <= MAX_ROBOT_NUMBER:  # NaN fails too
            raise InputError(f"{where} must be a number >= {low:g} and <= {MAX_ROBOT_NUMBER:g}, got {shown(value)}")
        return v
    if not ok:
        raise InputError(f"{where} must be a number, got {shown(value)}")
    if not math.isfinite(v):
        raise InputError(f"{where} must be a finite number, got {shown(value)}")
    if abs(v) > MAX_ROBOT_NUMBER:
        raise InputError(f"{where} = {v:g} is out of range [-{MAX_ROBOT_NUMBER:g}, {MAX_ROBOT_NUMBER:g}]"
                         if isinstance(value, float) or abs(value).bit_length() <= 64 else
                         f"{where} is out of range [-{MAX_ROBOT_NUMBER:g}, {MAX_ROBOT_NUMBER:g}], got {shown(value)}")
    return v


def _items(data, key) -> list:
    """Return the list ``system.robot.KEY`` (empty if absent), at most MAX_ROBOT_ITEMS long."""
    items = data.get(key, [])
    if not isinstance(items, list):
        raise InputError(f"system.robot.{key} must be a list, got {type(items).__name__}")
    _count(items, f"system.robot.{key}")
    return items


def _count(items, where) -> None:
    if len(items) > MAX_ROBOT_ITEMS:
        raise InputError(f"{where} has {len(items)} entries, more than {MAX_ROBOT_ITEMS} "
                         "(snakeplan's bound on a robot)")


def _clash(name) -> str | None:
    """Why ``name`` cannot name a base variable or a parameter at all, or None."""
    if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name):
        return "is not a name (an ASCII identifier: letters, digits and _, not a keyword)"
    if len(name) > MAX_NAME_CHARS:
        return f"is longer than {MAX_NAME_CHARS} characters"
    if not name.isascii():
        # Python reads identifiers in their NFKC form: the fullwidth "Ｌ" would be "L" in
        # every expression, silently the other parameter
        nfkc = unicodedata.normalize("NFKC", name)
        read = f" (an expression would read it as {shown(nfkc, 40)})" if nfkc != name else ""
        return f"is not an ASCII name{read}; names must be ASCII identifiers (letters a-z, A-Z, digits and _)"
    if name in CONSTANTS:
        return f"is the constant {name} = {CONSTANTS[name]:.6g} of the expression language"
    if name in FUNCTIONS:
        return "is a function of the expression language"
    if name == "t":
        return "is reserved for the time t (the time column of a motion's samples)"
    return None


def _check_names(base, params) -> None:
    """Refuse names the geometry, the expression language or a motion's samples could not tell apart.

    The names are those of the base variables and the parameters. A parameter named like a
    base variable would replace it in every geometry expression (the robot could not move);
    ``pi`` or ``sin`` would shadow the language's own; a base variable named like a sample
    column (``x``, ``rho``), or ``b_dot`` of another base variable ``b``, would overwrite that
    column in solution and plan files.
    """
    if not (isinstance(base, list) and base):
        raise InputError(f"system.robot.base must be a non-empty list of names, got {shown(base)}")
    _count(base, "system.robot.base")
    seen: dict[str, int] = {}
    for i, b in enumerate(base):
        where = f"system.robot.base[{i}] {shown(b)}"
        reason = _clash(b)
        if reason is None and b in SAMPLE_COLUMNS:
            reason = f"is a column of a motion's samples ({', '.join(SAMPLE_COLUMNS)})"
        if reason is None and b in seen:
            reason = f"is already system.robot.base[{seen[b]}]"
        if reason:
            raise InputError(f"{where} {reason}")
        seen[b] = i
    for b, i in seen.items():
        for suffix in ("_dot", "_ddot"):
            if b + suffix in seen:
                raise InputError(f"system.robot.base[{seen[b + suffix]}] {b + suffix!r} is the samples' "
                                 f"column of a rate of system.robot.base[{i}] {b!r}")
    if not isinstance(params, dict):
        raise InputError("system.robot.params must be a table")
    _count(params, "system.robot.params")
    for k in params:
        where = f"system.robot.params.{shown_key(k)}"
        reason = _clash(k)
        if reason is None and k in seen:
            reason = (f"is named like system.robot.base[{seen[k]}] (the parameter would replace the base "
                      "variable in the geometry and the robot could not move)")
        if reason:
            raise InputError(f"{where} {reason}")


def _ok_item(v) -> bool:
    """Tell whether ``v`` is an expression (a string) or a number (not a bool)."""
    return isinstance(v, str) or (isinstance(v, (int, float)) and not isinstance(v, bool))


def _geometry(value, where, pair):
    if pair:
        if not (isinstance(value, list) and len(value) == 2 and all(_ok_item(v) for v in value)):
            raise InputError(f"{where} must be a pair of expressions or numbers, got {shown(value)}")
        return tuple(v if isinstance(v, str) else _number(v, f"{where}[{i}]") for i, v in enumerate(value))
    if not _ok_item(value):
        raise InputError(f"{where} must be an expression or a number, got {shown(value)}")
    return value if isinstance(value, str) else _number(value, where)


def _label(table, where, default) -> str:
    """Return the ``name`` of a body or a wheel: a string (it is written back to files as one)."""
    name = table.get("name", default)
    if not isinstance(name, str):
        raise InputError(f"{where} must be a string, got {shown(name)}")
    if len(name) > MAX_LABEL_CHARS:
        raise InputError(f"{where} has {len(name)} characters, more than {MAX_LABEL_CHARS}")
    return name


def _check_keys(table, valid, where):
    if not isinstance(table, dict):
        raise InputError(f"{where} must be a table")
    for k in table:
        if k not in valid:
            raise InputError(f"unknown key {where}.{shown_key(k)}; valid: {', '.join(valid)}")


def _cache_key(name, data) -> str | None:
    """Return the cache key of a robot table, or None if it cannot be serialized.

    Such a table is refused below anyway: a huge integer, a value TOML has but JSON has not.
    """
    try:
        return json.dumps([name, data], sort_keys=True)
    except (TypeError, ValueError):
        return None


def robot_from_data(name: str, data: dict, source: str = "robot") -> MixedSystem:
    """Build (or reuse) the system described by a robot table; errors name ``source`` and the key.

    The table is checked as the module docstring says, every geometry expression is parsed
    while the system is built (so that an error names the file), and the constraint rank is
    checked. Systems are cached by name and table contents, so the reduction of one table runs
    once.

    Parameters
    ----------
    name : str
        The system's name.
    data : dict
        The robot table, ``system.robot`` of a problem file (keys :data:`ROBOT_KEYS`).
    source : str
        How messages name the table's file.

    Returns
    -------
    MixedSystem
        The system, with its :class:`~snakeplan.mechanics.planar.PlanarRobot`.

    Raises
    ------
    InputError
        One line ``SOURCE: key system.robot: ...`` naming the key and the reason, for an
        unknown key, a bad or clashing name, a list or a number beyond its bound, a refused
        expression, or dependent constraint rows.
    """
    key = _cache_key(name, data)
    if key is not None and key in _CACHE:
        return _CACHE[key]
    where = f"{source}: key system.robot"
    try:
        _check_keys(data, ROBOT_KEYS, "system.robot")
        base, params = data.get("base"), data.get("params", {})
        _check_names(base, params)
        params = {k: _number(v, f"system.robot.params.{shown_key(k)}") for k, v in params.items()}
        bodies = []
        for i, b in enumerate(_items(data, "bodies")):
            w = f"system.robot.bodies[{i}]"
            _check_keys(b, BODY_KEYS, w)
            mass, inertia = (_number(b.get(k, 0.0), f"{w}.{k}", low=0.0) for k in ("mass", "inertia"))
            bodies.append(Body(_label(b, f"{w}.name", f"body {i + 1}"), mass, inertia,
                               _geometry(b.get("position"), f"{w}.position", True),
                               _geometry(b.get("orientation", 0.0), f"{w}.orientation", False)))
        wheels = []
        for i, wd in enumerate(_items(data, "wheels")):
            w = f"system.robot.wheels[{i}]"
            _check_keys(wd, WHEEL_KEYS, w)
            wheels.append(Wheel(_label(wd, f"{w}.name", f"wheel {i + 1}"), _geometry(wd.get("contact"), f"{w}.contact", True),
                                _geometry(wd.get("heading", 0.0), f"{w}.heading", False)))
        links = []
        for i, ld in enumerate(_items(data, "links")):
            w = f"system.robot.links[{i}]"
            _check_keys(ld, LINK_KEYS, w)
            links.append(Link(_geometry(ld.get("start"), f"{w}.start", True), _geometry(ld.get("end"), f"{w}.end", True)))
        robot = PlanarRobot(tuple(base), tuple(bodies), tuple(wheels), {k: float(v) for k, v in params.items()},
                            tuple(links))
        robot.reduced_blocks(ca.SX.sym("r", len(base)))  # parse every expression now, with the file named
        system = MixedSystem(name, tuple(base), robot.reduced_blocks, params=dict(params), robot=robot,
                             description=f"robot defined in {source}")
        _ = system.kind  # the constraint-rank check, with its message, happens here
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    if key is not None:
        _CACHE[key] = system
    return system
