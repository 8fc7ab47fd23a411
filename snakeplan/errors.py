"""Exceptions raised by snakeplan, and the exit code each one means.

Every error a user can cause derives from :class:`SnakeplanError`, so that the CLI turns it
into one line on stderr, without a traceback, in one place (:func:`exit_code`):

* :class:`InputError` (exit 2): a file, flag or argument is wrong; the message names the
  file, the key and the reason (:func:`input_error` builds that form);
* :class:`OptimumError` (exit 3): the optimizer ran but its optimum is not what was asked
  for (not converged, motionless, of another family); the message says so in words;
* any other :class:`SnakeplanError` (exit 1): a computation failed (a singular
  configuration, a failed integration, a solution that disagrees with its re-simulation).
"""

from __future__ import annotations

import difflib


class SnakeplanError(Exception):
    """Base class of every error snakeplan raises on purpose (exit code 1)."""


class InputError(SnakeplanError, ValueError):
    """Bad user input: an unknown name, a malformed expression, an invalid parameter (exit 2)."""


class OptimumError(SnakeplanError):
    """The optimizer's result is not a usable optimum: not converged, motionless, or not of
    the requested family (exit 3)."""


class GaitNotClosedError(InputError):
    """A base curve whose end does not meet its start (r or rdot)."""


class SingularConfigurationError(SnakeplanError):
    """A motion reached a configuration where the constraints lose rank or K is singular.

    Attributes
    ----------
    t : float
        Time (s) at which the configuration was reached.
    r : tuple of float
        The base configuration (rad).
    """

    def __init__(self, message: str, t: float, r):
        super().__init__(message)
        self.t = float(t)
        self.r = tuple(float(v) for v in r)


class IntegrationError(SnakeplanError):
    """The integrator failed or produced non-finite values."""


#: Exit codes of the CLI, by error class (the first match in this order wins).
EXIT_CODES = ((InputError, 2), (OptimumError, 3), (SnakeplanError, 1))


def exit_code(exc: BaseException) -> int:
    """The CLI exit code of an error: 2 input, 3 failed optimum, 1 any other computation."""
    for cls, code in EXIT_CODES:
        if isinstance(exc, cls):
            return code
    return 1


def input_error(source, key: str | None, reason: str) -> InputError:
    """An :class:`InputError` in the one form every file error takes:
    ``"SOURCE: key KEY: REASON"`` (``"SOURCE: REASON"`` without a key)."""
    where = f"{source}: " if source else ""
    if key and key.startswith("-"):  # a command-line flag names itself
        return InputError(f"{where}{key}: {reason}")
    return InputError(f"{where}key {key}: {reason}" if key else f"{where}{reason}")


def did_you_mean(name: str, valid) -> str:
    """``" (did you mean 'x'?)"`` for the closest valid name, or ``""``."""
    close = difflib.get_close_matches(str(name), [str(v) for v in valid], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def unknown_name(kind: str, name: str, valid) -> InputError:
    """An :class:`InputError` for an unknown name that lists the valid ones (and suggests the
    closest one)."""
    valid = sorted(valid)
    return InputError(f"unknown {kind} {name!r}{did_you_mean(name, valid)}; valid: {', '.join(valid)}")


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived: the command stops at once and leaves every existing file
    as it was (exit code 128 + the signal number: 130 for SIGINT, 143 for SIGTERM).

    A :class:`KeyboardInterrupt`, so that no ``except Exception`` (a failed attempt that a
    planner or a sweep would log and pass over) can swallow it.

    Attributes
    ----------
    signum : int
        The signal's number.
    """

    def __init__(self, signum: int):
        import signal

        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = int(signum)

    @property
    def exit_code(self) -> int:
        return 128 + self.signum
