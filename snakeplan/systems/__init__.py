"""The registry of built-in systems, each with validated parameters and defaults.

>>> import snakeplan as sp
>>> board = sp.systems.get("variable_inertia_snakeboard", L=0.5)
>>> board.kind
'mixed (l - k = 1)'

Every built-in is made by the planar builder (:mod:`snakeplan.mechanics.planar`), so each has
both the reduced model and the full unreduced model.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache

from ..errors import InputError, did_you_mean, input_error, shown, unknown_name
from ..mechanics.system import MixedSystem
from . import robots

#: Largest value of a physical parameter (a length in m, a mass in kg, an inertia in kg m^2)
#: a system accepts. The reduced blocks have entries of order m L^2 that are combined with
#: inverses and constraint products, so far beyond everyday sizes they overflow or lose rank
#: in floating point: the variable inertia snakeboard with L = 1e10, R = 1 already reads as
#: "the 2 constraint rows have rank 1", a misleading message that does not name the
#: parameter. 1e6 leaves two decades of margin (1e8 still builds) and is far above any robot.
MAX_PARAMETER = 1e6


@dataclass(frozen=True)
class Param:
    """A physical parameter of a built-in system: default, unit, meaning.

    Values must be finite, > 0 and at most :data:`MAX_PARAMETER` (:meth:`SystemSpec.resolve`).

    Attributes
    ----------
    name : str
        The keyword the system's builder takes.
    default : float
        The default value, in ``unit``.
    unit : str
        The unit, e.g. ``"kg"``, ``"m"``, ``"kg m^2"``.
    meaning : str
        One line for listings.
    """

    name: str
    default: float
    unit: str
    meaning: str


@dataclass(frozen=True)
class SystemSpec:
    """A registry entry.

    One built-in system: its name, what it is, its parameters and the function that builds it.

    Attributes
    ----------
    name : str
        Registry name, e.g. ``"variable_inertia_snakeboard"``.
    description : str
        One line for listings.
    params : tuple of Param
        The system's physical parameters, in the builder's order.
    build : callable
        ``build(**values) -> MixedSystem`` with one keyword per parameter.
    """

    name: str
    description: str
    params: tuple[Param, ...]
    build: Callable[..., MixedSystem]

    def defaults(self) -> dict[str, float]:
        """Return the default value of every parameter.

        Each value is in the unit of its :class:`Param`.

        Returns
        -------
        dict of str to float
            Parameter name -> default.
        """
        return {p.name: p.default for p in self.params}

    def resolve(self, params: Mapping[str, object] | None) -> dict[str, float]:
        """Return the defaults overridden by ``params``, validated; raise InputError on a bad value.

        Every value must be a number, finite, > 0 and at most :data:`MAX_PARAMETER`.

        Parameters
        ----------
        params : mapping of str to object, or None
            Parameter values by name (numbers, or anything ``float`` reads); None for the
            defaults.

        Returns
        -------
        dict of str to float
            Every parameter of the system, by name.

        Raises
        ------
        InputError
            When a name is not a parameter of the system (the closest valid name suggested), or a
            value is not a number, not finite, not > 0 or above :data:`MAX_PARAMETER`.
        """
        values = self.defaults()
        for key, value in (params or {}).items():
            if key not in values:
                raise InputError(
                    f"unknown parameter {shown(key, 40)} of system {self.name!r}{did_you_mean(key, values)}; valid: {', '.join(values)}"
                )
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise InputError(
                    f"parameter {key} of system {self.name!r} must be a number, got {shown(value)}"
                ) from None
            except OverflowError:  # an integer beyond the float range
                raise InputError(f"parameter {key} of system {self.name!r} is out of range "
                                 f"(0, {MAX_PARAMETER:g}], got {shown(value)}") from None
            if not math.isfinite(v) or v <= 0.0:
                raise InputError(f"parameter {key} of system {self.name!r} must be finite and > 0, got {shown(value)}")
            if v > MAX_PARAMETER:
                raise InputError(f"parameter {key} = {v:g} of system {self.name!r} is out of range "
                                 f"(0, {MAX_PARAMETER:g}]")
            values[key] = v
        return values


_REGISTRY: dict[str, SystemSpec] = {}


def register(spec: SystemSpec) -> SystemSpec:
    """Add a system to the registry, under its name, and return it.

    An entry of the same name is replaced.

    Parameters
    ----------
    spec : SystemSpec
        The registry entry.

    Returns
    -------
    SystemSpec
        ``spec`` itself.
    """
    _REGISTRY[spec.name] = spec
    return spec


register(SystemSpec(
    "variable_inertia_snakeboard",
    "Shamma et al.'s variable inertia snakeboard: three links, wheels at the distal ends (mixed, l - k = 1)",
    (Param("m", 1.0, "kg", "point mass at each outer link's distal end (inertia j = m R^2)"),
     Param("R", 1.0, "m", "length of each outer link"),
     Param("L", 0.5, "m", "half-length of the massless centre link")),
    robots.variable_inertia_snakeboard,
))
register(SystemSpec(
    "snakeboard",
    "Ostrowski's original snakeboard: rotor psi, front axle steering phi, back -phi (mixed, l - k = 1)",
    (Param("m", 1.0, "kg", "board mass"),
     Param("J", 0.18, "kg m^2", "board inertia about its centre"),
     Param("J_r", 0.05, "kg m^2", "rotor inertia"),
     Param("J_w", 0.01, "kg m^2", "inertia of each wheel axle about its pivot"),
     Param("l", 0.5, "m", "half-length of the board (centre to each axle)")),
    robots.snakeboard,
))
register(SystemSpec(
    "wheeled_three_link_snake",
    "Three-link snake with a wheel pair on every link (principally kinematic, k = 3)",
    (Param("m", 1.0, "kg", "point mass at each outer link's distal end"),
     Param("R", 1.0, "m", "length of each outer link"),
     Param("L", 0.5, "m", "half-length of the centre link")),
    robots.wheeled_three_link_snake,
))
register(SystemSpec(
    "free_three_link",
    "Free-floating chain of three uniform rods, no wheels (purely mechanical, k = 0)",
    (Param("m", 1.0, "kg", "mass of each rod"),
     Param("R", 1.0, "m", "length of each outer rod"),
     Param("L", 0.5, "m", "half-length of the centre rod")),
    robots.free_three_link,
))


def names() -> list[str]:
    """Return the names of the built-in systems.

    The names :func:`get` accepts.

    Returns
    -------
    list of str
        The names, sorted.
    """
    return sorted(_REGISTRY)


def spec(name: str) -> SystemSpec:
    """Return the registry entry of ``name``; unknown names list the valid ones.

    Built-in systems only; a robot defined in a problem file is built by
    :func:`snakeplan.systems.custom.robot_from_data`.

    Parameters
    ----------
    name : str
        A registry name, e.g. ``"snakeboard"``.

    Returns
    -------
    SystemSpec
        The entry.

    Raises
    ------
    InputError
        When ``name`` is not a built-in system; the message lists the valid names (and the
        closest one, for a short printable name).
    """
    if isinstance(name, str) and name in _REGISTRY:
        return _REGISTRY[name]
    if not isinstance(name, str) or len(name) > 80 or not name.isprintable():
        raise InputError(f"unknown system {shown(name)}; valid: {', '.join(sorted(_REGISTRY))}")
    raise unknown_name("system", name, _REGISTRY)


@lru_cache(maxsize=64)
def _build(name: str, items: tuple) -> MixedSystem:
    entry = _REGISTRY[name]
    return entry.build(**dict(items))


def get(name: str, params: Mapping[str, object] | None = None, **kwargs) -> MixedSystem:
    """Build (or reuse) the built-in ``name`` with parameters (defaults filled in).

    Systems are cached by name and parameter values, so the symbolic reduction runs once.

    Parameters
    ----------
    name : str
        A registry name (:func:`names`).
    params : mapping of str to object, optional
        Parameter values by name, in the units of the system's :class:`Param` entries.
    **kwargs
        More parameter values; they override those in ``params``.

    Returns
    -------
    MixedSystem
        The system, the same object for the same name and parameter values.

    Raises
    ------
    InputError
        When the name is unknown or a parameter is not valid (:meth:`SystemSpec.resolve`).
    """
    entry = spec(name)
    merged = dict(params or {})
    merged.update(kwargs)
    values = entry.resolve(merged)
    return _build(name, tuple(sorted(values.items())))


def variable_inertia_snakeboard(**params) -> MixedSystem:
    """Build (or reuse) the variable inertia snakeboard (defaults m = 1, R = 1, L = 0.5).

    Shamma et al.'s three-link board with wheels at the distal ends of the outer links
    (mixed, l - k = 1).

    Parameters
    ----------
    **params
        ``m`` (kg), point mass at each outer link's distal end (inertia m R^2); ``R`` (m),
        length of each outer link; ``L`` (m), half-length of the massless centre link.

    Returns
    -------
    MixedSystem
        The system (see :func:`get`).

    Raises
    ------
    InputError
        When a parameter is unknown or not valid.
    """
    return get("variable_inertia_snakeboard", params)


def snakeboard(**params) -> MixedSystem:
    """Build (or reuse) the original (Ostrowski) snakeboard.

    A board with a rotor (angle psi) at its centre and two axles, the front one steered by phi,
    the back one by -phi (mixed, l - k = 1); defaults m = 1 kg, J = 0.18 kg m^2,
    J_r = 0.05 kg m^2, J_w = 0.01 kg m^2, l = 0.5 m.

    Parameters
    ----------
    **params
        ``m`` (kg), board mass; ``J`` (kg m^2), board inertia about its centre; ``J_r``
        (kg m^2), rotor inertia; ``J_w`` (kg m^2), inertia of each wheel axle about its pivot;
        ``l`` (m), half-length of the board.

    Returns
    -------
    MixedSystem
        The system (see :func:`get`).

    Raises
    ------
    InputError
        When a parameter is unknown or not valid.
    """
    return get("snakeboard", params)


def wheeled_three_link_snake(**params) -> MixedSystem:
    """Build (or reuse) the principally kinematic three-link wheeled snake.

    The variable inertia snakeboard with a third wheel pair on the centre link (k = 3);
    defaults m = 1, R = 1, L = 0.5.

    Parameters
    ----------
    **params
        ``m`` (kg), point mass at each outer link's distal end; ``R`` (m), length of each
        outer link; ``L`` (m), half-length of the centre link.

    Returns
    -------
    MixedSystem
        The system (see :func:`get`).

    Raises
    ------
    InputError
        When a parameter is unknown or not valid.
    """
    return get("wheeled_three_link_snake", params)


def free_three_link(**params) -> MixedSystem:
    """Build (or reuse) the purely mechanical free-floating three-link chain.

    Three uniform rods, no wheels (k = 0); defaults m = 1, R = 1, L = 0.5.

    Parameters
    ----------
    **params
        ``m`` (kg), mass of each rod; ``R`` (m), length of each outer rod; ``L`` (m),
        half-length of the centre rod.

    Returns
    -------
    MixedSystem
        The system (see :func:`get`).

    Raises
    ------
    InputError
        When a parameter is unknown or not valid.
    """
    return get("free_three_link", params)


def from_data(data: dict, source="<file>"):
    """Return the system a solution or plan file names.

    A built-in with its parameters, or the robot defined in the file
    (:func:`snakeplan.systems.custom.robot_from_data`).

    Parameters
    ----------
    data : dict
        The file's data: its ``system`` table (``name``, ``params``, optional ``robot``).
    source : str or os.PathLike
        Names the file in errors.

    Returns
    -------
    MixedSystem
        The system (built-ins are cached, as :func:`get` caches them).

    Raises
    ------
    InputError
        The ``system`` table is missing or malformed, the built-in is unknown or a parameter
        is not valid (``FILE: key system: reason``), or the robot table is not valid.
    """
    try:
        sysd = data["system"]
        if sysd.get("robot") is not None:
            from .custom import robot_from_data

            return robot_from_data(sysd["name"], sysd["robot"], source=str(source))
        try:
            return get(sysd["name"], sysd["params"])
        except InputError as exc:  # the registry's message names the parameter, not the file
            raise input_error(source, "system", str(exc)) from None
    except (KeyError, TypeError, AttributeError) as exc:
        raise InputError(f"{source}: no valid system in the file ({type(exc).__name__}: {exc})") from None
