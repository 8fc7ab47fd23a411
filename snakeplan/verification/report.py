"""What :func:`snakeplan.verification.verify` reports: its named tolerances, its checks and the verdict.

A module of its own, without the re-simulation (and its SciPy import), so that a command can
read a report made in another process (:mod:`snakeplan.verification.worker`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from ..errors import InputError
from ..simulate import FamilyTolerances
from ..solution import FEASIBILITY_TOL


@dataclass(frozen=True)
class VerifyTolerances:
    """Named tolerances of :func:`verify` (units: rad, rad/s, m, scaled momentum).

    Frozen; the constructor takes the attributes below as keywords, and
    :meth:`with_overrides` takes them by name (``snakeplan verify --tol NAME=VALUE``).

    Attributes
    ----------
    closure : float
        |r(end) - r(0)|, |rdot(end) - rdot(0)| of the samples (default 1e-9); also how far
        the samples' span may miss the motion (relative to max(1, motion length)) and a
        plan's |rdot| at its junctions.
    limits : float
        Excess over a joint, rate or acceleration limit, a rest or retrace constraint
        (default 1e-7).
    rho_limit : float
        Excess of the re-simulated |rho| over limits.rho_max (default 1e-3): the NLP holds
        the bound at its collocation points only, and its rho differs from the re-simulation
        by the collocation error (measured: 3.6e-5 for custom-unequal-snake-x at N = 80,
        rho_max = 10; 4.4e-3 at N = 30, where its prediction misses by 8e-3 too).
    margin : float
        Shortfall of the singularity keep-out radius (rad; default 5e-4).
    rho : float
        Purely kinematic: max |rho| on the re-simulation (default 1e-4).
    geo : float
        Purely dynamic: max |I_GEO| on the re-simulation (default 1e-3).
    dyn : float
        A phase counts as non-zero above this (default 1e-3).
    displacement : float
        Stored vs re-simulated net displacement (default 1e-4).
    phases : float
        Stored vs re-simulated I_GEO, I_DYN (default 1e-4); also how far a kinodynamic
        gait's phases may fall short of their fraction of the motion.
    samples : float
        Stored vs re-simulated samples (pose, rho, base; default 1e-4).
    rho_max_abs : float
        Stored vs re-simulated max |rho| at the stored sample times (default 1e-4).
    prediction : float
        The NLP's own displacement (predicted) vs the re-simulation (default 1e-4): the
        tolerance snakeplan solve judges its result by
        (:data:`snakeplan.results.PREDICTION_TOL`).
    objective : float
        Stored vs recomputed objective, relative to max(1, |objective|) (default 1e-6):
        IPOPT's constraint tolerance separates the NLP's end state from the z_end the file
        stores (measured 2e-15).
    consistency : float
        The file agrees with itself, relative to max(1, |value|) (default 1e-9).
    models : float
        Reduced vs full model pose (default 1e-6; DOP853 at 1e-11: ~1e-7 over 3 m).
    torques : float
        Stored joint torques and power vs the re-simulated full model's, relative to
        max(1, max abs(tau)) (default 1e-4).
    work : float
        Stored positive work vs the recomputed one, relative to max(1, work) (default 1e-4).
    energy_limits : float
        Excess of the dense re-simulation's torques, power or positive work per cycle over
        limits.torque, limits.power or limits.work, relative to max(1, abs(bound)) (default
        5e-3): the NLP holds them at nine times per interval of its collocated motion.
    energy_objective : float
        Stored vs recomputed objective of a torque or work effort, relative to max(1,
        abs(objective)) (default 1e-3): the NLP's quadrature of its collocated torques
        against the dense re-simulation's.
    feasibility : float
        The NLP's own residuals (``violations``) of a converged solve, absolute in each
        group's units: the level at which Solution.most_violated calls a group violated
        (default :data:`snakeplan.solution.FEASIBILITY_TOL`).
    """

    closure: float = 1e-9       # |r(end) - r(0)|, |rdot(end) - rdot(0)| of the samples
    limits: float = 1e-7        # excess over a joint, rate or acceleration limit, a rest or retrace constraint
    # excess of the re-simulated |rho| over limits.rho_max: the NLP holds the bound at its
    # collocation points only, and its rho differs from the re-simulation by the collocation
    # error (measured: 3.6e-5 for custom-unequal-snake-x at N = 80, rho_max = 10; 4.4e-3 at
    # N = 30, where its prediction misses by 8e-3 too)
    rho_limit: float = 1e-3
    margin: float = 5e-4        # shortfall of the singularity keep-out radius
    rho: float = 1e-4           # purely kinematic: max |rho| on the re-simulation
    geo: float = 1e-3           # purely dynamic: max |I_GEO| on the re-simulation
    dyn: float = 1e-3           # a phase counts as non-zero above this
    displacement: float = 1e-4  # stored vs re-simulated net displacement
    phases: float = 1e-4        # stored vs re-simulated I_GEO, I_DYN
    samples: float = 1e-4       # stored vs re-simulated samples (pose, rho, base)
    rho_max_abs: float = 1e-4   # stored vs re-simulated max |rho| at the stored sample times
    # the NLP's own displacement (predicted) vs the re-simulation: the tolerance snakeplan
    # solve judges its result by (results.PREDICTION_TOL)
    prediction: float = 1e-4
    # stored vs recomputed objective, relative to max(1, |objective|): IPOPT's constraint
    # tolerance separates the NLP's end state from the z_end the file stores (measured 2e-15)
    objective: float = 1e-6
    consistency: float = 1e-9   # the file agrees with itself (relative to max(1, |value|))
    models: float = 1e-6        # reduced vs full model pose (DOP853 at 1e-11: ~1e-7 over 3 m)
    # stored joint torques and power vs the re-simulated full model's, relative to max(1, max
    # |tau|): the writer's are the reduced model's along its own integration, which the full
    # model's follow to the integrators' error (measured: 1e-6 of the largest torque)
    torques: float = 1e-4
    # stored positive work vs the recomputed one, relative to max(1, work): the same
    # trapezoidal rule on the same samples, of torques that agree to ``torques``
    work: float = 1e-4
    # excess of the re-simulated torques, power or positive work per cycle over limits.torque,
    # limits.power or limits.work, relative to max(1, |bound|): the NLP holds them at nine
    # times per interval of its collocated motion (snakeplan.ocp.energy.SAMPLES_PER_INTERVAL)
    energy_limits: float = 5e-3
    # stored vs recomputed objective of a torque or work effort, relative to max(1, |f|): the
    # NLP's quadrature of its collocated torques against the dense re-simulation's
    energy_objective: float = 1e-3
    # the NLP's own residuals (``violations``) of a converged solve, absolute in each group's
    # units: the level at which Solution.most_violated calls a group violated
    feasibility: float = FEASIBILITY_TOL

    @classmethod
    def with_overrides(cls, items: dict) -> VerifyTolerances:
        """Return the default tolerances with those named in ``items`` replaced.

        Parameters
        ----------
        items : dict
            Tolerance name -> value: a number, or text ``float`` reads (as ``--tol
            NAME=VALUE`` gives it).

        Returns
        -------
        VerifyTolerances
            The defaults, with the values of ``items``.

        Raises
        ------
        InputError
            A name that is not a tolerance (the valid ones listed), or a value that is not a
            finite number > 0.
        """
        names = [f.name for f in cls.__dataclass_fields__.values()]
        values = {}
        for k, v in items.items():
            if k not in names:
                raise InputError(f"unknown tolerance {k!r}; valid: {', '.join(names)}")
            try:
                values[k] = float(v)
            except (TypeError, ValueError):
                raise InputError(f"tolerance {k} must be a number, got {v!r}") from None
            if not (math.isfinite(values[k]) and values[k] > 0):
                raise InputError(f"tolerance {k} must be a finite number > 0, got {v!r}")
        return cls(**values)

    def family(self) -> FamilyTolerances:
        """Return the tolerances that decide a gait family (``rho``, ``geo``, ``dyn``).

        Returns
        -------
        FamilyTolerances
            For :func:`snakeplan.simulate.classify`.
        """
        return FamilyTolerances(rho=self.rho, geo=self.geo, dyn=self.dyn)


@dataclass
class Check:
    """One check of a report: its name, verdict, worst value and tolerance.

    Attributes
    ----------
    name : str
        The check's name, e.g. ``"displacement"`` (docs/verification.md lists them).
    passed : bool
        Whether it passed: its own verdict, or its worst within its tolerance, and only with
        a finite worst (:meth:`VerificationReport.add`).
    worst : float
        The worst value measured, in the check's unit (inf where it could not be measured).
    tolerance : float
        The tolerance the worst is held to.
    detail : str
        What was measured, in words (may be empty).
    """

    name: str
    passed: bool
    worst: float
    tolerance: float
    detail: str = ""


@dataclass
class VerificationReport:
    """The checks, the verdict and whether the solver had converged.

    ``notes``: warnings of rebuilding the system (they do not change the verdict).

    Attributes
    ----------
    file : str
        The file verified: its path, or a name for data in memory.
    checks : list of Check
        The checks, in the order they were made.
    converged : bool
        Whether the solver had converged (the file's ``status.success``).
    tolerances : VerifyTolerances
        The tolerances the checks were held to.
    notes : list of str
        Warnings of rebuilding the system (they do not change the verdict).
    """

    file: str
    checks: list[Check] = field(default_factory=list)
    converged: bool = True
    tolerances: VerifyTolerances = field(default_factory=VerifyTolerances)
    notes: list[str] = field(default_factory=list)

    @property
    def verified(self) -> bool:
        """Whether every check passed: the verdict.

        Returns
        -------
        bool
            True when every check passed (also without checks).
        """
        return all(c.passed for c in self.checks)

    def add(self, name, worst, tolerance, passed=None, detail=""):
        """Add a check to the report.

        It passes by ``passed`` when given, else when ``worst <= tolerance``; and only with a
        finite ``worst``.

        Parameters
        ----------
        name : str
            The check's name.
        worst : float
            The worst value measured (a NaN or an infinity fails the check).
        tolerance : float
            The tolerance it is held to.
        passed : bool, optional
            The check's own verdict; default ``worst <= tolerance``.
        detail : str
            What was measured, in words.
        """
        ok = (worst <= tolerance) if passed is None else bool(passed)
        self.checks.append(Check(name, bool(ok) and math.isfinite(worst), float(worst), float(tolerance), detail))

    def as_dict(self) -> dict:
        """Return the report as JSON data: the worker sends it, a file's ``verification`` table stores it.

        Returns
        -------
        dict
            ``verified``, ``converged``, ``checks`` (a list of each check's fields),
            ``tolerances`` (name -> value) and, when there are any, ``notes``.
        """
        return {"verified": self.verified, "converged": self.converged, "checks": [asdict(c) for c in self.checks],
                "tolerances": asdict(self.tolerances), **({"notes": list(self.notes)} if self.notes else {})}

    def lines(self) -> list[str]:
        """Return the report as text for a terminal.

        Returns
        -------
        list of str
            One line per check (pass or FAIL, name, worst, tolerance, detail), then one per
            note.
        """
        out = []
        for c in self.checks:
            mark = "pass" if c.passed else "FAIL"
            out.append(f"  {mark}  {c.name:<20} worst {c.worst:.2e}  (tolerance {c.tolerance:.1e})"
                       + (f"  {c.detail}" if c.detail else ""))
        return out + [f"  note  {n}" for n in self.notes]


def report_from_dict(file: str, d: dict) -> VerificationReport:
    """Return the report :meth:`VerificationReport.as_dict` wrote (as the worker sends it).

    Data of another form raises what reading it raises (a KeyError or TypeError); the
    worker's caller then verifies in its own process.

    Parameters
    ----------
    file : str
        The file the report is of.
    d : dict
        The report's data, as :meth:`VerificationReport.as_dict` gives it.

    Returns
    -------
    VerificationReport
        The report.
    """
    return VerificationReport(file, checks=[Check(**c) for c in d["checks"]], converged=bool(d["converged"]),
                              tolerances=VerifyTolerances(**d["tolerances"]), notes=list(d.get("notes", [])))
