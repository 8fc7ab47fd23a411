"""solve(problem) -> Solution: transcribe, solve with IPOPT, re-simulate, measure.

The solver's failure is data: a Solution always comes back, with IPOPT's return status,
the iterations, the time, the last iterate and the most violated named constraint groups.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from contextlib import contextmanager
from dataclasses import replace

import casadi as ca
import numpy as np

from ..errors import SnakeplanError
from ..gaits import FourierGait, Gait
from ..interrupts import reraise, watch
from ..schema.problem import Problem
from ..simulate import check_regular
from ..solution import Solution
from .derivatives import mapped_nlp, objective_gradient
from .seeds import best_seed
from .steady import SteadyPhaseProblem, SteadyTranscription
from .transcription import Transcription

#: IPOPT options unless the problem says otherwise.
DEFAULT_IPOPT = {"max_iter": 500, "tol": 1e-8, "constr_viol_tol": 1e-10, "print_level": 0, "sb": "yes",
                 "mu_strategy": "adaptive"}
#: A solve from a previous solution and its multipliers: start near the barrier's end (a small
#: mu) and keep the iterate where it is (tiny bound pushes); a problem's solver table overrides.
WARM_START = {"warm_start_init_point": "yes", "mu_init": 1e-6, "warm_start_bound_push": 1e-9,
              "warm_start_mult_bound_push": 1e-9}

def ipopt_options(problem) -> dict:
    """Return the IPOPT options a problem asks for.

    Its checked ``solver`` table (files and the CLI can set only these), then the Python
    API's ``unchecked_ipopt``, passed as given.

    Parameters
    ----------
    problem : Problem
        The problem.

    Returns
    -------
    dict
        The options, ``unchecked_ipopt`` winning over ``solver`` (without
        :data:`DEFAULT_IPOPT`, which they update when the solver is built).
    """
    return {**problem.solver, **problem.unchecked_ipopt}


def _solver(tr: Transcription, options: dict, callback):
    """Build IPOPT for the transcription, with ``callback`` (a :class:`_Progress`) at every iteration."""
    ipopt = dict(DEFAULT_IPOPT)
    ipopt.update(options)
    opts = {"ipopt": ipopt, "print_time": False, "iteration_callback": callback, **tr.derivatives}
    if tr.derivatives:  # every derivative is supplied: the mapped graph builds ~15x faster
        return ca.nlpsol("gait_nlp", "ipopt", mapped_nlp(tr), {**opts, "grad_f": objective_gradient(tr)})
    return ca.nlpsol("gait_nlp", "ipopt", tr.nlp, opts)


def default_guess(problem: Problem, system, seed: int | None = None) -> Gait:
    """Return a Fourier seed inside the joint box.

    A loop of radius 35 % of the box around its centre (seed None) or a seeded random
    two-harmonic curve; its rates are scaled down into 90 % of the rate box where they
    exceed it.

    Parameters
    ----------
    problem : Problem
        Its joint and rate boxes (``limits.alpha``, ``limits.alpha_dot``) and its period.
    system : MixedSystem
        The system (its base dimension m).
    seed : int, optional
        Seed of the random curve; None gives the loop.

    Returns
    -------
    Gait
        A :class:`~snakeplan.gaits.FourierGait` of period ``problem.period`` (s).
    """
    m = system.m
    lo, hi = problem.limits.bounds("alpha", m)
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)  # (m,)
    if seed is None:
        cos = np.zeros((m, 2))
        sin = np.zeros((m, 2))
        cos[0, 0] = 0.35 * half[0]
        if m > 1:
            sin[1, 0] = 0.35 * half[1]
        mean = mid.copy()
    else:
        rng = np.random.default_rng(seed)
        mean = mid + 0.2 * half * rng.uniform(-1, 1, m)
        cos = 0.3 * half[:, None] * rng.uniform(-1, 1, (m, 2)) * [1.0, 0.5]
        sin = 0.3 * half[:, None] * rng.uniform(-1, 1, (m, 2)) * [1.0, 0.5]
    # keep the guess inside the rate box too: scale the rates down if needed
    g = FourierGait(mean, cos, sin, problem.period, name="fourier-seed")
    vmax = np.max(np.abs(g.rdot(np.linspace(0, problem.period, 200))))
    vlim = float(np.min(np.abs(problem.limits.alpha_dot)))
    if vmax > 0.9 * vlim:
        f = 0.9 * vlim / vmax
        g = FourierGait(mean, cos * f, sin * f, problem.period, name="fourier-seed")
    return g


def solve(problem: Problem, callback=None):
    """Solve a gait design problem.

    The problem is transcribed (cached by its structure) and solved with IPOPT from every
    starting point: the guess (a Solution, warm from its iterate and multipliers when the NLP
    layout is the same, else from its curve; a gait; or without a guess the seed of
    :func:`~snakeplan.ocp.seeds.best_seed`, else :func:`default_guess`), then
    ``problem.starts`` seeded random starts (those that reach a singular configuration are
    left out). The best result is kept: a success before a failure, then the lower objective.

    Parameters
    ----------
    problem : Problem
        The gait design problem.
    callback : callable, optional
        Called as ``callback(iteration, objective)`` during IPOPT's iterations.

    Returns
    -------
    Solution
        Always returned; ``success`` is False when IPOPT did not converge.

    Raises
    ------
    InputError
        If the problem does not fit its system (e.g. a family that needs a momentum the system
        has not, or custom terms that return the wrong kind of expression).
    SingularConfigurationError
        If a gait given as the guess reaches a singular configuration.
    SnakeplanError
        If the guess is neither a Gait nor a Solution.
    snakeplan.errors.Interrupted
        On an interrupt (Ctrl-C, SIGTERM) inside IPOPT.
    """
    system = problem.build_system()
    tr = _transcription(problem, system)
    starts = _starting_points(problem, system, tr)
    best = None
    for label, x0, lam in starts:
        sol = _solve_once(problem, system, tr, x0, lam, label, callback)
        if best is None or _better(sol, best):
            best = sol
    return replace(best, starts_tried=len(starts))


# Transcriptions and IPOPT instances are kept for problems that differ only in their guess,
# starts or names: building the NLP and its exact Hessian takes seconds, and warm starts,
# multi-starts and sweeps re-solve the same structure.
_CACHE_SIZE = 8
_TRANSCRIPTIONS: OrderedDict = OrderedDict()
_SOLVERS: OrderedDict = OrderedDict()


def clear_caches() -> None:
    """Forget cached transcriptions and IPOPT instances (benchmarks measure cold builds).

    Up to 8 of each are kept otherwise, for problems that differ only in their guess, starts
    or names; after this the next solve builds its NLP and IPOPT instance anew.
    """
    _TRANSCRIPTIONS.clear()
    _SOLVERS.clear()


def _remember(cache, key, build):
    if key in cache:
        cache.move_to_end(key)
        return cache[key]
    value = build()
    cache[key] = value
    while len(cache) > _CACHE_SIZE:
        cache.popitem(last=False)
    return value


def _transcription(problem, system) -> Transcription:
    kind = SteadyTranscription if isinstance(problem, SteadyPhaseProblem) else Transcription
    return _remember(_TRANSCRIPTIONS, problem.structure_key(), lambda: kind(problem, system))


def _better(a, b) -> bool:
    if a.success != b.success:
        return a.success
    return a.objective < b.objective


def _starting_points(problem, system, tr):
    out = []
    g = problem.guess
    if isinstance(g, Solution):
        # the iterate and multipliers carry over only to the same NLP layout (a loaded file has
        # no multipliers, and limits or custom constraints can change the number of rows)
        same = (g.problem.layout_key() == problem.layout_key() and g.x is not None and g.lam_g is not None
                and len(g.x) == tr.x.numel() and len(g.lam_g) == tr.ng)
        if same:
            out.append(("warm start", np.asarray(g.x, dtype=float), (g.lam_x, g.lam_g)))
        else:
            out.append(("previous solution", tr.guess_from_gait(g.to_gait(), problem), None))
    elif isinstance(g, Gait):
        check_regular(system, g, problem.period)
        out.append((f"gait {g.name}", tr.guess_from_gait(g, problem), None))
    elif g is None:
        seed = best_seed(problem, system) or default_guess(problem, system)
        out.append((f"seed {seed.name}", tr.guess_from_gait(seed, problem), None))
    else:
        raise SnakeplanError(f"unsupported initial guess of type {type(g).__name__}; give a Gait or a Solution")
    for i in range(problem.starts):
        seed = problem.seed * 1000 + i
        gait = default_guess(problem, system, seed=seed)
        try:
            check_regular(system, gait, problem.period)
        except SnakeplanError:
            continue
        out.append((f"random start {seed}", tr.guess_from_gait(gait, problem), None))
    return out


#: Seconds between two progress lines of one IPOPT solve inside :func:`reporting`.
PROGRESS_SECONDS = 5.0
#: The reporter of :func:`reporting`, and the running solve's bounds and clock.
_REPORT: dict = {"fn": None}


@contextmanager
def reporting(fn):
    """Report the progress of long IPOPT solves to ``fn`` while inside.

    While inside, every IPOPT solve that runs longer than PROGRESS_SECONDS calls
    ``fn(line)`` every PROGRESS_SECONDS: its iterations, wall time, objective and largest
    constraint violation (so a person can follow a long solve).

    Parameters
    ----------
    fn : callable
        Called as ``fn(line)`` with one line of text (str).

    Yields
    ------
    None
        Leaving the block restores the reporter outside it.
    """
    old = _REPORT.get("fn")
    _REPORT["fn"] = fn
    try:
        yield
    finally:
        _REPORT["fn"] = old


def _start_report(progress, lbg, ubg) -> None:
    """Start a solve's report: its iteration count from 0, its bounds for the violation, the clock."""
    progress.it = 0
    now = time.perf_counter()
    _REPORT.update(lbg=np.asarray(lbg, dtype=float).ravel(), ubg=np.asarray(ubg, dtype=float).ravel(),
                   start=now, last=now)


class _Progress(ca.Callback):
    """IPOPT iteration callback, for :func:`solve`'s ``callback`` and :func:`reporting`.

    It forwards (iteration, objective) to ``fn`` (the ``callback`` of :func:`solve`), and
    inside :func:`reporting` a progress line every PROGRESS_SECONDS. One lives with each
    IPOPT instance (CasADi keeps no reference to it).
    """

    def __init__(self, nx, ng, fn=None):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.fn, self.it = nx, ng, fn, 0
        self.construct("progress", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        if n in ("f",):
            return ca.Sparsity.scalar()
        if n in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if n in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        if self.fn is not None:
            self.fn(self.it, float(arg[1]))
        self.it += 1
        report = _REPORT.get("fn")
        if report is not None:
            now = time.perf_counter()
            if now - _REPORT["last"] >= PROGRESS_SECONDS:
                _REPORT["last"] = now
                g = np.asarray(arg[2]).ravel()
                lbg, ubg = _REPORT["lbg"], _REPORT["ubg"]
                viol = float(np.max(np.maximum(lbg - g, g - ubg), initial=0.0)) if g.size == lbg.size else math.nan
                report(f"            ... {self.it} iterations, {now - _REPORT['start']:.0f} s, objective "
                       f"{float(arg[1]):.4g}, constraint violation {max(viol, 0.0):.1e}")
        return [0]


def _built(tr, options, callback):
    """Build an IPOPT instance and its _Progress callback: the two live and are cached together."""
    progress = _Progress(tr.x.numel(), tr.ng, callback)
    return _solver(tr, options, progress), progress


def solution_from_nlp(*, problem, system, transcription, x, objective, g, lam_x, lam_g, success, return_status,
                      iterations, solve_time, build_time, function_time, start, detail="") -> Solution:
    """Build the :class:`~snakeplan.solution.Solution` of one IPOPT run on ``transcription``.

    The largest violation of each named constraint group (and of the variable bounds) is
    measured here against the bounds of this problem: the transcription serves every problem
    of its structure, so its own bounds are not this problem's.

    Parameters
    ----------
    problem : Problem
        The problem solved.
    system : MixedSystem
        The system it was solved on.
    transcription : Transcription
        The NLP IPOPT ran on (of ``problem``'s structure).
    x : (n_x,) ndarray
        IPOPT's iterate.
    objective : float
        The objective there.
    g : (n_g,) ndarray
        The constraint values there.
    lam_x : (n_x,) ndarray
        The multipliers of the variable bounds.
    lam_g : (n_g,) ndarray
        The multipliers of the constraint rows.
    success : bool
        IPOPT's verdict; the Solution's ``success`` holds only with ``Solve_Succeeded`` and a
        finite objective as well.
    return_status : str
        IPOPT's return status.
    iterations : int
        IPOPT's iterations.
    solve_time : float
        Wall time (s) of IPOPT.
    build_time : float
        Wall time (s) of building the NLP and solver.
    function_time : float
        Wall time (s) of the function evaluations inside IPOPT.
    start : str
        Which starting point gave this run.
    detail : str, optional
        What else is known of the outcome (IPOPT's own error text).

    Returns
    -------
    Solution
        The knots, the collocated fiber states by name, the end state, the outcome and the
        violations.
    """
    tr = transcription
    parts = tr.unpack(x)
    b = tr.bounds(problem)
    viol = {}
    for grp in tr.groups:
        gi = g[grp.start:grp.stop]
        v = np.maximum(b["lbg"][grp.start:grp.stop] - gi, gi - b["ubg"][grp.start:grp.stop])
        viol[grp.name] = max(viol.get(grp.name, 0.0), float(np.max(np.maximum(v, 0.0), initial=0.0)))
    xb = np.maximum(b["lbx"] - x, x - b["ubx"])
    viol["variable bounds"] = float(np.max(np.maximum(xb, 0.0), initial=0.0))
    states = {name: parts["z"][..., i] for i, name in enumerate(tr.state_names)}
    return Solution(problem=problem, system=system, r=parts["r"], rdot=parts["rdot"], states=states,
                    state_names=tr.state_names, z_end=parts["z_end"], tau=tr.tau, objective=objective,
                    success=success and return_status == "Solve_Succeeded" and bool(np.isfinite(objective)),
                    return_status=return_status, iterations=iterations, solve_time=solve_time,
                    build_time=build_time, function_time=function_time, violations=viol, x=x, lam_x=lam_x,
                    lam_g=lam_g, start=start, detail=detail)


def run_ipopt(make_solver, args: dict) -> tuple[dict, dict, float, float]:
    """Build (or fetch) an IPOPT instance and run it once; IPOPT's failures are data.

    The run of :func:`solve` and :meth:`~snakeplan.ocp.multiphase.JointNLP.solve`: a run that
    throws (e.g. an evaluation error at the first iterate, or an option IPOPT refuses when
    the instance is created) comes back as a failed result, not as an exception.

    Parameters
    ----------
    make_solver : callable
        () -> (nlpsol Function, its progress callback or None). It runs inside the guard: an
        option IPOPT refuses raises when the instance is created.
    args : dict
        The arguments of nlpsol: ``x0`` (n_x,), ``lbx``, ``ubx``, ``lbg`` (n_g,), ``ubg``, and
        optionally ``p``, ``lam_x0``, ``lam_g0``.

    Returns
    -------
    result : dict
        ``x``, ``g``, ``lam_x``, ``lam_g`` as 1-D arrays and ``f`` as a float: IPOPT's
        iterate, or (when IPOPT threw) the start with f = NaN and zero multipliers.
    stats : dict
        IPOPT's statistics; when it threw, ``success`` False, ``return_status``
        ``Invalid_Option`` or ``Exception``, ``iter_count`` 0 and ``message`` the error's
        last line.
    started, finished : float
        ``time.perf_counter()`` when IPOPT started iterating and when it stopped (the time
        before ``started`` went into building).

    Raises
    ------
    snakeplan.errors.Interrupted
        On an interrupt (Ctrl-C, SIGTERM) inside IPOPT, never returned as a failed solve.
    """
    x0 = np.asarray(args["x0"], dtype=float)
    n_g = np.asarray(args["lbg"]).size
    started = time.perf_counter()
    try:
        S, progress = make_solver()
        _start_report(progress, args["lbg"], args["ubg"])
        started = time.perf_counter()
        with watch():  # Ctrl-C inside IPOPT raises Interrupted here, not a failed optimum
            res = S(**args)
        stats = S.stats()
        out = {k: np.array(res[k].full()).ravel() for k in ("x", "g", "lam_x", "lam_g")}
        out["f"] = float(res["f"])
    except RuntimeError as exc:
        reraise(exc)
        # IPOPT threw (e.g. an evaluation error at the first iterate): report it as data
        text = str(exc)
        status = "Invalid_Option" if "Invalid options" in text or "Unknown option" in text else "Exception"
        stats = {"success": False, "return_status": status, "iter_count": 0,
                 "message": (text.strip().splitlines() or [""])[-1]}
        out = {"x": x0, "f": math.nan, "g": np.zeros(n_g), "lam_x": np.zeros(x0.size), "lam_g": np.zeros(n_g)}
    return out, stats, started, time.perf_counter()


def _solve_once(problem, system, tr, x0, lam, label, callback):
    options = ipopt_options(problem)
    b = tr.bounds(problem)
    x0 = np.clip(x0, b["lbx"], b["ubx"])
    args = {"x0": x0, **b}
    if lam is not None and lam[0] is not None:
        args["lam_x0"], args["lam_g0"] = lam
        options = {**WARM_START, **options}
    def make_solver():
        if callback is None:
            key = (problem.structure_key(), tuple(sorted((k, repr(v)) for k, v in options.items())))
            return _remember(_SOLVERS, key, lambda: _built(tr, options, None))
        return _built(tr, options, callback)  # (the callback is bound when IPOPT is created)

    t_build = time.perf_counter()
    res, stats, t0, t1 = run_ipopt(make_solver, args)
    max_iter = int({**DEFAULT_IPOPT, **options}.get("max_iter", 3000))
    if not 0 <= int(stats.get("iter_count", 0)) <= max_iter + 1:
        stats["iter_count"] = 0  # IPOPT stopped before iterating (e.g. Invalid_Option): the counter is unset
    fn_time = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_")) if stats else 0.0
    return solution_from_nlp(
        problem=problem, system=system, transcription=tr,
        x=res["x"], objective=res["f"], g=res["g"], lam_x=res["lam_x"], lam_g=res["lam_g"],
        success=bool(stats.get("success", False)),
        return_status=str(stats.get("return_status", "unknown")), iterations=int(stats.get("iter_count", 0)),
        solve_time=t1 - t0, build_time=t0 - t_build, function_time=float(fn_time), start=label,
        detail=str(stats.get("message", "")),
    )
