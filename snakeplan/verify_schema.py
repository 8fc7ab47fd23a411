"""The structure of a solution or plan file, checked by type and size before any work.

A file is untrusted input (docs/verification.md): :func:`check_structure` reads every key that
:func:`snakeplan.verify.verify` (or :meth:`snakeplan.solution.Solution.from_data`) will use and
refuses, with one :class:`~snakeplan.errors.InputError` of the form ``FILE: key KEY: reason``,

* a value of the wrong JSON type (``"L": "0.5"`` is a string, not a number; ``true`` is not
  a number either), a non-finite number (``1e999`` parses as infinity);
* a size beyond the bounds of :mod:`snakeplan.bounds` (cycles, collocation intervals,
  samples), before any array of that size is made or any integration is started;
* arrays whose lengths disagree (samples of different lengths, knots that do not match the
  grid or the base names, collocated states that do not match cycles x intervals x nodes).

The sizes a writer produces, from which the bounds follow (solution.Solution.to_dict,
planning.plan_to_dict):

* a solution: N = problem.transcription.intervals knots in ``collocation.grid`` (4 <= N <=
  MAX_INTERVALS), ``cycles`` = C transcribed cycles (1 <= C <= MAX_CYCLES, and C N <=
  MAX_TRANSCRIBED_INTERVALS: the NLP held every one), fiber states of shape (C, N, d + 1);
* a plan: ``cycles`` = 1 (the whole plan is one closed curve of period ``period``), its grid
  is every phase's knots repeated once per cycle of the phase, so 4 <= len(grid) <=
  MAX_INTERVALS * (sum of the phases' cycles), and that sum is at most MAX_CYCLES;
* samples: 400 per cycle of the motion plus one (at most MAX_SAMPLES), every series as long
  as ``samples.t``.

Values are checked here for type and size only; whether they are *right* is for the checks
of :func:`snakeplan.verify.verify`. This module is plain Python on purpose (no jsonschema at
run time, no optimizer).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise

from .bounds import (
    MAX_CYCLES,
    MAX_DEGREE,
    MAX_INTERVALS,
    MAX_PLAN_CYCLES,
    MAX_SAMPLES,
    MAX_TRANSCRIBED_INTERVALS,
    check_count,
)
from .errors import input_error

#: Families a problem may request, and the labels a measurement gives (simulate.classify).
REQUESTED_FAMILIES = ("kinematic", "dynamic", "kinodynamic", "free")
MEASURED_FAMILIES = ("kinematic", "dynamic", "kinodynamic", "none")
#: Families a plan's phases use (planning.PLAN_FAMILIES).
PLAN_FAMILIES = ("kinematic", "dynamic", "kinodynamic")
#: Fewest knots of a curve (Problem: intervals >= 4).
MIN_INTERVALS = 4
#: Keys a plan stores only with a curve: an empty or failed plan has none of them.
MOTION_KEYS = ("objective", "period", "cycles", "family", "phases", "displacement", "rho_max_abs", "predicted",
               "collocation", "samples")
POSE = ("x", "y", "theta")
#: What a JSON array is read as: a list (parsed files), or a tuple (data made in memory, as
#: problem_to_dict leaves per-joint boxes).
SEQUENCE = (list, tuple)


@dataclass(frozen=True)
class Layout:
    """What a file holds, once its structure is known to be sound.

    Attributes
    ----------
    kind : str
        ``"solution"``, ``"plan"`` (with a curve), ``"empty plan"`` (success and no phase:
        the start is the goal) or ``"failed plan"`` (no curve).
    intervals : int
        Knots of the stored curve (0 without a curve).
    cycles : int
        Cycles of the stored motion (a plan: 1).
    base_names : tuple of str
        The base variables the file's arrays are stored for.
    samples : int
        Length of every ``samples`` series.
    """

    kind: str
    intervals: int = 0
    cycles: int = 0
    base_names: tuple = ()
    samples: int = 0


class _Reader:
    """Typed access to nested tables; every error names the file and the dotted key."""

    def __init__(self, source):
        self.source = source

    def fail(self, key, reason):
        raise input_error(self.source, key, reason)

    def get(self, tab: dict, name: str, where: str, optional: bool = False):
        key = f"{where}.{name}" if where else name
        if name not in tab:
            if optional:
                return None, key
            self.fail(key, "missing")
        return tab[name], key

    def table(self, tab, name, where="", optional=False) -> dict | None:
        v, key = self.get(tab, name, where, optional)
        if v is None and optional:
            return None
        if not isinstance(v, dict):
            self.fail(key, f"must be a table, got {_kind(v)}")
        return v

    def number(self, tab, name, where="", *, low=None, positive=False, optional=False, nullable=False):
        v, key = self.get(tab, name, where, optional)
        if v is None and (optional or nullable):
            return None
        return self.value(v, key, low=low, positive=positive)

    def value(self, v, key, *, low=None, positive=False) -> float:
        if not _is_number(v):
            self.fail(key, f"must be a number, got {_kind(v)}")
        if not _finite(v):
            self.fail(key, f"must be a finite number, got {_kind(v)}")
        if positive and not v > 0:
            self.fail(key, f"must be > 0, got {v!r}")
        if low is not None and v < low:
            self.fail(key, f"must be >= {low}, got {v!r}")
        return float(v)

    def integer(self, tab, name, where="", *, low=0, high, optional=False) -> int | None:
        v, key = self.get(tab, name, where, optional)
        if v is None and optional:
            return None
        if isinstance(v, float) and not _finite(v):
            self.fail(key, f"must be an integer, got {v!r}")
        return check_count(v, high, key, self.source, low=low)

    def string(self, tab, name, where="", choices=None, optional=False, nullable=False) -> str | None:
        v, key = self.get(tab, name, where, optional)
        if v is None and (optional or nullable):
            return None
        if not isinstance(v, str):
            self.fail(key, f"must be a string, got {_kind(v)}")
        if choices is not None and v not in choices:
            self.fail(key, f"must be one of {', '.join(choices)}, got {v!r}")
        return v

    def boolean(self, tab, name, where="", optional=False):
        v, key = self.get(tab, name, where, optional)
        if v is None and optional:
            return None
        if not isinstance(v, bool):
            self.fail(key, f"must be true or false, got {_kind(v)}")
        return v

    def series(self, v, key, length=None, bound=None, low=None) -> int:
        """A list of finite numbers; its length is checked before its items."""
        if not isinstance(v, SEQUENCE):
            self.fail(key, f"must be a list of numbers, got {_kind(v)}")
        if length is not None and len(v) != length:
            self.fail(key, f"must have {length} values, got {len(v)}")
        if bound is not None and len(v) > bound:
            self.fail(key, f"must have at most {bound} values (snakeplan's bound on this size), got {len(v)}")
        # the fast test first (parsed JSON has exactly int and float), then item by item
        # (data made in memory may hold numpy floats, which are floats too)
        if not (all(type(x) in (int, float) for x in v) and all(_finite(x) for x in v)):
            i = next((i for i, x in enumerate(v) if not (_is_number(x) and _finite(x))), None)
            if i is not None:
                self.value(v[i], f"{key}[{i}]")
        if low is not None and len(v) < low:
            self.fail(key, f"must have at least {low} values, got {len(v)}")
        return len(v)

    def matrix(self, v, key, rows, cols) -> None:
        """A list of ``rows`` lists of ``cols`` finite numbers."""
        if not isinstance(v, SEQUENCE) or len(v) != rows:
            self.fail(key, f"must be a list of {rows} rows, got {_shape(v)}")
        for i, row in enumerate(v):
            self.series(row, f"{key}[{i}]", length=cols)

    def box(self, v, key, nullable=False) -> None:
        """A limits box: [low, high], or one such pair per base variable."""
        if v is None and nullable:
            return
        pairs = v if isinstance(v, SEQUENCE) and v and all(isinstance(p, SEQUENCE) for p in v) else [v]
        for i, p in enumerate(pairs):
            where = key if pairs is not v else f"{key}[{i}]"
            self.series(p, where, length=2)
            if not p[0] < p[1]:
                self.fail(where, f"must be [low, high] with low < high, got {p!r}")

    def pose(self, tab, name, where="") -> None:
        v, key = self.get(tab, name, where)
        self.series(v, key, length=3)

    def displacement(self, tab, name, where="") -> None:
        d = self.table(tab, name, where)
        for k in POSE:
            self.number(d, k, f"{where}.{name}" if where else name)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _finite(v) -> bool:
    try:
        return math.isfinite(v)
    except OverflowError:  # an integer literal too large for a float
        return False


def _kind(v) -> str:
    """A value as the error shows it: its JSON type, and the value when short."""
    names = {str: "a string", bool: "a boolean", list: "a list", dict: "a table", type(None): "null"}
    kind = names.get(type(v), type(v).__name__)
    text = repr(v) if not isinstance(v, (*SEQUENCE, dict)) else ""
    return f"{kind} {text}" if text and len(text) <= 40 else kind


def _shape(v) -> str:
    return f"a list of {len(v)}" if isinstance(v, SEQUENCE) else _kind(v)


def check_structure(data: dict, source) -> Layout:
    """Check the structure of a solution or plan file (see the module docstring).

    Parameters
    ----------
    data : dict
        The parsed file (``solution.load_json``: the schema is already checked).
    source : str or path
        Names the file in errors.

    Returns
    -------
    Layout
        What the file holds (kind, curve and sample sizes).

    Raises
    ------
    InputError
        ``FILE: key KEY: reason`` for the first key of the wrong type or size.
    """
    rd = _Reader(source)
    plan_file = data.get("requested_family") == "plan"
    _system_table(rd, rd.table(data, "system"), "system")
    prob = rd.table(data, "problem")
    _problem(rd, prob, plan_file)
    rd.string(data, "problem_sha256")
    status = rd.table(data, "status")
    success = rd.boolean(status, "success", "status")
    rd.string(status, "return_status", "status")
    rd.integer(status, "iterations", "status", high=2**63)
    rd.number(status, "solve_time_s", "status", low=0.0)
    rd.string(status, "start", "status", optional=True)
    rd.string(data, "requested_family", choices=REQUESTED_FAMILIES + ("plan",))
    if plan_file:
        plan = rd.table(data, "plan")
        phases = _plan_table(rd, plan, success)
        if not success or not phases:
            there = [k for k in MOTION_KEYS if k in data]
            if there:
                what = "a failed plan" if not success else "an empty plan (no phases)"
                rd.fail(there[0], f"{what} stores no motion, but the file has {', '.join(there)}")
            return Layout("failed plan" if not success else "empty plan")
        total = sum(p["cycles"] for p in phases)
        if total > MAX_CYCLES:
            rd.fail("plan.phases", f"the phases' cycles add up to {total}; at most {MAX_CYCLES} "
                                   "(snakeplan's bound on the cycles of a motion)")
        cycles = rd.integer(data, "cycles", low=1, high=1)
        grid_bound = MAX_INTERVALS * total
    else:
        cycles = rd.integer(data, "cycles", low=1, high=MAX_CYCLES)
        grid_bound = MAX_INTERVALS
    rd.number(data, "period", positive=True)
    rd.number(data, "objective")
    rd.string(data, "family", choices=MEASURED_FAMILIES)
    ph = rd.table(data, "phases")
    for k in ("I_geo", "I_dyn"):
        v, key = rd.get(ph, k, "phases")
        rd.series(v, key, length=3)
    rd.displacement(data, "displacement")
    rd.number(data, "rho_max_abs", low=0.0)
    pred = rd.table(data, "predicted")
    rd.displacement(pred, "displacement", "predicted")
    violations = rd.table(data, "violations")
    for k in violations:
        rd.number(violations, k, "violations")
    col = rd.table(data, "collocation")
    v, key = rd.get(col, "grid", "collocation")
    N = rd.series(v, key, bound=grid_bound, low=MIN_INTERVALS)
    if not plan_file and N * cycles > MAX_TRANSCRIBED_INTERVALS:  # the NLP transcribed every cycle
        rd.fail(key, f"{N} intervals x {cycles} cycles = {N * cycles} transcribed intervals; at most "
                     f"{MAX_TRANSCRIBED_INTERVALS} (snakeplan's bound on this size)")
    if v[0] != 0 or any(b <= a for a, b in pairwise(v)):
        rd.fail(key, "must start at 0 and increase strictly")
    if v[-1] >= data["period"]:
        rd.fail(key, f"must end before the period ({data['period']!r} s), got {v[-1]!r}")
    names = _base_names(rd, col)
    for k in ("r", "rdot"):
        v, key = rd.get(col, k, "collocation")
        rd.matrix(v, key, N, len(names))
    if not plan_file:
        _solution_extras(rd, data, col, pred, N, cycles)
    n = _samples(rd, rd.table(data, "samples"), names, cycles * data["period"])
    return Layout("plan" if plan_file else "solution", N, cycles, names, n)


def _system_table(rd, sysd, where):
    """``{name, params, robot?}``: a built-in by name and parameters, or a robot table."""
    rd.string(sysd, "name", where)
    params = rd.table(sysd, "params", where)
    for k in params:
        rd.number(params, k, f"{where}.params")
    rd.table(sysd, "robot", where, optional=True)  # its contents: systems.custom.robot_from_data
    return sysd


def _problem(rd, prob, plan_file):
    rd.string(prob, "name", "problem")
    rd.string(prob, "description", "problem", optional=True)
    _system_table(rd, rd.table(prob, "system", "problem"), "problem.system")
    g = rd.table(prob, "gait", "problem")
    rd.string(g, "family", "problem.gait", choices=REQUESTED_FAMILIES)
    rd.number(g, "period", "problem.gait", positive=True)
    rd.integer(g, "cycles", "problem.gait", low=1, high=MAX_CYCLES)
    rd.number(g, "rho0", "problem.gait")
    rd.boolean(g, "steady", "problem.gait")
    rd.boolean(g, "retrace", "problem.gait")
    rest, key = rd.get(g, "rest_at", "problem.gait", optional=True)
    if rest is not None:
        rd.series(rest, key, low=1, bound=64)
    f = rd.number(g, "kinodynamic_fraction", "problem.gait", low=0.0)
    if f >= 0.5:
        rd.fail("problem.gait.kinodynamic_fraction", f"must be < 0.5, got {f!r}")
    tr = rd.table(prob, "transcription", "problem")
    rd.integer(tr, "intervals", "problem.transcription", low=MIN_INTERVALS, high=MAX_INTERVALS)
    rd.integer(tr, "degree", "problem.transcription", low=1, high=MAX_DEGREE)
    rd.string(tr, "scheme", "problem.transcription")
    o = rd.table(prob, "objective", "problem")
    mx = rd.string(o, "maximize", "problem.objective", nullable=True)
    target, key = rd.get(o, "target", "problem.objective")
    if (mx is None) == (target is None):
        rd.fail("problem.objective", "needs exactly one of maximize and target")
    if mx is not None and mx.lstrip("-") not in POSE:
        rd.fail("problem.objective.maximize", f"must be x, y or theta (optionally '-'), got {mx!r}")
    if target is not None:
        rd.series(target, key, length=3)
    rd.string(o, "target_mode", "problem.objective", choices=("equality", "least_squares"))
    v, key = rd.get(o, "target_weights", "problem.objective")
    rd.series(v, key, length=3)
    rd.boolean(o, "per_cycle", "problem.objective")
    rd.number(o, "effort", "problem.objective", low=0.0)
    lim = rd.table(prob, "limits", "problem")
    for k in ("alpha", "alpha_dot", "alpha_ddot"):
        v, key = rd.get(lim, k, "problem.limits")
        rd.box(v, key, nullable=k == "alpha_ddot")
    rd.number(lim, "singularity_margin", "problem.limits", low=0.0)
    rd.number(lim, "rho_max", "problem.limits", positive=True, nullable=True)
    rd.table(prob, "solver", "problem")  # how the optimum was searched for: informational
    for k in ("constraints", "costs"):
        v, key = rd.get(prob, k, "problem")
        if not isinstance(v, SEQUENCE) or not all(isinstance(c, dict) and isinstance(c.get("name"), str) for c in v):
            rd.fail(key, f"must be a list of tables with a name, got {_kind(v)}")
    if plan_file:
        goal = rd.table(prob, "goal", "problem")
        rd.pose(goal, "pose", "problem.goal")
        rd.pose(goal, "start", "problem.goal")
        rd.number(goal, "tolerance", "problem.goal", positive=True)
        _obstacles(rd, goal, "problem.goal")
        rd.string(goal, "keep_out", "problem.goal", choices=("origin", "wheels"))
        fams, key = rd.get(goal, "families", "problem.goal")
        if not (isinstance(fams, SEQUENCE) and all(isinstance(f, str) for f in fams)):
            rd.fail(key, f"must be a list of family names, got {_kind(fams)}")
        rd.integer(goal, "max_cycles", "problem.goal", low=1, high=MAX_PLAN_CYCLES)
        junction, key = rd.get(goal, "junction", "problem.goal", optional=True)
        if junction is not None:
            rd.series(junction, key, low=1, bound=64)


def _obstacles(rd, tab, where):
    v, key = rd.get(tab, "obstacles", where)
    if not isinstance(v, SEQUENCE):
        rd.fail(key, f"must be a list of [x, y, radius], got {_kind(v)}")
    for i, ob in enumerate(v):
        rd.series(ob, f"{key}[{i}]", length=3)
        if not ob[2] > 0:
            rd.fail(f"{key}[{i}]", f"an obstacle's radius must be > 0, got {ob[2]!r}")
    return v


def _plan_table(rd, plan, success) -> list:
    """The ``plan`` table; returns its phases (empty for a failed or an empty plan)."""
    rd.string(plan, "message", "plan", optional=True)
    if not success:
        return []
    rd.pose(plan, "goal", "plan")
    rd.pose(plan, "start", "plan")
    rd.number(plan, "tolerance", "plan", positive=True)
    _obstacles(rd, plan, "plan")
    rd.string(plan, "keep_out", "plan", choices=("origin", "wheels"))
    v, key = rd.get(plan, "phases", "plan")
    if not isinstance(v, SEQUENCE):
        rd.fail(key, f"must be a list of tables, got {_kind(v)}")
    if len(v) > MAX_CYCLES:  # every phase has at least one cycle
        rd.fail(key, f"must have at most {MAX_CYCLES} phases, got {len(v)}")
    for i, p in enumerate(v):
        where = f"{key}[{i}]"
        if not isinstance(p, dict):
            rd.fail(where, f"must be a table, got {_kind(p)}")
        rd.string(p, "family", where, choices=PLAN_FAMILIES)
        rd.integer(p, "cycles", where, low=1, high=MAX_PLAN_CYCLES)
        rd.number(p, "period", where, positive=True)
        rd.number(p, "t_start", where, low=0.0)
        rd.number(p, "t_end", where, positive=True)
        rd.pose(p, "leg", where)
        rd.pose(p, "pose_start", where)
    return v


def _base_names(rd, col) -> tuple:
    v, key = rd.get(col, "base_names", "collocation")
    if not (isinstance(v, SEQUENCE) and v and all(isinstance(n, str) and n.isidentifier() for n in v)) \
            or len(set(v)) != len(v) or len(v) > 64:
        rd.fail(key, f"must be a list of distinct names, got {_kind(v)}")
    return tuple(v)


def _solution_extras(rd, data, col, pred, N, C):
    """What a solution file stores beyond a plan: the NLP's fiber states and predictions."""
    d = rd.integer(col, "degree", "collocation", low=1, high=MAX_DEGREE)
    rd.string(col, "points", "collocation")
    v, key = rd.get(col, "tau", "collocation")
    rd.series(v, key, length=d + 1)
    names, key = rd.get(col, "state_names", "collocation")
    if not (isinstance(names, SEQUENCE) and names and all(isinstance(n, str) for n in names)) \
            or len(set(names)) != len(names) or len(names) > 64:
        rd.fail(key, f"must be a list of distinct names, got {_kind(names)}")
    for req in ("x", "y", "theta", "I_geo1", "I_geo2", "I_geo3"):
        if req not in names:
            rd.fail(key, f"must name the state {req!r}")
    states = rd.table(col, "states", "collocation")
    if sorted(states) != sorted(names):
        rd.fail("collocation.states", f"must hold exactly the states {names}, got {sorted(states)}")
    for name in names:  # (C, N, d + 1) each
        where = f"collocation.states.{name}"
        s = states[name]
        if not isinstance(s, SEQUENCE) or len(s) != C:
            rd.fail(where, f"must be {C} cycles of {N} intervals of {d + 1} values, got {_shape(s)}")
        for c, cyc in enumerate(s):
            rd.matrix(cyc, f"{where}[{c}]", N, d + 1)
    v, key = rd.get(col, "z_end", "collocation")
    rd.series(v, key, length=len(names))
    for k in ("I_geo", "I_dyn"):
        v, key = rd.get(pred, k, "predicted")
        rd.series(v, key, length=3)
    rd.number(pred, "rho_max_abs", "predicted", low=0.0)


def _samples(rd, smp, names, t_end) -> int:
    """Every series as long as ``samples.t``, which runs forward within [0, cycles period]."""
    v, key = rd.get(smp, "t", "samples")
    n = rd.series(v, key, bound=MAX_SAMPLES, low=2)
    if any(b <= a for a, b in pairwise(v)):
        rd.fail(key, "must increase strictly")
    slack = 1e-9 * max(1.0, t_end)
    if v[0] < -slack or v[-1] > t_end + slack:
        rd.fail(key, f"must lie within [0, {t_end!r}] s (cycles x period), got [{v[0]!r}, {v[-1]!r}]")
    for k in (*names, *(f"{b}_dot" for b in names), "rho", *POSE):
        s, key = rd.get(smp, k, "samples")
        rd.series(s, key, length=n)
    return n
