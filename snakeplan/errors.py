"""Exceptions raised by snakeplan.

Every error a user can cause derives from :class:`SnakeplanError`, so that the CLI can
turn it into one line on stderr and exit code 2 without a traceback.
"""

from __future__ import annotations


class SnakeplanError(Exception):
    """Base class of every error snakeplan raises on purpose."""


class InputError(SnakeplanError, ValueError):
    """Bad user input: an unknown name, a malformed expression, an invalid parameter."""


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


def unknown_name(kind: str, name: str, valid) -> InputError:
    """An :class:`InputError` for an unknown name that lists the valid ones."""
    valid = sorted(valid)
    return InputError(f"unknown {kind} {name!r}; valid: {', '.join(valid)}")
