"""The gait design problem: a frozen description of what to optimize and under which limits.

A :class:`Problem` names a system, a gait family, a period, an objective and limits; it is
immutable, :meth:`Problem.replace` returns a changed copy, and :meth:`Problem.subject_to` /
:meth:`Problem.add_cost` return copies with a custom constraint or cost added.

Units: radians and seconds for the base, metres and radians for the fiber.

Its parts, :class:`Objective`, :class:`Limits`, :class:`CustomConstraint` and
:class:`CustomCost`, are :mod:`snakeplan.schema.objective`'s, re-exported here.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from ..errors import InputError, shown
from .ipopt import check_ipopt_options
from .objective import CustomConstraint, CustomCost, Limits, Objective
from .values import (
    BOX_BOUNDS,
    FAMILIES,
    MAX_SEED,
    SCHEMES,
    WHERE_CONSTRAINT,
    WHERE_COST,
    check_period,
    check_real,
    check_rest,
    check_sizes,
)

__all__ = ["CustomConstraint", "CustomCost", "Limits", "Objective", "Problem"]


@dataclass(frozen=True)
class Problem:
    """A gait design problem (frozen; see :meth:`replace`).

    Checked on construction; the constructor takes the attributes below as keywords (all
    have defaults: the variable inertia snakeboard, kinematic family, T = 2 pi s, N = 60,
    degree 3, Radau points).

    Attributes
    ----------
    system, params : str, mapping of str to float
        Registry name of the system and its parameters (defaults filled in when solving);
        ``params`` is stored as a dict.
    robot : mapping or None
        A robot in the planar builder's data form (see :mod:`snakeplan.systems.custom`);
        then ``system`` is its name.
    family : str
        Requested gait family: ``kinematic``, ``dynamic``, ``kinodynamic`` or ``free``.
    period : float
        T (s), in [MIN_PERIOD, MAX_PERIOD] = [1e-3, 1e4].
    cycles : int
        Number of cycles the motion is optimized over, in [1, MAX_CYCLES].
    intervals, degree, scheme : int, int, str
        Collocation intervals N in [4, MAX_INTERVALS], polynomial degree in [1, MAX_DEGREE],
        ``radau`` or ``legendre`` points; N times the cycles is at most
        MAX_TRANSCRIBED_INTERVALS (see :mod:`snakeplan.bounds`).
    objective : Objective
        What the gait should achieve (default: maximize x per cycle).
    limits : Limits
        Limits on the base curve and the momentum.
    rho0 : float
        Initial scaled momentum rho(0); any finite number (a sweep may try a huge one, and
        IPOPT then reports diverging iterates).
    steady : bool
        Also require rho(T) = rho(0), so every cycle repeats the first exactly.
    retrace : bool
        Dynamic family: impose time-reversal symmetry r(T - t) = r(t) (zero area by
        construction) instead of I_GEO(T) = 0.
    kinodynamic_fraction : float
        Kino-dynamic family: each of I_GEO and I_DYN along the main direction must be at
        least this fraction of their sum (and of the same sign); in [0, 0.5).
    rest_at : (m,) tuple of float or None
        Start (and so end) the gait at rest at this configuration (rad): r(0) = rest_at,
        rdot(0) = 0, fixed as variable bounds. Motion plans join their phases there. The
        purely kinematic condition is then not imposed at t = T, where rdot = 0 makes it hold
        identically with a vanishing gradient (a degenerate constraint that stalls IPOPT).
    constraints, costs : tuple
        Custom constraints and costs (see :meth:`subject_to`, :meth:`add_cost`).
    guess : Gait, Solution or None
        Initial guess (a gait or a previous solution for a warm start).
    starts : int
        Extra seeded random Fourier starts, in [0, MAX_STARTS]; the best feasible solution is kept.
    seed : int
        Seed of the random starts, in [0, MAX_SEED] = [0, 2**63 - 1].
    solver : mapping
        IPOPT options (e.g. ``{"max_iter": 300, "tol": 1e-8}``), checked against the
        allowlist of :mod:`snakeplan.schema.ipopt` (no option that names a file, a
        library or a callback); problem and solution files carry them.
    name, description : str
        Name of the problem (default ``"custom"``) and a description, for reports and files;
        Unicode text (a lone surrogate is refused).
    unchecked_ipopt : mapping of str to object
        The escape hatch for trusted Python code: IPOPT options passed to IPOPT as given,
        after ``solver`` (so they win), without any check, e.g. ``{"linear_solver": "ma57",
        "hsllib": "/opt/hsl/libhsl.so"}``. They are never read from a file or ``--set`` and
        never written to one (problem, solution or plan files, the problem's hash), and they
        do not take part in equality: they tune how a problem is solved, not which problem.

    Raises
    ------
    InputError
        When a field is invalid: an unknown family or scheme, a period or a size out of its
        range (:func:`~snakeplan.schema.values.check_period`,
        :func:`~snakeplan.schema.values.check_sizes`), a bad seed, a name or description that
        is not Unicode text, retrace with an odd number of intervals, a kinodynamic_fraction
        outside [0, 0.5), an objective or limits of the wrong type, a non-finite rho0, a bad
        rest_at (:func:`~snakeplan.schema.values.check_rest`), an IPOPT option the allowlist
        refuses (:func:`~snakeplan.schema.ipopt.check_ipopt_options`), or unchecked_ipopt not a
        mapping with string keys.
    """

    system: str = "variable_inertia_snakeboard"
    params: Mapping[str, float] = field(default_factory=dict)
    robot: Mapping | None = None
    family: str = "kinematic"
    period: float = 2 * math.pi
    cycles: int = 1
    intervals: int = 60
    degree: int = 3
    scheme: str = "radau"
    objective: Objective = field(default_factory=Objective)
    limits: Limits = field(default_factory=Limits)
    rho0: float = 0.0
    steady: bool = False
    retrace: bool = False
    kinodynamic_fraction: float = 0.1
    rest_at: tuple | None = None
    constraints: tuple[CustomConstraint, ...] = ()
    costs: tuple[CustomCost, ...] = ()
    guess: object = None
    starts: int = 0
    seed: int = 0
    solver: Mapping[str, object] = field(default_factory=dict)
    name: str = "custom"
    description: str = ""
    unchecked_ipopt: Mapping[str, object] = field(default_factory=dict, compare=False)

    def __post_init__(self):
        """Check the fields and store them converted (see the class's Raises)."""
        if self.family not in FAMILIES:
            raise InputError(f"unknown family {shown(self.family)}; valid: {', '.join(FAMILIES)}")
        if self.scheme not in SCHEMES:
            raise InputError(f"unknown scheme {shown(self.scheme)}; valid: {', '.join(SCHEMES)}")
        object.__setattr__(self, "period", check_period(self.period))
        for key, value in zip(("intervals", "degree", "cycles", "starts"),
                              check_sizes(self.intervals, self.degree, self.cycles, self.starts)):
            object.__setattr__(self, key, value)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed <= MAX_SEED:
            raise InputError(f"key seed: must be an integer >= 0 and < 2**63, got {shown(self.seed)}")
        for key in ("name", "description"):
            text = getattr(self, key)
            if not isinstance(text, str):
                raise InputError(f"key {key}: must be a string, got {shown(text)}")
            try:
                text.encode("utf-8")
            except UnicodeEncodeError:  # a lone surrogate: no file or terminal can hold it
                raise InputError(f"key {key}: must be Unicode text, got {shown(text)}") from None
        if self.retrace and (self.intervals % 2):
            raise InputError("retrace needs an even number of intervals")
        if not (check_real(self.kinodynamic_fraction, "kinodynamic_fraction", 0.0, 0.5) < 0.5):
            raise InputError(f"kinodynamic_fraction must be in [0, 0.5), got {shown(self.kinodynamic_fraction)}")
        if not isinstance(self.objective, Objective):
            raise InputError("objective must be an Objective")
        if not isinstance(self.limits, Limits):
            raise InputError("limits must be Limits")
        # finite only: a sweep may try a huge rho0 (IPOPT then reports diverging iterates)
        check_real(self.rho0, "rho0", -sys.float_info.max, sys.float_info.max)
        if self.rest_at is not None:
            object.__setattr__(self, "rest_at", check_rest(self.rest_at))
        object.__setattr__(self, "params", dict(self.params))
        object.__setattr__(self, "solver", check_ipopt_options(self.solver))
        if not isinstance(self.unchecked_ipopt, Mapping) or not all(isinstance(k, str) for k in self.unchecked_ipopt):
            raise InputError("unchecked_ipopt must be a mapping of IPOPT option names to values")
        object.__setattr__(self, "unchecked_ipopt", dict(self.unchecked_ipopt))

    def build_system(self):
        """Return the system this problem is about: a built-in, or the robot given as data.

        Once it is built, the per-joint boxes of :attr:`limits` and ``rest_at`` are checked
        against its base: one pair (one value) per base variable.

        Returns
        -------
        MixedSystem
            The built-in ``system`` with ``params`` (:func:`snakeplan.systems.get`), or the
            robot built from :attr:`robot` (:func:`snakeplan.systems.custom.robot_from_data`).

        Raises
        ------
        InputError
            When the system is unknown, a parameter or the robot's data is invalid, or a
            per-joint box or ``rest_at`` does not have one entry per base variable (the last
            two messages start with ``problem 'NAME':``).
        """
        from .. import systems
        from ..systems.custom import robot_from_data

        if self.robot is not None:
            system = robot_from_data(self.system, dict(self.robot), source=f"problem {shown(self.name)}")
        else:
            system = systems.get(self.system, self.params)
        for key in BOX_BOUNDS:  # per-joint boxes must match the base
            try:
                self.limits.bounds(key, system.m)
            except InputError as exc:
                raise InputError(f"problem {shown(self.name)}: {exc}") from None
        if self.rest_at is not None and len(self.rest_at) != system.m:
            raise InputError(f"problem {shown(self.name)}: rest_at needs {system.m} values (one per base variable: "
                             f"{', '.join(system.base_names)}), got {len(self.rest_at)}")
        return system

    def structure_key(self) -> tuple:
        """Return everything that shapes the NLP's expressions (hashable).

        Not the guess, the starts or the names, and not the numbers a built NLP takes as
        arguments (:meth:`snakeplan.ocp.Transcription.bounds`): the target, its weights, the
        effort weight, the kino-dynamic fraction (NLP parameters), the limits, rho0 and
        rest_at (bounds); a kino-dynamic target's main axis and sign stay in it. So the phases
        of a plan and the points of a sweep over those share one transcription and one IPOPT
        instance. The joint box and the margin do shape the NLP when the margin is on: they
        decide which singular configurations it keeps out of.

        Returns
        -------
        tuple
            The class name, system, parameters, robot (as sorted JSON), family, period,
            cycles, intervals, degree, scheme, the objective's and limits' shaping parts,
            steady, retrace, the length of rest_at, and the custom constraints and costs.
        """
        robot = json.dumps(self.robot, sort_keys=True) if self.robot is not None else None
        obj, lim = self.objective, self.limits
        objective = (obj.maximize, obj.per_cycle, obj.target is None,
                     obj.target_mode if obj.target is not None else None, obj.effort > 0, obj.effort_kind,
                     obj.work_smoothing if (obj.effort_kind == "work" or lim.work is not None) else None,
                     obj.direction if self.family == "kinodynamic" else None)  # (the parts' sign and axis)
        margin = float(lim.singularity_margin)
        limits = (lim.alpha_ddot is None, lim.torque is None, lim.power is None, lim.work is None,
                  (tuple(np.ravel(lim.alpha)), margin) if margin > 0 else None)
        rest = None if self.rest_at is None else len(self.rest_at)
        return (type(self).__name__, self.system, tuple(sorted(self.params.items())), robot, self.family,
                float(self.period), self.cycles, self.intervals, self.degree, self.scheme, objective, limits,
                self.steady, self.retrace, rest, self.constraints, self.costs)

    def layout_key(self) -> tuple:
        """Return what must match for a previous solution's iterate (and multipliers) to be reused.

        The order and meaning of the NLP's variables and constraints. Parameter values, limits
        and the period do not change them, so a neighbour in a sweep warm-starts primal-dual
        (measured on an L sweep of vis-kinematic-x, N = 30: 103 iterations over six points,
        against 272 from the neighbour's curve alone and 437 cold).

        Returns
        -------
        tuple
            The class name, system, parameter names, robot (as sorted JSON), family,
            intervals, degree, scheme, cycles, retrace, steady, whether rest_at is set, the
            target mode (``"max"`` when maximizing), the number of custom constraints and
            which of the torque, power and work limits are set (each adds rows).
        """
        return (type(self).__name__, self.system, tuple(sorted(self.params)),
                json.dumps(self.robot, sort_keys=True) if self.robot is not None else None, self.family,
                self.intervals, self.degree, self.scheme, self.cycles, self.retrace, self.steady,
                self.rest_at is not None,
                self.objective.target_mode if self.objective.target is not None else "max",
                len(self.constraints), self.limits.torque is None, self.limits.power is None, self.limits.work is None)

    def to_dict(self) -> dict:
        """Return the resolved problem as plain data, as solution and plan files embed it.

        Tuples become lists; custom constraints and costs are named (with ``where`` and the
        weight), their functions are code and are not written. Nor are the guess and
        :attr:`unchecked_ipopt`.

        Returns
        -------
        dict
            ``name``, ``description`` and the tables ``system`` (``name``, ``params``, and
            ``robot`` if set), ``gait`` (family, period, cycles, rho0, steady, retrace,
            rest_at if set, kinodynamic_fraction), ``transcription``, ``objective``,
            ``limits``, ``solver`` (starts, seed, ``ipopt``: :attr:`solver`), and the lists
            ``constraints`` and ``costs``.
        """
        def plain(part) -> dict:
            return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(part).items()}

        return {
            "name": self.name, "description": self.description,
            "system": {"name": self.system, "params": dict(self.params),
                       **({"robot": self.robot} if self.robot is not None else {})},
            "gait": {"family": self.family, "period": self.period, "cycles": self.cycles,
                     "rho0": self.rho0, "steady": self.steady, "retrace": self.retrace,
                     **({"rest_at": list(self.rest_at)} if self.rest_at is not None else {}),
                     "kinodynamic_fraction": self.kinodynamic_fraction},
            "transcription": {"intervals": self.intervals, "degree": self.degree, "scheme": self.scheme},
            "objective": plain(self.objective),
            "limits": plain(self.limits),
            "solver": {"starts": self.starts, "seed": self.seed, "ipopt": dict(self.solver)},
            "constraints": [{"name": c.name, "where": c.where} for c in self.constraints],
            "costs": [{"name": c.name, "where": c.where, "weight": c.weight} for c in self.costs],
        }

    @classmethod
    def from_dict(cls, p: Mapping) -> Problem:
        """Return the problem a file embeds.

        The inverse of :meth:`to_dict`, without custom constraints and costs, whose code a
        file does not hold. Lists in the objective and limits become tuples.

        Parameters
        ----------
        p : mapping
            The problem as :meth:`to_dict` writes it (``rest_at`` and ``system.robot`` may be
            missing).

        Returns
        -------
        Problem
            The problem, checked as on construction.

        Raises
        ------
        KeyError, TypeError, ValueError
            A key is missing or a value has the wrong type; the caller names the file.
        InputError
            A value is out of its range (checked as on construction).
        """
        obj = {k: (tuple(v) if isinstance(v, list) else v) for k, v in p["objective"].items()}
        lim = {k: (tuple(v) if isinstance(v, list) else v) for k, v in p["limits"].items()}
        g, tr = p["gait"], p["transcription"]
        return cls(
            system=p["system"]["name"], params=p["system"]["params"], robot=p["system"].get("robot"),
            family=g["family"], period=g["period"],
            cycles=g["cycles"], rho0=g["rho0"], steady=g["steady"], retrace=g["retrace"], rest_at=g.get("rest_at"),
            kinodynamic_fraction=g["kinodynamic_fraction"], intervals=tr["intervals"], degree=tr["degree"],
            scheme=tr["scheme"], objective=Objective(**obj), limits=Limits(**lim),
            starts=p["solver"]["starts"], seed=p["solver"]["seed"], solver=p["solver"]["ipopt"],
            name=p["name"], description=p["description"],
        )

    def replace(self, **changes) -> Problem:
        """Return a copy with the given fields changed (validated again).

        Parameters
        ----------
        **changes
            New values of fields, by name (as the constructor takes them).

        Returns
        -------
        Problem
            The changed copy.

        Raises
        ------
        InputError
            When a new value is invalid (see the class's Raises).
        TypeError
            When a name is not a field.
        """
        return replace(self, **changes)

    def subject_to(self, fn: Callable, name: str, where: str = "path") -> Problem:
        """Return a copy with the constraint ``fn(signals)`` added.

        Parameters
        ----------
        fn : callable
            Receives the symbolic signals by name (``s.alpha1``, ``s.alpha1_dot``,
            ``s.alpha1_ddot``, ..., ``s.rho``, ``s.x``, ``s.y``, ``s.theta``, ``s.t``,
            ``s.I_geo``, ``s.I_dyn``) and returns a CasADi relation, e.g.
            ``lambda s: s.alpha1 - s.alpha2 <= 1.5``. The base variables appear by their
            names (with ``_dot`` and ``_ddot``), and as the vectors ``s.r``, ``s.rdot``,
            ``s.rddot`` (:meth:`snakeplan.ocp.rows.ProblemRows.signals`).
        name : str
            Group name used in reports; not empty.
        where : str
            ``"path"`` (every collocation point and knot), ``"start"`` or ``"end"``.

        Returns
        -------
        Problem
            The copy, with a :class:`CustomConstraint` appended to :attr:`constraints`.

        Raises
        ------
        InputError
            When ``where`` is not one of path, start, end, or ``name`` is empty.
        """
        if where not in WHERE_CONSTRAINT:
            raise InputError(f"where must be one of {', '.join(WHERE_CONSTRAINT)}, got {shown(where)}")
        if not name:
            raise InputError("a custom constraint needs a name")
        return replace(self, constraints=self.constraints + (CustomConstraint(fn, str(name), where),))

    def add_cost(self, fn: Callable, weight: float = 1.0, where: str = "integral", name: str = "custom cost") -> Problem:
        """Return a copy with the cost ``weight * fn(signals)`` added.

        The cost is integrated over the motion, or taken at its end.

        Parameters
        ----------
        fn : callable
            Receives the symbolic signals by name, as for :meth:`subject_to`, and returns a
            scalar CasADi expression.
        weight : float
            Factor of the term in the objective.
        where : str
            ``"integral"`` (integrated over the motion) or ``"end"`` (at its end).
        name : str
            Name of the term in reports.

        Returns
        -------
        Problem
            The copy, with a :class:`CustomCost` appended to :attr:`costs`.

        Raises
        ------
        InputError
            When ``where`` is not one of integral, end.
        """
        if where not in WHERE_COST:
            raise InputError(f"where must be one of {', '.join(WHERE_COST)}, got {shown(where)}")
        return replace(self, costs=self.costs + (CustomCost(fn, float(weight), str(name), where),))
