"""What :func:`snakeplan.verify.verify` reports: its named tolerances, its checks and the
verdict. A module of its own, without the re-simulation (and its SciPy import), so that a
command can read a report made in another process (:mod:`snakeplan.verify_worker`)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from ..errors import InputError
from ..simulate import FamilyTolerances
from ..solution import FEASIBILITY_TOL


@dataclass(frozen=True)
class VerifyTolerances:
    """Named tolerances of :func:`verify` (units: rad, rad/s, m, scaled momentum)."""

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
    # solve judges its result by (cli.PREDICTION_TOL)
    prediction: float = 1e-4
    # stored vs recomputed objective, relative to max(1, |objective|): IPOPT's constraint
    # tolerance separates the NLP's end state from the z_end the file stores (measured 2e-15)
    objective: float = 1e-6
    consistency: float = 1e-9   # the file agrees with itself (relative to max(1, |value|))
    models: float = 1e-6        # reduced vs full model pose (DOP853 at 1e-11: ~1e-7 over 3 m)
    # the NLP's own residuals (``violations``) of a converged solve, absolute in each group's
    # units: the level at which Solution.most_violated calls a group violated
    feasibility: float = FEASIBILITY_TOL

    @classmethod
    def with_overrides(cls, items: dict) -> VerifyTolerances:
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
        return FamilyTolerances(rho=self.rho, geo=self.geo, dyn=self.dyn)


@dataclass
class Check:
    name: str
    passed: bool
    worst: float
    tolerance: float
    detail: str = ""


@dataclass
class VerificationReport:
    """The checks, the verdict and whether the solver had converged; ``notes``: warnings of
    rebuilding the system (they do not change the verdict)."""

    file: str
    checks: list[Check] = field(default_factory=list)
    converged: bool = True
    tolerances: VerifyTolerances = field(default_factory=VerifyTolerances)
    notes: list[str] = field(default_factory=list)

    @property
    def verified(self) -> bool:
        return all(c.passed for c in self.checks)

    def add(self, name, worst, tolerance, passed=None, detail=""):
        ok = (worst <= tolerance) if passed is None else bool(passed)
        self.checks.append(Check(name, bool(ok) and math.isfinite(worst), float(worst), float(tolerance), detail))

    def as_dict(self) -> dict:
        return {"verified": self.verified, "converged": self.converged, "checks": [asdict(c) for c in self.checks],
                "tolerances": asdict(self.tolerances), **({"notes": list(self.notes)} if self.notes else {})}

    def lines(self) -> list[str]:
        out = []
        for c in self.checks:
            mark = "pass" if c.passed else "FAIL"
            out.append(f"  {mark}  {c.name:<20} worst {c.worst:.2e}  (tolerance {c.tolerance:.1e})"
                       + (f"  {c.detail}" if c.detail else ""))
        return out + [f"  note  {n}" for n in self.notes]


def report_from_dict(file: str, d: dict) -> VerificationReport:
    """The report :meth:`VerificationReport.as_dict` wrote (as the worker sends it)."""
    return VerificationReport(file, checks=[Check(**c) for c in d["checks"]], converged=bool(d["converged"]),
                              tolerances=VerifyTolerances(**d["tolerances"]), notes=list(d.get("notes", [])))
