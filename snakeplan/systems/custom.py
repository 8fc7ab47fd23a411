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
"""

from __future__ import annotations

import json
import math

import casadi as ca

from ..errors import InputError
from ..mechanics.planar import Body, Link, PlanarRobot, Wheel
from ..mechanics.system import MixedSystem

ROBOT_KEYS = ("base", "params", "bodies", "wheels", "links")
BODY_KEYS = ("name", "mass", "inertia", "position", "orientation")
WHEEL_KEYS = ("name", "contact", "heading")
LINK_KEYS = ("start", "end")

_CACHE: dict[str, MixedSystem] = {}


def _geometry(value, where, pair):
    ok_item = lambda v: isinstance(v, str) or (isinstance(v, (int, float)) and not isinstance(v, bool))  # noqa: E731
    if pair:
        if not (isinstance(value, list) and len(value) == 2 and all(ok_item(v) for v in value)):
            raise InputError(f"{where} must be a pair of expressions or numbers, got {value!r}")
        return tuple(v if isinstance(v, str) else float(v) for v in value)
    if not ok_item(value):
        raise InputError(f"{where} must be an expression or a number, got {value!r}")
    return value if isinstance(value, str) else float(value)


def _check_keys(table, valid, where):
    if not isinstance(table, dict):
        raise InputError(f"{where} must be a table")
    for k in table:
        if k not in valid:
            raise InputError(f"unknown key {where}.{k}; valid: {', '.join(valid)}")


def robot_from_data(name: str, data: dict, source: str = "robot") -> MixedSystem:
    """Build (or reuse) the system described by a robot table; errors name ``source`` and the key."""
    key = json.dumps([name, data], sort_keys=True)
    if key in _CACHE:
        return _CACHE[key]
    where = f"{source}: key system.robot"
    try:
        _check_keys(data, ROBOT_KEYS, "system.robot")
        base = data.get("base")
        if not (isinstance(base, list) and base and all(isinstance(b, str) and b.isidentifier() for b in base)):
            raise InputError(f"system.robot.base must be a list of names, got {base!r}")
        params = data.get("params", {})
        if not isinstance(params, dict):
            raise InputError("system.robot.params must be a table")
        for k, v in params.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"system.robot.params.{k} must be a finite number, got {v!r}")
        bodies = []
        for i, b in enumerate(data.get("bodies", [])):
            w = f"system.robot.bodies[{i}]"
            _check_keys(b, BODY_KEYS, w)
            for k in ("mass", "inertia"):
                v = b.get(k, 0.0)
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0:
                    raise InputError(f"{w}.{k} must be a number >= 0, got {v!r}")
            bodies.append(Body(str(b.get("name", f"body {i + 1}")), float(b.get("mass", 0.0)),
                               float(b.get("inertia", 0.0)), _geometry(b.get("position"), f"{w}.position", True),
                               _geometry(b.get("orientation", 0.0), f"{w}.orientation", False)))
        wheels = []
        for i, wd in enumerate(data.get("wheels", [])):
            w = f"system.robot.wheels[{i}]"
            _check_keys(wd, WHEEL_KEYS, w)
            wheels.append(Wheel(str(wd.get("name", f"wheel {i + 1}")), _geometry(wd.get("contact"), f"{w}.contact", True),
                                _geometry(wd.get("heading", 0.0), f"{w}.heading", False)))
        links = []
        for i, ld in enumerate(data.get("links", [])):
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
    _CACHE[key] = system
    return system
