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
    """Base class of every error snakeplan raises on purpose (exit code 1).

    The CLI writes its message as one line on stderr, without a traceback; the subclass
    decides the exit code (:func:`exit_code`).
    """


class InputError(SnakeplanError, ValueError):
    """Bad user input: an unknown name, a malformed expression, an invalid parameter (exit 2).

    Also a :class:`ValueError`. The message names the file, the key and the reason
    (:func:`input_error` builds that form).
    """


class OptimumError(SnakeplanError):
    """The optimizer's result is not a usable optimum (exit 3).

    Not converged, motionless, or not of the requested family; the message says so in words.
    """


class GaitNotClosedError(InputError):
    """A base curve whose end does not meet its start (r or rdot).

    An :class:`InputError` (exit 2): a gait is a closed curve in the base.
    """


class SingularConfigurationError(SnakeplanError):
    """A motion reached a configuration where the constraints lose rank or K is singular.

    A computation error (exit 1) that records where and when the motion reached it.

    Parameters
    ----------
    message : str
        The error message.
    t : float
        Time (s) at which the configuration was reached.
    r : sequence of float
        The base configuration (rad).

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
    """The integrator failed or produced non-finite values.

    A computation error (exit 1).
    """


#: Exit codes of the CLI, by error class (the first match in this order wins).
EXIT_CODES = ((InputError, 2), (OptimumError, 3), (SnakeplanError, 1))


def exit_code(exc: BaseException) -> int:
    """Return the CLI exit code of an error: 2 input, 3 failed optimum, 1 any other computation.

    The first class of :data:`EXIT_CODES` that ``exc`` is an instance of decides; any other
    exception is 1 as well.

    Parameters
    ----------
    exc : BaseException
        The error.

    Returns
    -------
    int
        The exit code.
    """
    for cls, code in EXIT_CODES:
        if isinstance(exc, cls):
            return code
    return 1


def input_error(source, key: str | None, reason: str) -> InputError:
    """Return an :class:`InputError` in the one form every file error takes.

    The form is ``"SOURCE: key KEY: REASON"`` (``"SOURCE: REASON"`` without a key); a key that
    starts with ``-`` is a command-line flag and names itself: ``"SOURCE: --flag: REASON"``.
    Without a source the ``"SOURCE: "`` part is left out.

    Parameters
    ----------
    source : str or path-like or None
        The file (or other source) the input came from.
    key : str or None
        The key (a dotted path) or the flag.
    reason : str
        What is wrong.

    Returns
    -------
    InputError
        The error, for the caller to raise.
    """
    where = f"{source}: " if source else ""
    if key and key.startswith("-"):  # a command-line flag names itself
        return InputError(f"{where}{key}: {reason}")
    return InputError(f"{where}key {key}: {reason}" if key else f"{where}{reason}")


def did_you_mean(name: str, valid) -> str:
    """Return ``" (did you mean 'x'?)"`` for the closest valid name, or ``""``.

    The closest name by :func:`difflib.get_close_matches` with cutoff 0.6; none when no name
    is that close.

    Parameters
    ----------
    name : str
        The unknown name.
    valid : iterable
        The valid names.

    Returns
    -------
    str
        The suggestion, with a leading space, or the empty string.
    """
    close = difflib.get_close_matches(str(name), [str(v) for v in valid], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def unknown_name(kind: str, name: str, valid) -> InputError:
    """Return an :class:`InputError` for an unknown name that lists the valid ones.

    The message also suggests the closest valid name (:func:`did_you_mean`):
    ``"unknown KIND 'NAME' (did you mean 'x'?); valid: a, b"``.

    Parameters
    ----------
    kind : str
        What the name names, e.g. ``"system"``.
    name : str
        The unknown name.
    valid : iterable of str
        The valid names (listed sorted).

    Returns
    -------
    InputError
        The error, for the caller to raise.
    """
    valid = sorted(valid)
    return InputError(f"unknown {kind} {name!r}{did_you_mean(name, valid)}; valid: {', '.join(valid)}")


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived: the command stops at once and leaves every existing file as it was.

    Its exit code is 128 + the signal number: 130 for SIGINT, 143 for SIGTERM.

    A :class:`KeyboardInterrupt`, so that no ``except Exception`` (a failed attempt that a
    planner or a sweep would log and pass over) can swallow it.

    Parameters
    ----------
    signum : int
        The signal's number.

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
        """The exit code of the interrupted command, 128 + the signal number.

        130 for SIGINT, 143 for SIGTERM.

        Returns
        -------
        int
            128 + :attr:`signum`.
        """
        return 128 + self.signum


# -- values in messages ---------------------------------------------------------------
#: Largest integer (in bits) a message writes out in digits; a larger one is described.
_SHOWN_BITS = 200
#: Nesting levels of lists and tables a message shows.
_SHOWN_DEPTH = 8


def shown(value, limit: int = 80) -> str:
    """Return ``repr(value)`` for a one-line message, cut to about ``limit`` characters.

    An untrusted file or flag may hold a list of a million entries, a string of a megabyte or
    an integer beyond Python's int-to-str limit: the text is built entry by entry and stops
    once ``limit`` is reached (so a huge value costs nothing), and a cut list or string ends
    with ``...`` and its length. Integers of more than 200 bits are described, not written;
    strings are quoted with their control characters escaped, so the text is one line.

    Parameters
    ----------
    value : object
        Any value (nesting beyond 8 levels shows as ``...``).
    limit : int
        The length (characters) beyond which the text is cut.

    Returns
    -------
    str
        The text, one line.
    """
    out: list[str] = []
    left = [limit + 1]  # characters still to write; <= 0: cut

    def put(text: str) -> bool:
        out.append(text)
        left[0] -= len(text)
        return left[0] > 0

    def walk(v, depth: int) -> bool:
        if isinstance(v, bool) or v is None:
            return put(repr(v))
        if isinstance(v, int):
            return put(repr(v) if v.bit_length() <= _SHOWN_BITS else f"an integer of {v.bit_length()} bits")
        if isinstance(v, float):
            return put(repr(v))
        if isinstance(v, str):
            return put(repr(v[:left[0] + 1]))
        if isinstance(v, (list, tuple, dict)):
            if depth >= _SHOWN_DEPTH:
                return put("...")
            is_dict = isinstance(v, dict)
            opening, closing = ("{", "}") if is_dict else ("[", "]") if isinstance(v, list) else ("(", ")")
            if not put(opening):
                return False
            for i, item in enumerate(v.items() if is_dict else v):
                if i and not put(", "):
                    return False
                if is_dict and not (walk(item[0], depth + 1) and put(": ")):
                    return False
                if not walk(item[1] if is_dict else item, depth + 1):
                    return False
            return put("," + closing if isinstance(v, tuple) and len(v) == 1 else closing)
        try:
            text = repr(v)
        except Exception:  # noqa: BLE001 - any object: its type is enough for the message
            text = f"a {type(v).__name__}"
        return put(" ".join(text[:left[0] + 1].split()))

    walk(value, 0)
    text = "".join(out)
    if len(text) <= limit:
        return text
    text = text[:max(limit - 3, 0)] + "..."
    if isinstance(value, str):
        return f"{text} ({len(value)} characters)"
    if isinstance(value, (list, tuple, dict)):
        return f"{text} ({len(value)} {'entry' if len(value) == 1 else 'entries'})"
    return text


def shown_key(name, limit: int = 40) -> str:
    """Return a table key as a message names it.

    Bare when a short ASCII identifier (or a dotted path of them), else quoted and cut (a key
    may hold a line break or a megabyte), as :func:`shown` does.

    Parameters
    ----------
    name : object
        The key.
    limit : int
        The length (characters) of the longest key shown bare, and the cut of a quoted one.

    Returns
    -------
    str
        The key as text, one line.
    """
    if isinstance(name, str) and len(name) <= limit and all(
            part.isascii() and part.isidentifier() for part in name.split(".")):
        return name
    return shown(name, limit)
