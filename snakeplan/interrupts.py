"""Interrupts that reach native code: SIGINT and SIGTERM while IPOPT iterates or CVODES integrates.

CasADi checks for Python signals inside its native calls, but a KeyboardInterrupt there does
not propagate: IPOPT ends with the status ``NonIpopt_Exception_Thrown``, an integrator raises a
``RuntimeError``. Either looks like a failed computation, which a planner passes over and a
CLI writes out. So a signal is recorded where it arrives (:func:`handler`), and every place
that turns a native failure into data first calls :func:`reraise` (or leaves a :func:`watch`
block), which raises :class:`~snakeplan.errors.Interrupted` instead.

The CLI installs :func:`handler` for the whole command (:func:`install`); library code is
covered by :func:`watch` around its IPOPT calls and by the message CasADi gives an integrator
interrupted under Python's default handler.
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

_pending: int | None = None


def handler(signum, frame) -> None:
    """Record the signal and raise :class:`Interrupted` (which also makes CasADi stop).

    The signal handler of :func:`install` and :func:`watch`. Only the first signal is
    recorded until :func:`reraise` clears it.

    Parameters
    ----------
    signum : int
        The signal's number.
    frame : frame or None
        The interrupted stack frame (unused).

    Raises
    ------
    Interrupted
        Always.
    """
    global _pending
    if _pending is None:
        _pending = int(signum)
    raise Interrupted(signum)


def _unraisable(unraisable) -> None:
    """Swallow an :class:`Interrupted` that Python cannot raise; pass anything else on.

    ``sys.unraisablehook`` while the handler is installed: a signal that arrived inside a
    finalizer or a weakref callback, where Python cannot raise it and would print a traceback
    instead, is already recorded, and the next :func:`reraise` (every IPOPT call and
    integration ends with one) raises it; anything else goes to the hook that was there.
    """
    if isinstance(unraisable.exc_value, Interrupted) and _pending is not None:
        return
    (_HOOKS[-1] if _HOOKS else sys.__unraisablehook__)(unraisable)


#: The unraisable hooks :func:`_unraisable` replaced, innermost last.
_HOOKS: list = []


def install() -> dict:
    """Install :func:`handler` for SIGINT and SIGTERM (main thread only).

    Clears any signal recorded before, and also installs the unraisable hook that keeps an
    interrupt in a finalizer quiet. Outside the main thread it installs nothing.

    Returns
    -------
    dict
        The previous handlers by signal, for :func:`restore` (empty outside the main thread).
    """
    global _pending
    _pending = None
    if threading.current_thread() is not threading.main_thread():
        return {}
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    for s in SIGNALS:
        signal.signal(s, handler)
    _HOOKS.append(sys.unraisablehook)
    sys.unraisablehook = _unraisable
    return previous


def restore(previous: dict) -> None:
    """Put back the handlers :func:`install` replaced.

    Also puts back the unraisable hook that :func:`install` replaced.

    Parameters
    ----------
    previous : dict
        The previous handlers by signal, as :func:`install` returned them.
    """
    for s, h in previous.items():
        signal.signal(s, h if h is not None else signal.SIG_DFL)
    if previous and _HOOKS:
        sys.unraisablehook = _HOOKS.pop()


def reraise(exc: BaseException | None = None) -> None:
    """Raise :class:`Interrupted` if a signal was recorded, or if ``exc`` is CasADi's report of one.

    ``exc`` is a native failure; CasADi reports a KeyboardInterrupt it caught in the
    failure's text. Otherwise return, and the caller treats ``exc`` as the failure it is. A
    recorded signal is cleared when it is raised.

    Parameters
    ----------
    exc : BaseException, optional
        The native failure (an IPOPT or integrator error), if any.

    Raises
    ------
    Interrupted
        When a signal was recorded (with its number), or ``exc`` reports a KeyboardInterrupt
        (as SIGINT).
    """
    global _pending
    if _pending is not None:
        signum, _pending = _pending, None
        raise Interrupted(signum)
    if exc is not None and "KeyboardInterrupt" in str(exc):
        raise Interrupted(signal.SIGINT) from None


@contextmanager
def watch():
    """Record SIGINT and SIGTERM in the block, stopping native code; on leaving, raise :class:`Interrupted`.

    CasADi and CVODES report the interrupt they caught on ``sys.stderr`` (a warning, the
    integrator's error lines); the caller says it in its own words, so what the block wrote
    there is dropped after an interrupt and written through otherwise. Signal
    handlers belong to the main thread: elsewhere (a Dask worker's thread) the block runs with
    the handlers it has.

    Yields
    ------
    None
        Nothing is bound: ``with watch(): ...``.

    Raises
    ------
    Interrupted
        On leaving the block, when a signal was recorded within it (a KeyboardInterrupt
        raised in the block's Python code counts as one).
    """
    global _pending
    main = threading.current_thread() is threading.main_thread()
    previous = {}
    if main:
        previous = {s: signal.getsignal(s) for s in SIGNALS}
        for s in SIGNALS:
            signal.signal(s, handler)
        _HOOKS.append(sys.unraisablehook)
        sys.unraisablehook = _unraisable
    stderr, sys.stderr = sys.stderr, io.StringIO()
    try:
        yield
    except KeyboardInterrupt as exc:  # raised in Python code within the block
        if _pending is None:
            _pending = getattr(exc, "signum", signal.SIGINT)
    finally:
        text, sys.stderr = sys.stderr.getvalue(), stderr
        if main:
            restore(previous)
        if _pending is None and "KeyboardInterrupt" not in text:
            stderr.write(text)  # what native code said, when it was not the interrupt
    reraise()
