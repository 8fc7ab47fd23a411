"""The strict conversion of problem-file data into a :class:`~snakeplan.schema.problem.Problem`.

:func:`problem_from_dict` checks every key of the data and every value by its key
(:mod:`snakeplan.schema`: the length of every list, the type, every number finite and in
range), the sizes and the ``[solver] ipopt`` table against the allowlist before anything is
built; then the system (a named system with its parameters, or a robot defined in the
file's ``system.robot`` table: :func:`snakeplan.systems.custom.robot_from_data`) and the
values of one entry per base variable. A message names the source, the key and the reason.
"""

from __future__ import annotations

import math

from .. import systems
from ..errors import InputError, did_you_mean, input_error, shown, shown_key
from ..schema.ipopt import check_ipopt_options
from ..schema.keys import _NUMBER, KEYS, SCHEMA, TYPES, check_value
from ..schema.problem import Limits, Objective, Problem
from ..schema.values import check_period, check_sizes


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
        from ..systems.custom import robot_from_data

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
