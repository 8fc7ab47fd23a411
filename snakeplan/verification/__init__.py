"""Independent verification of solution and plan files: a file is a certificate.

:func:`verify` reads a file (or its data, or a :class:`~snakeplan.solution.Solution`) as
untrusted input, rebuilds the system from it alone, re-simulates the stored curve on the
reduced and on the full unreduced model with scipy, and checks every number the file stores
(docs/verification.md). It shares nothing with the optimizer (an import contract says so).

- :mod:`~snakeplan.verification.checks`: :func:`verify` and the checks of a solution;
- :mod:`~snakeplan.verification.curve`: the stored curve and the checks of the curve itself;
- :mod:`~snakeplan.verification.resimulation`: its re-simulation on the reduced and the full model;
- :mod:`~snakeplan.verification.integrator`: the integration it runs (DOP853 piece by piece, a budget);
- :mod:`~snakeplan.verification.plans`: what a plan adds (phases, junctions, obstacles, goal);
- :mod:`~snakeplan.verification.report`: the report and its named tolerances;
- :mod:`~snakeplan.verification.worker`: verification in a process of its own, beside a solve.

The file's structure (types and sizes, before any work) is :mod:`snakeplan.structure`.
"""

from .checks import verify
from .report import Check, VerificationReport, VerifyTolerances

__all__ = ["Check", "VerificationReport", "VerifyTolerances", "verify"]
