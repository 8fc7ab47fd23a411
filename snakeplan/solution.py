"""Solution of a gait design problem: named arrays, metrics, re-simulation, JSON files.

A :class:`Solution` holds the optimizer's iterate as named arrays (knots of the base curve,
collocated fiber states), IPOPT's status, the NLP's predicted metrics, and the metrics
measured by re-simulating the curve with :func:`snakeplan.evaluate`. ``save``/``load`` use
the schema-versioned JSON of DESIGN §5, written atomically; NaN and Inf are refused.

The file form (:meth:`Solution.to_dict`, ``save``, ``load``, ``from_data``, :data:`SCHEMA`,
:func:`problem_sha256`, :func:`json_schema`) is :mod:`snakeplan.solution_file`'s, re-exported
here.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType

import numpy as np

from .errors import InputError
from .gaits import HermiteGait
from .polynomials import lagrange_values
from .schema.problem import Problem
from .simulate import FamilyTolerances
from .solution_file import SCHEMA, SolutionFile, json_schema, problem_sha256

#: Family tolerances for optimized gaits. Between collocation points a purely kinematic
#: curve leaves the rho_dot = 0 fields by the discretisation error, so rho re-simulated on a
#: dense grid is ~1e-5, against rho ~ 5-10 in the optimized dynamic gaits at the default
#: limits: 1e-4 is a relative 1e-5. The phase tolerances are the I_GEO error of the
#: zero-area constraint at N = 60 (~1e-4) with a margin.
SOLUTION_FAMILY_TOL = FamilyTolerances(rho=1e-4, geo=1e-3, dyn=1e-3)

#: A named constraint group counts as violated above this (absolute, in its own units).
FEASIBILITY_TOL = 1e-6


#: IPOPT's return statuses in words (:attr:`Solution.message`); others are shown as they are.
STATUS_WORDS = {
    "Solve_Succeeded": "IPOPT converged to a local optimum",
    "Solved_To_Acceptable_Level": "IPOPT stopped at a point that is acceptable but not optimal",
    "Maximum_Iterations_Exceeded": "IPOPT reached its iteration limit",
    "Maximum_WallTime_Exceeded": "IPOPT reached its wall-time limit",
    "Maximum_CpuTime_Exceeded": "IPOPT reached its CPU-time limit",
    "Infeasible_Problem_Detected": "IPOPT found the constraints locally infeasible",
    "Restoration_Failed": "IPOPT's feasibility restoration failed",
    "Error_In_Step_Computation": "IPOPT could not compute a step",
    "Search_Direction_Becomes_Too_Small": "IPOPT's search direction became too small",
    "Diverging_Iterates": "IPOPT's iterates diverged",
    "Invalid_Number_Detected": "the model returned NaN or Inf at an iterate",
    "User_Requested_Stop": "the solve was stopped",
    "Invalid_Option": "IPOPT refused an option",
    "Exception": "IPOPT stopped with an error",
}


def _frozen_array(value) -> np.ndarray:
    a = np.array(value, dtype=float)  # a copy: the caller's array stays the caller's
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False, repr=False)
class Solution(SolutionFile):
    """The result of :func:`snakeplan.solve`.

    Frozen: :func:`dataclasses.replace` gives a changed copy. The constructor copies the
    arrays (read-only), makes ``states`` and ``violations`` read-only mappings and converts
    the numbers to their types.

    The properties give the rest: :attr:`message` (the outcome in words), :attr:`predicted`
    (the NLP's own displacement, phases and max abs(rho)), :attr:`motion` (the re-simulated
    motion, ``evaluate`` along :meth:`to_gait`), :attr:`family`, :attr:`displacement`.

    Attributes
    ----------
    problem : Problem
        The problem solved.
    system : MixedSystem
        The system it was solved on.
    r, rdot : (N, m) ndarray
        Knot values (rad) and rates (rad/s) of the periodic C^1 cubic base curve.
    states : mapping of str -> (C, N, d + 1) ndarray
        Collocated fiber states by name (rho, eta, x, y, theta, I_geo1.., I_dyn1..), at the
        d + 1 nodes of each of the N intervals of each of the C cycles.
    state_names : tuple of str
        The names of ``states`` in the order of ``z_end``.
    z_end : (n_z,) ndarray
        The states at the end of the motion.
    tau : (d + 1,) ndarray
        The collocation nodes of an interval, tau_0 = 0.
    objective : float
        The NLP's objective at the returned iterate.
    success : bool
        IPOPT converged (``Solve_Succeeded``) to a finite objective, and nothing since has
        marked the result failed.
    return_status : str
        IPOPT's return status (also :attr:`status`).
    iterations : int
        IPOPT's iterations.
    solve_time, build_time, function_time : float
        Wall time (s) of IPOPT, of building the NLP and solver, and of the function
        evaluations inside IPOPT.
    violations : mapping of str -> float
        Largest violation of each named constraint group at the returned iterate.
    x, lam_x, lam_g : ndarray or None
        The iterate and its multipliers (for warm starts; not in files).
    start : str
        Which starting point gave this result.
    starts_tried : int
        How many starting points were solved.
    detail : str
        What else is known of the outcome (IPOPT's own error text, or why the result was
        marked failed after the solve); part of :attr:`message`.
    """

    problem: Problem
    system: object
    r: np.ndarray
    rdot: np.ndarray
    states: Mapping
    state_names: tuple
    z_end: np.ndarray
    tau: np.ndarray
    objective: float
    success: bool
    return_status: str
    iterations: int
    solve_time: float
    build_time: float = 0.0
    function_time: float = 0.0
    violations: Mapping = field(default_factory=dict)
    x: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    lam_g: np.ndarray | None = None
    start: str = ""
    starts_tried: int = 1
    detail: str = ""

    def __post_init__(self):
        """Freeze the arrays and mappings and convert the numbers to their types.

        The arrays are copied as read-only float arrays, ``states`` and ``violations``
        become read-only mappings (of str to float for ``violations``).
        """
        put = functools.partial(object.__setattr__, self)
        for name in ("r", "rdot", "z_end", "tau"):
            put(name, _frozen_array(getattr(self, name)))
        put("states", MappingProxyType({k: _frozen_array(v) for k, v in self.states.items()}))
        put("state_names", tuple(self.state_names))
        put("violations", MappingProxyType({str(k): float(v) for k, v in dict(self.violations or {}).items()}))
        put("objective", float(self.objective))
        put("success", bool(self.success))
        put("return_status", str(self.return_status))
        put("iterations", int(self.iterations))
        for name in ("solve_time", "build_time", "function_time"):
            put(name, float(getattr(self, name)))
        put("starts_tried", int(self.starts_tried))

    @property
    def status(self) -> str:
        """IPOPT's return status (as scipy's results name it).

        Returns
        -------
        str
            :attr:`return_status`.
        """
        return self.return_status

    @property
    def message(self) -> str:
        """The outcome in words: IPOPT's status, and what else is known (:attr:`detail`).

        Returns
        -------
        str
            The status in words (:data:`STATUS_WORDS`) with the status itself, noting a
            converged result marked failed, then ``: detail`` when there is one.
        """
        words = STATUS_WORDS.get(self.return_status, "IPOPT returned")
        text = f"{words} ({self.return_status})"
        if self.return_status == "Solve_Succeeded" and not self.success:
            text += ", but the result is marked failed"
        return f"{text}: {self.detail}" if self.detail else text

    # -- the curve ----------------------------------------------------------------------------
    @property
    def period(self) -> float:
        """The gait's period T.

        Returns
        -------
        float
            The problem's period (s).
        """
        return float(self.problem.period)

    @property
    def cycles(self) -> int:
        """The cycles of the motion.

        Returns
        -------
        int
            The problem's cycles C.
        """
        return int(self.problem.cycles)

    @property
    def t_knots(self) -> np.ndarray:
        """The knot times of the base curve.

        Returns
        -------
        (N,) ndarray
            k T / N for k = 0 .. N - 1 (s).
        """
        return np.arange(self.r.shape[0]) * self.period / self.r.shape[0]

    def to_gait(self) -> HermiteGait:
        """Return the solution's base curve as a gait (exactly the NLP's polynomials).

        Returns
        -------
        HermiteGait
            The periodic cubic Hermite curve through the knots ``r``, ``rdot`` at
            :attr:`t_knots`, of period T.
        """
        return HermiteGait(np.append(self.t_knots, self.period), self.r, self.rdot,
                           name=f"{self.problem.name}-solution")

    def sample(self, t) -> dict:
        """Return named signals at times ``t`` from the collocation polynomials.

        The base from the cubic, the fiber states from their Lagrange interpolants (rho 0
        when the system has no momentum).

        Parameters
        ----------
        t : float or (n,) array_like
            Times (s, over all cycles), in [0, C T].

        Returns
        -------
        dict of str -> (n,) ndarray
            ``t``; each base variable NAME (rad) with ``NAME_dot`` (rad/s) and ``NAME_ddot``
            (rad/s^2); each fiber state by its name (:attr:`state_names`); ``rho``.

        Raises
        ------
        InputError
            If a time lies outside [0, C T].
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        N = self.r.shape[0]
        h = self.period / N
        total = self.cycles * self.period
        if np.any(t < -1e-12) or np.any(t > total + 1e-12):
            raise InputError(f"sample times must lie in [0, {total:g}] s")
        gait = self.to_gait()
        r, rd, rdd = gait.sample(np.mod(t, self.period))
        out = {"t": t}
        for i, name in enumerate(self.system.base_names):
            out[name], out[f"{name}_dot"], out[f"{name}_ddot"] = r[:, i], rd[:, i], rdd[:, i]
        idx = np.minimum((t / h).astype(int), self.cycles * N - 1)
        c, k = idx // N, idx % N
        s = t / h - idx
        basis = lagrange_values(self.tau, s)  # (n, d+1)
        for name in self.state_names:
            vals = self.states[name][c, k]  # (n, d+1)
            out[name] = np.sum(basis * vals, axis=1)
        if "rho" not in out:
            out["rho"] = np.zeros_like(t)
        return out

    # -- metrics -------------------------------------------------------------------------------
    @property
    def predicted(self) -> dict:
        """The NLP's own prediction of the motion, from the states at its end.

        Returns
        -------
        dict
            ``displacement`` ({``x``, ``y``: m, ``theta``: rad}), ``I_geo`` and ``I_dyn``
            (three values each, m, m, rad; I_DYN 0 where the NLP has no I_DYN states) and
            ``rho_max_abs`` (the largest |rho| at the collocation points; 0 without rho).
        """
        z = dict(zip(self.state_names, self.z_end))
        return {
            "displacement": {"x": z["x"], "y": z["y"], "theta": z["theta"]},
            "I_geo": [z[f"I_geo{i}"] for i in (1, 2, 3)],
            "I_dyn": [z.get(f"I_dyn{i}", 0.0) for i in (1, 2, 3)],
            "rho_max_abs": float(np.max(np.abs(self.states["rho"]))) if "rho" in self.states else 0.0,
        }

    @cached_property
    def motion(self):
        """The re-simulated motion: evaluate() along the solution's curve.

        The reduced model over the problem's cycles from its rho0, classified with
        :data:`SOLUTION_FAMILY_TOL`; computed once.

        Returns
        -------
        Motion
            The motion (:func:`snakeplan.simulate.evaluate`).
        """
        from .simulate import evaluate

        return evaluate(self.system, self.to_gait(), cycles=self.cycles, rho0=self.problem.rho0,
                        family_tol=SOLUTION_FAMILY_TOL)

    @property
    def family(self) -> str:
        """The measured family (from the re-simulation).

        Returns
        -------
        str
            The gait family of :attr:`motion`.
        """
        return self.motion.family

    @property
    def displacement(self):
        """The measured displacement (from the re-simulation).

        Returns
        -------
        Displacement
            The net displacement x, y (m) and theta (rad) of :attr:`motion`.
        """
        return self.motion.displacement

    def most_violated(self, count: int = 3) -> list[tuple[str, float]]:
        """Return the named constraint groups most violated at the returned iterate.

        Only groups violated by more than FEASIBILITY_TOL count.

        Parameters
        ----------
        count : int
            The most groups returned.

        Returns
        -------
        list of (str, float)
            (name, largest violation) of each, the most violated first.
        """
        bad = sorted(((v, k) for k, v in self.violations.items() if v > FEASIBILITY_TOL), reverse=True)
        return [(k, v) for v, k in bad[:count]]

    def __repr__(self) -> str:
        """Return a one-line summary: name, success, status, iterations and objective."""
        return (f"<Solution {self.problem.name}: success={self.success} status={self.return_status} "
                f"iterations={self.iterations} objective={self.objective:.6g}>")


__all__ = ["SCHEMA", "Solution", "json_schema", "problem_sha256"]
