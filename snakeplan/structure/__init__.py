"""The structure of a solution or plan file, checked by type and size before any work.

A file is untrusted input (docs/verification.md): :func:`check_structure` reads every key that
:func:`snakeplan.verify` (or :meth:`snakeplan.solution.Solution.from_data`) will use and
refuses, with one :class:`~snakeplan.errors.InputError` of the form ``FILE: key KEY: reason``,

* a value of the wrong JSON type (``"L": "0.5"`` is a string, not a number; ``true`` is not
  a number either), a non-finite number (``1e999`` parses as infinity);
* a size beyond the bounds of :mod:`snakeplan.bounds` (cycles, collocation intervals,
  samples), before any array of that size is made or any integration is started;
* arrays whose lengths disagree (samples of different lengths, knots that do not match the
  grid or the base names, collocated states that do not match cycles x intervals x nodes);
* a value no writer produces and that would make the checks meaningless or overflow them:
  knots beyond MAX_ANGLE, MAX_RATE, limits boxes beyond LIMIT_BOUNDS, a plan's tolerance
  outside (0, MAX_PLAN_TOLERANCE] or a pose beyond MAX_POSE, negative constraint
  violations, a success without a converged status, collocation points ``tau`` that are not
  those of the stated degree and scheme.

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

Values are checked here for type, size and range only; whether they are *right* is for the
checks of :func:`snakeplan.verify`. This module needs no jsonschema at run time and no
optimizer. The plan table's structure is in :mod:`snakeplan.structure.plan`, the reader in
:mod:`snakeplan.structure.reader`.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from ..bounds import (
    MAX_CYCLES,
    MAX_DEGREE,
    MAX_INTERVALS,
    MAX_SAMPLES,
    MAX_TRANSCRIBED_INTERVALS,
)
from .plan import goal_structure, plan_structure
from .reader import (
    EFFORT_KINDS,
    MAX_ANGLE,
    MAX_POWER,
    MAX_RATE,
    MAX_TORQUE,
    MAX_WORK,
    PLAN_FAMILIES,
    POSE,
    SEQUENCE,
    _kind,
    _Reader,
    _shape,
)

#: Families a problem may request, and the labels a measurement gives (simulate.classify).
REQUESTED_FAMILIES = ("kinematic", "dynamic", "kinodynamic", "free")
MEASURED_FAMILIES = ("kinematic", "dynamic", "kinodynamic", "none")
#: Fewest knots of a curve (Problem: intervals >= 4).
MIN_INTERVALS = 4
#: Keys a plan stores only with a curve: an empty or failed plan has none of them.
MOTION_KEYS = ("objective", "period", "cycles", "family", "phases", "displacement", "rho_max_abs", "predicted",
               "collocation", "samples")

#: Largest |bound| of each limits box: as far as the stored curve may reach (the angle and
#: rate bounds above; accelerations: MAX_RATE over the shortest period, 1e9 rad/s^2). A box
#: wider than that constrains nothing a file can hold, and is refused as absurd.
LIMIT_BOUNDS = {"alpha": MAX_ANGLE, "alpha_dot": MAX_RATE, "alpha_ddot": 1e9, "torque": MAX_TORQUE}
#: Longest solve a file may report (s): 1e7 s is 116 days.
MAX_SOLVE_TIME = 1e7
#: The only status of a success (Solution and planning.plan_to_dict set success only with it).
CONVERGED = "Solve_Succeeded"
#: Collocation schemes (schema.values.SCHEMES); ``tau`` is their points to TAU_TOL (numpy's and
#: CasADi's agree to 1e-15 for degrees 1-9).
SCHEMES, TAU_TOL = ("radau", "legendre"), 1e-12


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


def check_structure(data: dict, source) -> Layout:
    """Check the structure of a solution or plan file (see the module docstring).

    Parameters
    ----------
    data : dict
        The parsed file (``snakeplan.files.load_json``: the schema is already checked).
    source : str or os.PathLike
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
    rd.string(data, "snakeplan_version")
    _system_table(rd, rd.table(data, "system"), "system")
    prob = rd.table(data, "problem")
    _problem(rd, prob, plan_file)
    rd.string(data, "problem_sha256")
    success = _status(rd, rd.table(data, "status"))
    rd.string(data, "requested_family", choices=REQUESTED_FAMILIES + ("plan",))
    if plan_file:
        plan = rd.table(data, "plan")
        phases = plan_structure(rd, plan, success)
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
    rd.number(data, "work", low=0.0, optional=True)  # (J; files of an older writer have none)
    pred = rd.table(data, "predicted")
    rd.displacement(pred, "displacement", "predicted")
    violations = rd.table(data, "violations")
    for k in violations:  # the NLP's residuals: absolute values
        rd.number(violations, k, "violations", low=0.0)
    col = rd.table(data, "collocation")
    rd.string(col, "form", "collocation")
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
    for k, high in (("r", MAX_ANGLE), ("rdot", MAX_RATE)):
        v, key = rd.get(col, k, "collocation")
        rd.matrix(v, key, N, len(names), high=high)
    if not plan_file:
        _solution_extras(rd, data, col, pred, N, cycles)
    n = _samples(rd, rd.table(data, "samples"), names, cycles * data["period"])
    return Layout("plan" if plan_file else "solution", N, cycles, names, n)


def _status(rd, status) -> bool:
    """Check IPOPT's account of the run and return its success (only with the converged status)."""
    success = rd.boolean(status, "success", "status")
    ret = rd.string(status, "return_status", "status")
    if success and ret != CONVERGED:
        rd.fail("status.return_status", f"must be {CONVERGED!r} when status.success is true, got {ret!r}")
    rd.integer(status, "iterations", "status", high=2**63)
    rd.number(status, "solve_time_s", "status", low=0.0, high=MAX_SOLVE_TIME)
    rd.string(status, "start", "status", optional=True)
    return success


def _system_table(rd, sysd, where):
    """Check a system table ``{name, params, robot?}``: a built-in by name and parameters, or a robot table."""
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
        rd.series(rest, key, low=1, bound=64, high=MAX_ANGLE)
    f = rd.number(g, "kinodynamic_fraction", "problem.gait", low=0.0)
    if f >= 0.5:
        rd.fail("problem.gait.kinodynamic_fraction", f"must be < 0.5, got {f!r}")
    tr = rd.table(prob, "transcription", "problem")
    rd.integer(tr, "intervals", "problem.transcription", low=MIN_INTERVALS, high=MAX_INTERVALS)
    rd.integer(tr, "degree", "problem.transcription", low=1, high=MAX_DEGREE)
    rd.string(tr, "scheme", "problem.transcription", choices=SCHEMES)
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
    rd.string(o, "effort_kind", "problem.objective", choices=EFFORT_KINDS, optional=True)
    rd.number(o, "work_smoothing", "problem.objective", positive=True, optional=True)
    lim = rd.table(prob, "limits", "problem")
    for k, high in LIMIT_BOUNDS.items():
        # the torque box is newer than the format: a file without it has no torque limit
        v, key = rd.get(lim, k, "problem.limits", optional=k == "torque")
        rd.box(v, key, nullable=k in ("alpha_ddot", "torque"), high=high)
    rd.number(lim, "singularity_margin", "problem.limits", low=0.0)
    rd.number(lim, "rho_max", "problem.limits", positive=True, nullable=True)
    rd.number(lim, "power", "problem.limits", positive=True, high=MAX_POWER, optional=True)
    rd.number(lim, "work", "problem.limits", positive=True, high=MAX_WORK, optional=True)
    rd.table(prob, "solver", "problem")  # how the optimum was searched for: informational
    for k in ("constraints", "costs"):
        v, key = rd.get(prob, k, "problem")
        if not isinstance(v, SEQUENCE) or not all(isinstance(c, dict) and isinstance(c.get("name"), str) for c in v):
            rd.fail(key, f"must be a list of tables with a name, got {_kind(v)}")
    if plan_file:
        goal_structure(rd, rd.table(prob, "goal", "problem"))


def _base_names(rd, col) -> tuple:
    v, key = rd.get(col, "base_names", "collocation")
    if not (isinstance(v, SEQUENCE) and v and all(isinstance(n, str) and n.isidentifier() for n in v)) \
            or len(set(v)) != len(v) or len(v) > 64:
        rd.fail(key, f"must be a list of distinct names, got {_kind(v)}")
    return tuple(v)


def _solution_extras(rd, data, col, pred, N, C):
    """Check what a solution file stores beyond a plan: the NLP's fiber states and predictions."""
    d = rd.integer(col, "degree", "collocation", low=1, high=MAX_DEGREE)
    scheme = rd.string(col, "points", "collocation", choices=SCHEMES)
    v, key = rd.get(col, "tau", "collocation")
    rd.series(v, key, length=d + 1)
    _tau(rd, v, key, d, scheme)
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


def collocation_points(degree: int, scheme: str) -> np.ndarray:
    """Return the collocation points [0, tau_1, ..., tau_d] on [0, 1] of a degree and scheme.

    Computed here (not by CasADi): Gauss-Legendre, the roots of P_d; Radau IIA (right), the
    roots of P_d - P_{d-1}, which include x = 1.

    Parameters
    ----------
    degree : int
        d, the number of collocation points (>= 1).
    scheme : str
        ``"legendre"`` (Gauss-Legendre); any other (``"radau"``) gives the Radau IIA points.

    Returns
    -------
    (d + 1,) ndarray
        0 and the d points, increasing, mapped from [-1, 1] to [0, 1].
    """
    if scheme == "legendre":
        x = np.polynomial.legendre.leggauss(degree)[0]
    else:
        c = np.zeros(degree + 1)
        c[degree], c[degree - 1] = 1.0, -1.0
        x = np.sort(np.real(np.polynomial.legendre.legroots(c)))
    return np.concatenate([[0.0], (x + 1.0) / 2.0])


def _tau(rd, tau, key, degree, scheme):
    """Check ``collocation.tau``: 0 and the points of the stated degree and scheme, increasing in [0, 1]."""
    if tau[0] != 0 or tau[-1] > 1 or any(b <= a for a, b in pairwise(tau)):
        rd.fail(key, f"must start at 0 and increase strictly within [0, 1], got {tau!r}")
    err = float(np.max(np.abs(np.asarray(tau, dtype=float) - collocation_points(degree, scheme))))
    if not err <= TAU_TOL:
        rd.fail(key, f"must be 0 and the {scheme} points of degree {degree} (to {TAU_TOL:g}); "
                     f"differs by {err:.1e}")


def _samples(rd, smp, names, t_end) -> int:
    """Check that every series is as long as ``samples.t``, which runs forward within [0, cycles period].

    Returns that length.
    """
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
    for k in (*(f"tau_{b}" for b in names), "power"):  # (N m, W; an older writer's files have none)
        s, key = rd.get(smp, k, "samples", optional=True)
        if s is not None:
            rd.series(s, key, length=n)
    return n


__all__ = ["MAX_ANGLE", "PLAN_FAMILIES", "POSE", "SEQUENCE", "Layout", "check_structure", "collocation_points"]
