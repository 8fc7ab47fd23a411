"""The argument parser of the ``snakeplan`` command: its subcommands and their flags."""

from __future__ import annotations

import argparse

from .._version import __version__
from ..errors import InputError
from .common import (
    _add_problem_arguments,
)
from .gaits import (
    _cmd_evaluate,
    _cmd_gaits,
    _cmd_list,
    _cmd_show,
    _cmd_solve,
    _cmd_sweep,
    _cmd_systems,
    _cmd_verify,
)
from .plans import (
    _cmd_library,
    _cmd_plan,
    _cmd_plot,
)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (usage stays available through --help)."""

    def error(self, message):
        raise InputError(f"{message} (usage: {self.prog} --help)")

_FORCE_HELP = ("replace a symbolic link or a file of another kind at an output path, or write into a device "
               "in place (the input file and directories are never replaced)")

_PARETO_HELP = ("draw the Pareto picture: the objective's measure against the positive work per cycle (J), by "
                "family, the non-dominated front joined, failed points left out (default: exactly when the only "
                "varied key is limits.work; --no-pareto: the picture over the grid)")

def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of the ``snakeplan`` command, with its subcommands.

    Each subcommand sets ``func``, its handler: ``args.func(args)`` returns the exit code. A
    usage error raises :class:`~snakeplan.errors.InputError` (one line, exit 2) instead of
    argparse's exit.

    Returns
    -------
    argparse.ArgumentParser
        The parser.
    """
    parser = _Parser(prog="snakeplan", description="Gait planning for mixed non-holonomic locomoting robots.")
    parser.add_argument("--version", action="version", version=f"snakeplan {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    p = sub.add_parser("systems", help="list the built-in systems with their kind and parameters")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_systems)

    p = sub.add_parser("gaits", help="list the built-in gaits (the paper's Table 1)")
    p.set_defaults(func=_cmd_gaits)

    p = sub.add_parser("list", help="list the named planning problems")
    p.set_defaults(func=_cmd_list)

    for cmd, helptext, func in (("show", "print a problem with its defaults filled in", _cmd_show),
                                ("solve", "solve a named problem (or a problem file) and write the solution", _cmd_solve)):
        p = sub.add_parser(cmd, help=helptext)
        _add_problem_arguments(p)
        p.add_argument("--starts", type=int, help="extra random starts (same as --set solver.starts=K)")
        if cmd == "solve":
            p.add_argument("-o", "--output", help="solution file (default: NAME.json in this folder)")
            p.add_argument("--force", action="store_true", help=_FORCE_HELP)
            p.add_argument("--quiet", action="store_true", help="no IPOPT progress")
            p.add_argument("--no-verify", action="store_true", help="skip the independent verification")
            p.add_argument("--plot", metavar="FILE.png", help="also draw the solved gait (see `snakeplan plot gait`)")
        p.set_defaults(func=func)

    p = sub.add_parser("verify", help="check solution files by independent re-simulation (exit 0 verified, "
                                      "1 failed, 2 input error, 3 solver not converged)")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("--against", metavar="PROBLEM", help="also check the file is not stale for this problem")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="with --against: the overrides the file was solved with (as given to solve)")
    p.add_argument("--intervals", type=int, help="with --against: the --intervals the file was solved with")
    p.add_argument("--tol", action="append", metavar="NAME=VALUE", help="override a named tolerance (repeatable)")
    p.set_defaults(func=_cmd_verify)

    p = sub.add_parser("plan", help="plan a motion from a start pose to a goal pose with a sequence of gaits "
                                    "(exit 0 verified, 1 failed verification, 2 input error, 3 not reachable)")
    p.add_argument("problem", nargs="?", help="a planning problem (named, marked [plan] in `snakeplan list`, "
                                              "or a .toml file with a [goal] table)")
    p.add_argument("--goal", metavar="X,Y,THETA", help="goal pose (m, m, rad; pi allowed, e.g. 1,0.5,pi/4)")
    p.add_argument("--start", metavar="X,Y,THETA", help="start pose (default 0,0,0)")
    p.add_argument("--families", metavar="F1,F2", help="allowed gait families (kinematic, dynamic, kinodynamic)")
    p.add_argument("--max-cycles", type=int, help="most cycles of one phase (default 40)")
    p.add_argument("--obstacle", action="append", metavar="SHAPE",
                   help="an obstacle (repeatable): a disc X,Y,R, box:XMIN,YMIN,XMAX,YMAX or polygon:X1,Y1,X2,Y2,... "
                        "(convex)")
    p.add_argument("--strategy", choices=("auto", "direct", "turn-move-turn", "corridor"),
                   help="phase structure (default auto)")
    p.add_argument("--keep-out", choices=("origin", "wheels", "body"),
                   help="what keeps out of the obstacles: the body origin (default), also every wheel, "
                        "or the whole body (origin, wheels and links)")
    p.add_argument("--tolerance", type=float, help="allowed final pose error, m and rad (default 1e-3)")
    p.add_argument("--no-refine", action="store_true",
                   help="keep the phases as solved one after another (no joint refinement in one NLP)")
    p.add_argument("--system", help="built-in system (with --goal; default that of --base)")
    p.add_argument("--param", action="append", metavar="KEY=VALUE", help="system parameter (repeatable)")
    p.add_argument("--base", default="vis-kinodynamic-x",
                   help="problem whose period, limits and transcription the phases use (with --goal)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key of the problem file")
    p.add_argument("-o", "--output", help="plan file (default NAME.json)")
    p.add_argument("--force", action="store_true", help=_FORCE_HELP)
    p.add_argument("--plot", metavar="FILE.png", help="also draw the plan")
    p.add_argument("--quiet", action="store_true", help="no per-phase progress")
    p.add_argument("--no-verify", action="store_true", help="skip the independent verification")
    p.set_defaults(func=_cmd_plan)

    p = sub.add_parser("library", help="the planner's gait library of a system: how far each family moves along "
                                       "x, y, theta in one cycle (solved once, then loaded from the cache)")
    p.add_argument("system", nargs="?", help="built-in system (default that of --base)")
    p.add_argument("--param", action="append", metavar="KEY=VALUE", help="system parameter (repeatable)")
    p.add_argument("--base", default="vis-kinodynamic-x",
                   help="problem whose period, limits and transcription the library uses")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key of the problem file")
    p.add_argument("--families", metavar="F1,F2", help="families (default all three)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--plot", metavar="PICTURE", help="draw the library's gaits over the height functions")
    p.add_argument("--steady", action="store_true",
                   help="also solve (or load) the steady reference phases that phases of 3 or more cycles start from")
    p.add_argument("--force", action="store_true", help="replace an existing picture that is not one")
    p.set_defaults(func=_cmd_library)

    p = sub.add_parser("sweep", help="solve a problem over a grid of parameter or limit values, warm-starting "
                                     "each point from its neighbour, on Dask (exit 0 all solved, 1 some unverified, "
                                     "2 input error, 3 some failed)")
    _add_problem_arguments(p)
    p.add_argument("--vary", action="append", metavar="KEY=START:STOP:COUNT",
                   help="a dotted key of the problem file and its values: START:STOP:COUNT or v1,v2,... "
                        "(repeatable: a Cartesian grid; e.g. system.params.L=0.3:0.9:7, limits.alpha_dot=1,2,3)")
    p.add_argument("--workers", type=int, help="processes of a local Dask cluster (default: CPU count; 0: serial)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://HOST:8786")
    p.add_argument("-o", "--output", metavar="DIR", help="sweep folder (default NAME-sweep); rerun to resume")
    p.add_argument("--no-continuation", action="store_true", help="start every point cold")
    p.add_argument("--no-retry", action="store_true", help="do not retry failed points")
    p.add_argument("--no-verify", action="store_true", help="skip the independent verification of each point")
    p.add_argument("--jit", action="store_true", help="compile each point's derivatives (pays off for long solves)")
    p.add_argument("--plot", metavar="FILE.png", help="picture of the sweep (default DIR/sweep.png)")
    p.add_argument("--pareto", action=argparse.BooleanOptionalAction, default=None, help=_PARETO_HELP)
    p.add_argument("--quiet", action="store_true", help="no per-point progress")
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser("plot", help="draw height/gamma functions, Delta_rho, a motion, a gait, a plan or a sweep "
                                    "(PNG, SVG, PDF)")
    p.add_argument("kind", help="height, gamma, delta-rho, motion, gait, plan or sweep")
    p.add_argument("targets", nargs="*", metavar="TARGET",
                   help="built-in gait names or solution files (motion: several in a grid; height/gamma/delta-rho: "
                        "curves drawn on top)")
    p.add_argument("--system", default="variable_inertia_snakeboard", help="built-in system for gait names and fields")
    p.add_argument("--param", action="append", metavar="KEY=VALUE", help="system parameter (repeatable)")
    p.add_argument("--cycles", type=int, help="gait cycles (default 1; a solution's own count)")
    p.add_argument("--full-model", action="store_true", help="simulate motions on the full unreduced model")
    p.add_argument("--grid", type=int, help="points per base axis for fields")
    p.add_argument("--direction", choices=("x", "y", "theta"), help="gait: whose height function is drawn")
    p.add_argument("--animate", metavar="FILE.gif", help="motion: also write an animated GIF")
    p.add_argument("--frames", type=int, default=60, help="frames of the animation (default 60)")
    p.add_argument("--pareto", action=argparse.BooleanOptionalAction, default=None, help="sweep: " + _PARETO_HELP)
    p.add_argument("-o", "--output", help="picture file (default KIND[-TARGET].png)")
    p.add_argument("--force", action="store_true", help=_FORCE_HELP)
    p.set_defaults(func=_cmd_plot)

    p = sub.add_parser("evaluate", help="drive a system's base along a gait and report the motion")
    p.add_argument("gait", nargs="?", help="built-in gait name, e.g. table1-kinodynamic-1")
    p.add_argument("--expr", action="append", metavar="EXPR",
                   help="closed-form component r_i(t) (repeat once per base variable) instead of a named gait")
    p.add_argument("--period", type=float, help="period of an --expr gait (s); default 2 pi")
    p.add_argument("--system", default="variable_inertia_snakeboard", help="built-in system (see `snakeplan systems`)")
    p.add_argument("--param", action="append", metavar="KEY=VALUE", help="system parameter (repeatable)")
    p.add_argument("--cycles", type=int, default=1, help="number of gait cycles (default 1)")
    p.add_argument("--rho0", type=float, default=0.0, help="initial scaled momentum (default 0)")
    p.add_argument("--full-model", action="store_true", help="integrate the full unreduced Lagrange-d'Alembert model")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_evaluate)
    return parser
