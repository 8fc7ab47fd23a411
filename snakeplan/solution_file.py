"""The file form of a solution: the ``snakeplan.solution/1`` data, written and read, and its JSON Schema.

:class:`SolutionFile`, the part of :class:`~snakeplan.solution.Solution` that is its file
(:meth:`~SolutionFile.to_dict`, :meth:`~SolutionFile.save`, :meth:`~SolutionFile.load`,
:meth:`~SolutionFile.from_data`): the schema-versioned JSON of DESIGN §5, written atomically,
NaN and Inf refused, read back with its structure checked first
(:func:`snakeplan.structure.check_structure`). Also the file's :data:`SCHEMA`, the identity
of the problem it records (:func:`problem_sha256`) and the published JSON Schema of solution
and plan files (:func:`json_schema`). :mod:`snakeplan.solution` re-exports them.
"""

from __future__ import annotations

import hashlib
import json
from typing import Self

import numpy as np

from ._version import __version__
from .errors import InputError
from .files import load_json, write_json
from .schema.problem import Problem

SCHEMA = "snakeplan.solution/1"


def motion_samples(motion, base_names, r, rdot) -> dict:
    """Return the ``samples`` table of a file: the motion on its own grid, as lists.

    Parameters
    ----------
    motion : Motion
        The re-simulated motion (its ``t``, ``rho``, ``pose``, ``tau`` and ``power``).
    base_names : sequence of str
        The base variables, in order.
    r, rdot : (n, m) ndarray
        The stored curve at ``motion.t`` (rad, rad/s).

    Returns
    -------
    dict
        ``t``; each base variable and its ``_dot``; ``rho``; ``x``, ``y``, ``theta``; each
        ``tau_<base variable>`` (N m) and ``power`` (W): the names the file format fixes.
    """
    t = motion.t
    samples = {"t": t.tolist()}
    for j, name in enumerate(base_names):
        samples[name] = r[:, j].tolist()
        samples[f"{name}_dot"] = rdot[:, j].tolist()
    samples["rho"] = (motion.rho[:, 0] if motion.rho.shape[1] else np.zeros_like(t)).tolist()
    for i, k in enumerate(("x", "y", "theta")):
        samples[k] = motion.pose[:, i].tolist()
    for j, name in enumerate(base_names):
        samples[f"tau_{name}"] = motion.tau[:, j].tolist()
    samples["power"] = motion.power.tolist()
    return samples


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


class SolutionFile:
    """The file form of a :class:`~snakeplan.solution.Solution` (a base class of it).

    Writes the solution as the data of a ``snakeplan.solution/1`` file and reads one back:
    the methods read the solution's fields and properties (its problem, system, curve,
    re-simulated motion and predicted metrics), and :meth:`from_data` builds the class it is
    called on.
    """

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
        names = self.system.base_names
        samples = motion_samples(m, names, np.column_stack([smp[n] for n in names]),
                                 np.column_stack([smp[f"{n}_dot"] for n in names]))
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
            "work": m.work,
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
    def load(cls, path) -> Self:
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
    def from_data(cls, data: dict, path="<solution data>") -> Self:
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
