"""What a command makes of a result: a failed optimum said in words, where a failed result is
written, and a file written once, after its independent verification.

A result that is not a usable optimum (not converged, motionless, of another family than asked
for) exits 3 with the reason in words; its file is still written, for inspection, but never
over the file of a successful solve. A successful result is written to a temporary path,
verified there and put in place in one rename, so an interrupt or a failure at any moment
leaves what was at the path as it was.
"""

from __future__ import annotations

import os

from .errors import SnakeplanError

#: The NLP's predicted displacement must match the re-simulation within this (m, m, rad).
PREDICTION_TOL = 1e-4

#: Below this net motion (m, rad, over the solved cycles) a gait is motionless.
MOTIONLESS = 1e-6


def write_certified(out, data: dict, *, force: bool, inputs, verify_it: bool, verifier=None):
    """Write ``data`` to ``out`` with its verification report, in one rename: the file is
    written to a temporary path, verified there, the report added, and only then put in
    place, so that an interrupt or a failure leaves what was at ``out`` as it was.
    ``verifier``: a :class:`~snakeplan.verify_worker.Verifier` started with the command
    (else the file is verified in this process). Returns the report (None without
    ``verify_it``)."""
    from .files import atomic_path, json_text, write_text

    report = None
    with atomic_path(out, ".json", force=force, inputs=inputs) as tmp:
        write_text(tmp, json_text(data, out))
        if verify_it:
            if verifier is not None:
                report = verifier.verify(tmp)
            else:
                from .verify import verify

                report = verify(tmp)
            data["verification"] = {**data.get("verification", {}), **report.as_dict()}
            write_text(tmp, json_text(data, out))
    return report


def holds_success(path) -> bool:
    """Whether ``path`` holds a solution or plan file of a successful solve."""
    from .files import load_json
    from .solution import SCHEMA

    try:
        return bool(load_json(path, SCHEMA)["status"]["success"])
    except (SnakeplanError, KeyError, TypeError):
        return False


def failed_target(out: str) -> str:
    """Where a failed optimum is written: ``out``, unless that holds a successful solve,
    which a failed one never replaces (then ``STEM.failed.json`` beside it)."""
    if os.path.exists(out) and holds_success(out):
        return f"{os.path.splitext(out)[0]}.failed.json"
    return out


def optimum_failure(problem, sol, m) -> str | None:
    """Why a converged optimum is not what was asked for, in words (None if it is)."""
    d = m.displacement.as_array()
    if float(abs(d).max()) < MOTIONLESS:
        return (f"the optimizer found a motionless gait (net motion {float(abs(d).max()):.1e} over {sol.cycles} "
                f"cycle(s), family {m.family}); try extra random starts (--starts 5), a smaller objective.effort, "
                "or wider limits")
    if problem.family != "free" and m.family != problem.family:
        return (f"the optimizer found a {m.family} gait, not the requested {problem.family} one; try extra "
                "random starts (--starts 5) or another period or limits")
    return None
