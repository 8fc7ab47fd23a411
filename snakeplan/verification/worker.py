"""Verification in a process of its own, started when a command starts.

`snakeplan solve` and `snakeplan plan` certify the file they write by an independent
re-simulation (:func:`snakeplan.verification.verify`), whose import of ``scipy.integrate`` costs
0.4-0.75 s on the 2-core machine, more than many solves' IPOPT time. A :class:`Verifier`
started with the command runs a worker (:func:`main`, in a new Python process) that pays that
import on another core while the command solves; the command then hands it the written file
and reads back the report. The worker runs the same :func:`~snakeplan.verification.verify` on the
same file, so the report is the one the command would have made itself; and it shares even
less with the optimizer than an in-process verification does.

The command verifies in its own process instead when ``scipy.integrate`` is already imported
there (the Python API, the tests: nothing to hide), when ``SNAKEPLAN_VERIFY_WORKER=0``, or
when the worker cannot be started or does not answer with a report.

Protocol (one request per worker): the command writes the file's path as one JSON string
and a newline to the worker's stdin; the worker answers with one JSON line,
``{"report": VerificationReport.as_dict()}`` or ``{"input_error": message}`` (the file is
malformed: the command raises the same :class:`~snakeplan.errors.InputError`). The worker
runs in a session of its own, so a terminal's Ctrl-C reaches the command only, which kills
the worker when it is done or interrupted.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

from ..errors import InputError


class Verifier:
    """A verification worker for one file, started now (see the module docstring).

    Use as a context manager; :meth:`verify` returns the report of a file.

    Parameters
    ----------
    always : bool
        Start the worker even if this process has imported ``scipy.integrate`` already.
    """

    def __init__(self, always: bool = False):
        self._proc = None
        if os.environ.get("SNAKEPLAN_VERIFY_WORKER", "1") in ("0", "no", "off"):
            return
        if "scipy.integrate" in sys.modules and not always:
            return
        # the worker imports this very snakeplan: its folder replaces the current directory at
        # the head of sys.path (which `python -c` would put there, and where another copy of a
        # package named snakeplan could be)
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        code = (f"import sys; sys.path[0:1] = [{root!r}]; from snakeplan.verification.worker import main; "
                "raise SystemExit(main())")
        try:
            self._proc = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                          stderr=subprocess.DEVNULL, text=True, start_new_session=True)
        except OSError:
            self._proc = None

    def __enter__(self):
        """Return the verifier itself."""
        return self

    def __exit__(self, *exc):
        """Stop the worker (:meth:`close`); an exception of the block propagates."""
        self.close()
        return False

    @property
    def started(self) -> bool:
        """Whether a worker process is running for this verifier.

        Returns
        -------
        bool
            False when none was started, or after :meth:`verify` or :meth:`close`.
        """
        return self._proc is not None

    def verify(self, path):
        """Return the :class:`~snakeplan.verification.report.VerificationReport` of the file at ``path``.

        From the worker if it answers, else from :func:`snakeplan.verification.verify` here.
        One request per worker: the worker is stopped once it has answered (or failed to), so
        a later call verifies in this process.

        Parameters
        ----------
        path : str or os.PathLike
            The file to verify.

        Returns
        -------
        VerificationReport
            The report of the file.

        Raises
        ------
        InputError
            The file is malformed (the worker's message, or the verification's here).
        """
        answer = None
        if self._proc is not None:
            try:
                self._proc.stdin.write(json.dumps(os.fspath(path)) + "\n")
                self._proc.stdin.flush()
                answer = json.loads(self._proc.stdout.readline())
            except (OSError, ValueError):
                answer = None
            finally:
                self.close()
        if isinstance(answer, dict) and isinstance(answer.get("input_error"), str):
            raise InputError(answer["input_error"])
        if isinstance(answer, dict) and isinstance(answer.get("report"), dict):
            from .report import report_from_dict

            try:
                return report_from_dict(str(path), answer["report"])
            except (KeyError, TypeError, ValueError):
                pass
        from .checks import verify

        return verify(path)

    def close(self) -> None:
        """Stop the worker (if it still runs) and reap it."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        for stream in (proc.stdin, proc.stdout):
            try:
                stream.close()
            except OSError:
                pass
        if proc.poll() is None:
            proc.kill()
        proc.wait()


def main() -> int:
    """Run the worker: import the verification, then verify the one file asked for.

    Reads the file's path as one JSON line from stdin and writes one JSON line to stdout:
    ``{"report": VerificationReport.as_dict()}`` or ``{"input_error": message}``. A stdin closed
    without a request (the command no longer needs the worker) ends it at once.

    Returns
    -------
    int
        The exit status, 0.
    """
    from .checks import verify  # the import the command does not wait for

    line = sys.stdin.readline()
    if not line:
        return 0
    path = json.loads(line)
    try:
        answer = {"report": verify(path).as_dict()}
    except InputError as exc:
        answer = {"input_error": str(exc)}
    sys.stdout.write(json.dumps(answer) + "\n")
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
