"""Loading a named problem or a problem file: its data with the overrides, or the validated Problem.

:func:`load_problem_data` reads the file a name or a path gives
(:mod:`~snakeplan.problems.reader`) and sets the overrides in its data
(:mod:`~snakeplan.problems.overrides`); :func:`load_problem` converts the data into a
:class:`~snakeplan.schema.problem.Problem` (:mod:`~snakeplan.problems.conversion`) and
refuses a planning problem (one with a ``[goal]`` table:
:func:`snakeplan.planning.load_plan_problem`); :func:`describe` and :func:`is_plan` tell the
shipped problems and their kinds apart.
"""

from __future__ import annotations

from ..errors import InputError
from ..schema.problem import Problem
from .conversion import problem_from_dict
from .overrides import set_key
from .reader import _shown, names, parse_toml, problem_path, read_problem_text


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
