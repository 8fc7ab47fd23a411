"""The ``snakeplan`` command line: argument parsing and dispatch only.

Exit codes: 0 success; 1 a computation failed (e.g. a gait reaches a singular
configuration, or a solution disagrees with its re-simulation); 2 a usage or input error;
3 a failed optimum: the solver did not converge, or its optimum is motionless or of another
family (said in words; the file is still written, never over a good one); 130 / 143
interrupted by SIGINT / SIGTERM (existing files are left as they were). Errors are one line
on stderr, mapped to their exit code in :func:`main` alone, without a traceback unless
``--debug`` is given.
"""

from __future__ import annotations

import sys

from ..errors import SnakeplanError, exit_code
from ..results import PREDICTION_TOL
from .common import _one_line
from .parser import build_parser

__all__ = ["PREDICTION_TOL", "build_parser", "main"]


def main(argv=None) -> int:
    """Run the CLI and return its exit code (see the module docstring).

    SIGINT and SIGTERM end the command, inside native code too (:mod:`snakeplan.interrupts`);
    an error is one line on stderr, mapped to its exit code here.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program's name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit code: 0 success (also when the output pipe is closed, e.g. by ``head``); 1 a
        failed computation, out of memory or an internal error; 2 a usage or input error (and
        no subcommand: the help is printed); 3 a failed optimum; 128 + the signal's number
        when interrupted (130 / 143).

    Raises
    ------
    SnakeplanError
        Only with ``--debug``, which re-raises the error for its traceback (and any other
        exception but a broken pipe, MemoryError or an interrupt).
    SystemExit
        ``--help`` and ``--version`` (argparse's exit, status 0, after printing).
    """
    import signal

    from .. import interrupts

    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    previous = interrupts.install()  # SIGINT and SIGTERM end the command, inside native code too
    try:
        args = build_parser().parse_args(argv)
        if not getattr(args, "func", None):
            build_parser().print_help()
            return 2
        return int(args.func(args))
    except SnakeplanError as exc:
        if debug:
            raise
        print(f"snakeplan: error: {_one_line(exc)}", file=sys.stderr)
        return exit_code(exc)
    except BrokenPipeError:  # output piped into e.g. `head`
        sys.stderr.close()
        return 0
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"snakeplan: interrupted by {signal.Signals(signum).name}; files already there were left as they were",
              file=sys.stderr)
        return 128 + signum
    except MemoryError:
        print("snakeplan: error: out of memory", file=sys.stderr)
        return 1
    except Exception as exc:  # a bug: still one line, and the way to the traceback
        if debug:
            raise
        print(f"snakeplan: internal error: {type(exc).__name__}: {_one_line(exc)} (rerun with --debug for the "
              "traceback, and please report it)", file=sys.stderr)
        return 1
    finally:
        interrupts.restore(previous)
