"""What a command makes of a result: its verdict in words, and the file written after its verification.

A failed optimum is said in words, a failed result is written where it replaces no
successful one, and a file is written once, after its independent verification.

A result that is not a usable optimum (not converged, motionless, of another family than asked
for) exits 3 with the reason in words; its file is still written, for inspection, but never
over the file of a successful solve. A successful result is written to a temporary path,
verified there and put in place in one rename, so an interrupt or a failure at any moment
leaves what was at the path as it was.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass

from .errors import OptimumError, SnakeplanError

#: The NLP's predicted displacement must match the re-simulation within this (m, m, rad).
PREDICTION_TOL = 1e-4

#: Below this net motion (m, rad, over the solved cycles) a gait is motionless.
MOTIONLESS = 1e-6


def write_certified(out, data: dict, *, force: bool, inputs, verify_it: bool, verifier=None):
    """Write ``data`` to ``out`` with its verification report, in one rename.

    The file is written to a temporary path, verified there, the report added, and only then
    put in place, so that an interrupt or a failure leaves what was at ``out`` as it was.

    Parameters
    ----------
    out : str or os.PathLike
        The output path.
    data : dict
        The file's data (a solution's or a plan's); the report is added to its
        ``verification`` table, in place.
    force : bool
        As for :func:`snakeplan.files.check_output`.
    inputs : iterable of paths
        The command's input files: ``out`` must not be one of them.
    verify_it : bool
        Verify the written file independently.
    verifier : Verifier, optional
        A :class:`~snakeplan.verification.worker.Verifier` started with the command (else the
        file is verified in this process).

    Returns
    -------
    VerificationReport or None
        The report (None without ``verify_it``).

    Raises
    ------
    InputError
        ``out`` may not be written (:func:`snakeplan.files.check_output`), or the written
        file is malformed for the verification.
    SnakeplanError
        A value of ``data`` is NaN or Inf (:func:`snakeplan.files.json_text`).
    """
    from .files import atomic_path, json_text, write_text

    report = None
    with atomic_path(out, ".json", force=force, inputs=inputs) as tmp:
        write_text(tmp, json_text(data, out))
        if verify_it:
            if verifier is not None:
                report = verifier.verify(tmp)
            else:
                from .verification import verify

                report = verify(tmp)
            data["verification"] = {**data.get("verification", {}), **report.as_dict()}
            write_text(tmp, json_text(data, out))
    return report


def holds_success(path) -> bool:
    """Return whether ``path`` holds a solution or plan file of a successful solve.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    bool
        True for a readable snakeplan file whose ``status.success`` is true; False for any
        other file, or one that cannot be read.
    """
    from .files import load_json
    from .solution import SCHEMA

    try:
        return bool(load_json(path, SCHEMA)["status"]["success"])
    except (SnakeplanError, KeyError, TypeError):
        return False


def failed_target(out: str) -> str:
    """Return where a failed optimum is written.

    ``out``, unless that holds a successful solve, which a failed one never replaces (then
    ``STEM.failed.json`` beside it).

    Parameters
    ----------
    out : str
        The output path asked for.

    Returns
    -------
    str
        ``out`` or ``STEM.failed.json``.
    """
    if os.path.exists(out) and holds_success(out):
        return f"{os.path.splitext(out)[0]}.failed.json"
    return out


def optimum_failure(problem, sol, m) -> str | None:
    """Return why a converged optimum is not what was asked for, in words (None if it is).

    It is not when it is motionless (a net motion below MOTIONLESS, m and rad, over the
    solved cycles) or, for a problem that requests a family (not ``free``), of another
    family; the words suggest what to try.

    Parameters
    ----------
    problem : Problem
        The problem solved (its requested family).
    sol : Solution
        The solution (its cycles).
    m : Motion
        The solution's re-simulated motion (its displacement and measured family).

    Returns
    -------
    str or None
        The reason, or None for a usable optimum.
    """
    d = m.displacement.as_array()
    if float(abs(d).max()) < MOTIONLESS:
        return (f"the optimizer found a motionless gait (net motion {float(abs(d).max()):.1e} over {sol.cycles} "
                f"cycle(s), family {m.family}); try extra random starts (--starts 5), a smaller objective.effort, "
                "or wider limits")
    if problem.family != "free" and m.family != problem.family:
        return (f"the optimizer found a {m.family} gait, not the requested {problem.family} one; try extra "
                "random starts (--starts 5) or another period or limits")
    return None


@dataclass(frozen=True)
class Certified:
    """What became of a result: the file written, its verification, and its verdict.

    Attributes
    ----------
    path : str
        The file written: the output asked for, or ``STEM.failed.json`` beside a successful
        file that a failed result never replaces.
    report : VerificationReport or None
        The independent verification of the file as written (None when not asked for).
    failure : str or None
        Why the result is not a usable optimum, in words (None if it is).
    prediction_error : float
        The largest difference between the NLP's predicted displacement and the
        re-simulated one (m or rad); 0 for a plan (its legs are checked by ``verify``).
    """

    path: str
    report: object
    failure: str | None
    prediction_error: float = 0.0

    def raise_for_outcome(self, name: str | None = None) -> None:
        """Raise the error of a result that is not a verified, usable optimum.

        Parameters
        ----------
        name : str, optional
            The problem's name, put before the message.

        Raises
        ------
        OptimumError
            The solver failed, or its optimum is not what was asked for (exit 3).
        SnakeplanError
            The file failed its verification, or the NLP's prediction disagrees with the
            re-simulation beyond :data:`PREDICTION_TOL` (exit 1).
        """
        prefix = f"{name}: " if name else ""
        if self.failure is not None:
            raise OptimumError(prefix + self.failure)
        if self.report is not None and not self.report.verified:
            bad = ", ".join(c.name for c in self.report.checks if not c.passed)
            raise SnakeplanError(f"{prefix}{self.path} failed its independent verification ({bad})")
        if self.prediction_error > PREDICTION_TOL:
            raise SnakeplanError(f"{prefix}the NLP's displacement disagrees with the re-simulation by "
                                 f"{self.prediction_error:.1e} (tolerance {PREDICTION_TOL:g}); try more intervals "
                                 "(--intervals)")


def certify(sol, out: str, *, force: bool = False, inputs=(), verify_it: bool = True, verifier=None) -> Certified:
    """Judge a gait solution, write it and verify the file: the policy every command shares.

    The solution is re-simulated; a solution that did not converge, or whose optimum is
    motionless or of another family, is written as failed (never over a successful file);
    any other is written through a temporary file that is verified before it is put in
    place (:func:`write_certified`).

    Parameters
    ----------
    sol : Solution
        The result of :func:`snakeplan.solve`.
    out : str
        The output path asked for.
    force : bool
        Replace a link or a file of another kind at ``out``.
    inputs : sequence of str
        Files the command read, which ``out`` must not replace.
    verify_it : bool
        Verify the written file independently.
    verifier : Verifier, optional
        A verification process started with the command.

    Returns
    -------
    Certified
        The file written, its verification and the verdict.

    Raises
    ------
    SnakeplanError
        The curve cannot be re-simulated (the file is then written marked failed).
    """
    pred = sol.predicted["displacement"]
    try:
        m = sol.motion
    except SnakeplanError as exc:  # the curve cannot be re-simulated: write it, marked failed
        why = " ".join(str(exc).split())
        sol = dataclasses.replace(sol, success=False, detail=f"the solution could not be re-simulated: {why}")
        target = failed_target(out)
        sol.save(target)
        raise SnakeplanError(f"{sol.problem.name}: the solution could not be re-simulated ({why}); "
                             f"wrote {target}") from None
    if not sol.success:
        worst = ", ".join(f"{k} ({v:.1e})" for k, v in sol.most_violated()) or "none"
        failure = f"the solver did not converge ({sol.return_status}); most violated: {worst}"
    else:
        failure = optimum_failure(sol.problem, sol, m)
    if failure is not None:
        out = failed_target(out)
        failure += f"; {out} is {'marked failed' if not sol.success else 'written'}"
    err = max(abs(pred[k] - v) for k, v in m.displacement.as_dict().items())
    report = write_certified(out, sol.to_dict(), force=force, inputs=inputs, verify_it=verify_it, verifier=verifier)
    return Certified(str(out), report, failure, float(err))
