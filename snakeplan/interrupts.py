"""Interrupts that reach native code: SIGINT and SIGTERM while IPOPT iterates.

CasADi checks for Python signals between IPOPT's iterations; a KeyboardInterrupt there does
not propagate, it ends the solve with the status ``NonIpopt_Exception_Thrown``, which looks
like any failed optimum (a failed attempt a planner passes over, a failed file a CLI writes
over a good one). :func:`watch` records which signal arrived, so that the caller can raise
:class:`~snakeplan.errors.Interrupted` once the native call has returned.
"""

from __future__ import annotations

import io
import signal
import sys
import threading
from contextlib import contextmanager

from .errors import Interrupted

#: The signals that stop a command.
SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _Caught:
    """What :func:`watch` saw: ``signum`` is the first signal's number, or None."""

    signum: int | None = None

    def check(self) -> None:
        """Raise :class:`Interrupted` if a signal arrived."""
        if self.signum is not None:
            raise Interrupted(self.signum)


@contextmanager
def watch():
    """Within the block, SIGINT and SIGTERM are recorded and raise KeyboardInterrupt (which
    makes CasADi stop IPOPT); on leaving, a recorded signal raises :class:`Interrupted`.

    Signal handlers belong to the main thread: elsewhere (a Dask worker's thread) the block
    runs unwatched.
    """
    caught = _Caught()
    if threading.current_thread() is not threading.main_thread():
        yield caught
        return

    def handler(signum, frame):
        if caught.signum is None:
            caught.signum = signum
        raise KeyboardInterrupt

    previous = {s: signal.getsignal(s) for s in SIGNALS}
    for s in SIGNALS:
        signal.signal(s, handler)
    # CasADi reports the interrupt it caught as a warning on sys.stderr; the caller says it in
    # its own words, so that line is dropped and everything else written through
    stderr, sys.stderr = sys.stderr, io.StringIO()
    try:
        yield caught
    except KeyboardInterrupt:
        if caught.signum is None:
            caught.signum = signal.SIGINT
    finally:
        text, sys.stderr = sys.stderr.getvalue(), stderr
        for s, h in previous.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)
        stderr.write("".join(ln for ln in text.splitlines(keepends=True) if "KeyboardInterruptException" not in ln))
    caught.check()
