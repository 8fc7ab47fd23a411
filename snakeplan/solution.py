"""Solution of a gait design problem: named arrays, metrics, re-simulation, JSON files.

A :class:`Solution` holds the optimizer's iterate as named arrays (knots of the base curve,
collocated fiber states), IPOPT's status, the NLP's predicted metrics, and the metrics
measured by re-simulating the curve with :func:`snakeplan.evaluate`. ``save``/``load`` use
the schema-versioned JSON of DESIGN §5, written atomically; NaN and Inf are refused.
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType

import numpy as np

from ._version import __version__
from .errors import InputError
from .files import load_json, write_json
from .gaits import HermiteGait
from .polynomials import lagrange_values
from .schema.problem import Problem
from .simulate import FamilyTolerances

SCHEMA = "snakeplan.solution/1"

#: Family tolerances for optimized gaits. Between collocation points a purely kinematic
#: curve leaves the rho_dot = 0 fields by the discretisation error, so rho re-simulated on a
#: dense grid is ~1e-5, against rho ~ 5-10 in the optimized dynamic gaits at the default
#: limits: 1e-4 is a relative 1e-5. The phase tolerances are the I_GEO error of the
#: zero-area constraint at N = 60 (~1e-4) with a margin.
SOLUTION_FAMILY_TOL = FamilyTolerances(rho=1e-4, geo=1e-3, dyn=1e-3)

#: A named constraint group counts as violated above this (absolute, in its own units).
FEASIBILITY_TOL = 1e-6



def problem_sha256(problem_dict: dict) -> str:
    """Return the SHA-256 of a problem's data: the identity a solution file records.

    The data's JSON text with sorted keys (NaN and Inf refused), UTF-8.

    Parameters
    ----------
    problem_dict : dict
        The problem as plain data (:meth:`~snakeplan.schema.problem.Problem.to_dict`).

    Returns
    -------
    str
        The digest, 64 hex digits.

    Raises
    ------
    ValueError
        If the data holds NaN or Inf.
    """
    return hashlib.sha256(json.dumps(problem_dict, sort_keys=True, allow_nan=False).encode()).hexdigest()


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
class Solution:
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

    # -- files ---------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Return the solution as the data of a ``snakeplan.solution/1`` file (DESIGN §5).

        The problem, system, status, the measured metrics of the re-simulation (its samples,
        400 per cycle, are the file's grid), the NLP's predicted ones, the violations, the
        collocation iterate and the samples of the collocation polynomials.

        Returns
        -------
        dict
            JSON-ready data (NaN and Inf are refused when it is written).

        Raises
        ------
        SnakeplanError
            If the curve cannot be re-simulated (:attr:`motion`).
        """
        prob = self.problem.to_dict()
        m = self.motion  # simulate.SAMPLES_PER_CYCLE (400, DESIGN §5) points per cycle: the file's grid
        T, C = self.period, self.cycles
        t = m.t
        smp = self.sample(t)
        samples = {"t": t.tolist()}
        for name in self.system.base_names:
            samples[name] = smp[name].tolist()
            samples[f"{name}_dot"] = smp[f"{name}_dot"].tolist()
        samples["rho"] = (m.rho[:, 0] if m.rho.shape[1] else np.zeros_like(t)).tolist()
        for i, k in enumerate(("x", "y", "theta")):
            samples[k] = m.pose[:, i].tolist()
        pred = self.predicted
        return {
            "schema": SCHEMA,
            "snakeplan_version": __version__,
            "problem": prob,
            "problem_sha256": problem_sha256(prob),
            "system": {"name": self.system.name, "params": dict(self.system.params),
                       **({"robot": self.problem.robot} if self.problem.robot is not None else {})},
            "status": {"success": self.success, "return_status": self.return_status, "iterations": self.iterations,
                       "solve_time_s": self.solve_time, "start": self.start},
            "objective": self.objective,
            "period": T,
            "cycles": C,
            "requested_family": self.problem.family,
            "family": m.family,
            "phases": {"I_geo": m.I_geo.tolist(), "I_dyn": m.I_dyn.tolist()},
            "displacement": m.displacement.as_dict(),
            "rho_max_abs": m.rho_max_abs,
            "predicted": pred,
            "violations": dict(self.violations),
            "collocation": {
                "form": "periodic cubic Hermite base; Lagrange fiber states",
                "grid": self.t_knots.tolist(), "degree": int(len(self.tau) - 1), "points": self.problem.scheme,
                "tau": self.tau.tolist(), "base_names": list(self.system.base_names),
                "r": self.r.tolist(), "rdot": self.rdot.tolist(),
                "state_names": list(self.state_names),
                "states": {k: v.tolist() for k, v in self.states.items()}, "z_end": self.z_end.tolist(),
            },
            "samples": samples,
            "verification": {
                "resimulation": {
                    "displacement_error": float(np.max(np.abs(
                        m.displacement.as_array() - [pred["displacement"][k] for k in ("x", "y", "theta")]))),
                },
            },
        }

    def save(self, path) -> None:
        """Write the solution JSON atomically (temp file + rename); NaN/Inf are refused.

        Parameters
        ----------
        path : str or os.PathLike
            The JSON file to write.

        Raises
        ------
        InputError
            If the target may not be written (:func:`snakeplan.files.write_json`).
        SnakeplanError
            If a value is NaN or Inf, or the curve cannot be re-simulated.
        """
        write_json(path, self.to_dict())

    @classmethod
    def load(cls, path) -> Solution:
        """Read a solution file (rebuilding the system from its name and parameters).

        Parameters
        ----------
        path : str or os.PathLike
            The solution file.

        Returns
        -------
        Solution
            The solution (no iterate: ``x``, ``lam_x``, ``lam_g`` None).

        Raises
        ------
        InputError
            If the file cannot be read, is not a ``snakeplan.solution/1`` file, is a plan
            file, or its data is not valid.
        """
        return cls.from_data(load_json(path, SCHEMA), path)

    @classmethod
    def from_data(cls, data: dict, path="<solution data>") -> Solution:
        """Return a solution from the data of a solution file (``path`` names it in errors).

        Parameters
        ----------
        data : dict
            The parsed file (its schema already checked).
        path : str or os.PathLike
            Names the file in errors.

        Returns
        -------
        Solution
            The solution, its problem and system rebuilt from the data.

        Raises
        ------
        InputError
            If the data's structure is not valid, it is a plan file, or its problem, system
            or arrays are not valid.
        """
        from .structure import check_structure

        if check_structure(data, path).kind != "solution":
            raise InputError(f"{path}: a plan file, not a solution (read it with snakeplan verify)")
        try:
            problem = Problem.from_dict(data["problem"])
            col = data["collocation"]
            system = problem.build_system()
            st = data["status"]
            return cls(problem=problem, system=system, r=col["r"], rdot=col["rdot"],
                       states={k: np.asarray(v, dtype=float) for k, v in col["states"].items()},
                       state_names=col["state_names"], z_end=col["z_end"], tau=col["tau"],
                       objective=data["objective"], success=st["success"], return_status=st["return_status"],
                       iterations=st["iterations"], solve_time=st["solve_time_s"],
                       violations=data.get("violations", {}), start=st.get("start", ""))
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"{path}: not a valid {SCHEMA} file ({type(exc).__name__}: {exc})") from None


def json_schema() -> dict:
    """Return the JSON Schema (draft 2020-12) of a ``snakeplan.solution/1`` file.

    Of solution and plan files (``snakeplan/schema/solution-1.json``, shipped with the
    package). It is the file's shape, for other tools; :func:`snakeplan.verify` checks the
    numbers.

    Returns
    -------
    dict
        The schema document.
    """
    from importlib import resources

    return json.loads(resources.files("snakeplan.schema").joinpath("solution-1.json").read_text("utf-8"))


__all__ = ["SCHEMA", "Solution", "json_schema", "problem_sha256"]
