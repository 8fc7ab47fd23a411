"""What the commands share: reading a problem and its overrides, poses, progress lines."""

from __future__ import annotations

from ..errors import InputError


def _params(items) -> dict[str, str]:
    """Return the ``KEY=VALUE`` items of ``--param`` (or ``--tol``) as a dict of strings."""
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            from ..errors import shown

            raise InputError(f"--param expects KEY=VALUE, got {shown(item)}")
        out[key.strip()] = value.strip()
    return out

def _overrides(items) -> dict:
    """Return the ``--set KEY=VALUE`` items as a dict of dotted keys and parsed values."""
    from ..problems import parse_value

    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            from ..errors import shown

            raise InputError(f"--set expects KEY=VALUE (a dotted key of the problem file), got {shown(item)}")
        out[key.strip()] = parse_value(value.strip())
    return out

def _problem_overrides(args) -> dict:
    """Return the changes to the problem file that --set, --intervals and --starts ask for."""
    overrides = _overrides(getattr(args, "set", None))
    if getattr(args, "intervals", None) is not None:
        overrides["transcription.intervals"] = args.intervals
    if getattr(args, "starts", None) is not None:
        overrides["solver.starts"] = args.starts
    return overrides

def _add_problem_arguments(p) -> None:
    """Add PROBLEM, --set and --intervals: how show, solve and sweep name and change a problem."""
    p.add_argument("problem", help="a named problem (see `snakeplan list`) or a path to a .toml file")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a key of the problem file, e.g. transcription.intervals=40 (repeatable)")
    p.add_argument("--intervals", type=int, help="collocation intervals N (same as --set transcription.intervals=N)")

def _load(args):
    """Load the problem PROBLEM names, with the changes its options ask for."""
    from ..problems import load_problem

    return load_problem(args.problem, _problem_overrides(args))

class _ProgressLine:
    """IPOPT progress: one updating line on a terminal, a plain line every 10 iterations otherwise."""

    def __init__(self, stream):
        self.stream = stream
        self.tty = stream.isatty()
        self.shown = False

    def __call__(self, iteration, objective):
        if self.tty:
            self.stream.write(f"\r  IPOPT iteration {iteration:4d}   objective {objective:+.6e}")
            self.stream.flush()
            self.shown = True
        elif iteration % 10 == 0:
            self.stream.write(f"  IPOPT iteration {iteration:4d}   objective {objective:+.6e}\n")

    def close(self):
        if self.tty and self.shown:
            self.stream.write("\n")

def _problem_source(name) -> str:
    """Return the file a PROBLEM argument reads (as the loader resolves it), for the output checks."""
    from ..problems import problem_path

    return str(problem_path(name))

def _triple(text, what) -> tuple:
    """Return the three numbers of the X,Y,THETA text of option ``what`` (pi allowed)."""
    from ..errors import shown
    from ..expressions import constant

    parts = str(text).replace(" ", "").split(",")
    if len(parts) != 3 or not all(parts):
        raise InputError(f"{what} expects three numbers X,Y,THETA (pi allowed), got {shown(str(text))}")
    try:
        return tuple(constant(p) for p in parts)
    except InputError as exc:
        raise InputError(f"{what} expects X,Y,THETA: {exc}") from None

def _base_problem(args):
    """Return the problem ``--base`` names (with ``--set``), on ``--system`` / ``--param`` if given.

    The period, limits and transcription of a plan's phases or a gait library.
    """
    from ..problems import load_problem

    base = load_problem(args.base, _overrides(args.set))
    if args.system or args.param:
        base = base.replace(system=args.system or base.system, params=_params(args.param) or {}, robot=None)
    return base

def _one_line(exc) -> str:
    """Return an error's message on one line (IPOPT and CasADi messages can span several)."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    return "; ".join(lines) if lines else type(exc).__name__
