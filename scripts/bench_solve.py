"""Benchmark: where snakeplan's solve time goes as N grows, re-solves of one structure, and peers.

Prints, in one run:

* for N = 30, 60, 120, 240, 480 and the named problems vis-kinodynamic-x and vis-kinematic-x:
  IPOPT iterations, IPOPT seconds (``Solution.solve_time``), ms per iteration, the NLP build
  split into transcription (``Transcription`` and its derivative assembly,
  ``tr.derivatives``) and nlpsol creation (``Solution.build_time``), the rest of ``solve()``
  (seed search, guess), the return status and x per cycle; whether build <= IPOPT holds;
  and the exponent p of a least-squares fit ms/iteration ~ N^p (log-log) per problem. Every
  row starts from ``clear_caches()`` (a cold NLP build) with the compile cache warm: each row
  is preceded by an untimed solve of the same problem and N with IPOPT stopped after 3
  iterations, which builds (and if need be compiles) everything a full solve does. IPOPT's
  ``max_iter`` is capped (``--max-iter``, default 300) so that vis-kinematic-x at N = 480,
  which may not converge, stays within minutes; an unconverged row is marked so;
* a second solve of vis-kinodynamic-x at N = 80 (its own) with another rate box (``limits.alpha_dot``)
  and effort weight: both are NLP bounds and parameters, so the transcription and the IPOPT
  instance of the first solve serve it (``len(_SOLVERS)`` stays 1); its NLP build time
  against the target of 50 ms, and the rest of its ``solve()`` wall besides IPOPT;
* peers, in the same run: rockit (``bench_rockit.solve_rockit``, same problem, same IPOPT
  options and seed, limits at its nodes) against snakeplan's ``solve()`` wall at N = 60 and 80, and
  the Fourier + SLSQP + ``solve_ivp`` baseline (``baseline``) against snakeplan on
  vis-kinematic-x; then ``python -m snakeplan.cli solve vis-kinodynamic-x --intervals 80``
  end to end in a fresh process (median of 3) against rockit's total wall, with the largest
  violation of the limits between the nodes for both curves (20 points per interval);
* the targets as met / NOT met, with the numbers.

rockit's wall is measured in this process with rockit imported and the system built
beforehand, so the end-to-end ratio charges Python's start and snakeplan's imports to
snakeplan alone.

Usage: python scripts/bench_solve.py [--problems vis-kinodynamic-x,vis-kinematic-x] [--max-n 480]
       [--max-iter 300] [--skip-rockit] [--skip-baseline] [--baseline-iterations 40]
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize

import snakeplan as sp
from snakeplan.analysis import keep_out_points
from snakeplan.ocp import Objective, clear_caches

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_cli import CHILD_ENV
from bench_evaluate import numpy_vis_rhs

# the module, not the function snakeplan.ocp re-exports under the same name: its
# _transcription and best_seed are wrapped with timers, and its _SOLVERS counted
solve_mod = importlib.import_module("snakeplan.ocp.solve")

#: Effort weight of the baseline's objective (that of the named problem vis-kinematic-x).
EFFORT = 0.01
KIN_BAND = 1e-4

INTERVALS = (30, 60, 120, 240, 480)
PROBLEMS = ("vis-kinodynamic-x", "vis-kinematic-x")
#: N of the re-solve and of the peer comparisons: the named problem's own, whose file verifies
#: (at N = 60 its prediction error, 1.2e-4, is just over verify's tolerance).
PEER_N = 80
#: N at which rockit is compared in this process (at 80 it stops at IPOPT's iteration limit).
ROCKIT_N = (60, 80)
#: IPOPT iterations of the untimed solve before each row (enough to build everything).
WARM_ITERATIONS = 3
#: Points per interval at which the limits are checked between the nodes (as bench_rockit).
REFINE = 20
#: A violation of the limits below this (rad, rad/s) counts as holding them.
LIMIT_TOL = 1e-6

TARGET_RESOLVE_BUILD = 0.050
TARGET_ROCKIT_RATIO = 10.0


# -- timing one solve ------------------------------------------------------------------------

SPENT = {"transcription": 0.0, "seed search": 0.0}


def _instrument():
    """Wrap solve's transcription and seed search with timers (into SPENT).

    The wrapped transcription also assembles the derivatives: ``tr.derivatives`` is built
    lazily, inside nlpsol's creation, so without this ``Solution.build_time`` would hold
    both the assembly and nlpsol. Returns a function that restores the originals."""
    originals = solve_mod._transcription, solve_mod.best_seed

    def transcription(problem, system):
        t0 = time.perf_counter()
        try:
            tr = originals[0](problem, system)
            tr.derivatives  # noqa: B018  (assembled here, timed as transcription)
            return tr
        finally:
            SPENT["transcription"] += time.perf_counter() - t0

    def seed(*a, **k):
        t0 = time.perf_counter()
        try:
            return originals[1](*a, **k)
        finally:
            SPENT["seed search"] += time.perf_counter() - t0

    solve_mod._transcription, solve_mod.best_seed = transcription, seed

    def restore():
        solve_mod._transcription, solve_mod.best_seed = originals
    return restore


def timed_solve(problem, cold=True) -> dict:
    """One ``solve(problem)``, timed by step; ``cold`` clears the NLP caches first.

    Returns
    -------
    dict
        ``sol``, ``wall`` (the solve() call), ``ipopt``, ``transcription``, ``nlpsol``,
        ``build`` (the two together), ``seeds``, ``rest`` (wall - IPOPT - build: seed search,
        guess, bounds, unpacking) and ``resim`` (the re-simulation, which Solution does
        lazily on first use of ``motion``; timed after the call).
    """
    if cold:
        clear_caches()
    for k in SPENT:
        SPENT[k] = 0.0
    t0 = time.perf_counter()
    sol = solve_mod.solve(problem)
    wall = time.perf_counter() - t0
    t1 = time.perf_counter()
    try:
        sol.motion  # noqa: B018
    except sp.SnakeplanError:
        pass  # an unconverged curve may not re-simulate; x is then reported as nan
    resim = time.perf_counter() - t1
    build = SPENT["transcription"] + sol.build_time
    return {"sol": sol, "wall": wall, "ipopt": sol.solve_time, "transcription": SPENT["transcription"],
            "nlpsol": sol.build_time, "build": build, "seeds": SPENT["seed search"],
            "rest": wall - sol.solve_time - build, "resim": resim}


def x_per_cycle(sol) -> float:
    try:
        return float(sol.displacement.x)
    except sp.SnakeplanError:
        return math.nan


def curve_violation(sol, problem, system) -> float:
    """Largest violation (>= 0, rad or rad/s) of the joint and rate boxes and the keep-out on
    REFINE points per interval of the solution's curve, between the nodes included."""
    m = system.m
    lim = problem.limits
    lo, hi = lim.bounds("alpha", m)
    vlo, vhi = lim.bounds("alpha_dot", m)
    t = np.linspace(0.0, float(problem.period), REFINE * int(problem.intervals), endpoint=False)
    R, V, _ = sol.to_gait().sample(t)
    viol = max(0.0, float(np.max(R - hi)), float(np.max(lo - R)), float(np.max(V - vhi)), float(np.max(vlo - V)))
    margin = float(lim.singularity_margin)
    if margin > 0:
        for s in keep_out_points(system, margin, float(np.min(lo)), float(np.max(hi))):
            viol = max(viol, float(np.max(margin - np.linalg.norm(R - s, axis=1))))
    return viol


def verdict(ok: bool) -> str:
    return "met    " if ok else "NOT met"


# -- 1. cost growth with N ----------------------------------------------------------------------

def scaling(names, ns, max_iter, targets):
    print(f"1. cost growth with N (cold NLP build, compile cache warm; IPOPT max_iter {max_iter}; "
          f"build = transcription + nlpsol; rest = seed search, guess)")
    print(f"  {'problem':<18} {'N':>4} {'it':>4} {'IPOPT s':>8} {'ms/it':>7} {'transcr s':>9} {'nlpsol s':>8} "
          f"{'build s':>8} {'build<=IPOPT':>12} {'rest s':>6} {'wall s':>7}  {'x/cycle m':>9}  status")
    for name in names:
        pts = []
        for n in ns:
            problem = sp.load_problem(name).replace(intervals=n, solver={"max_iter": max_iter})
            clear_caches()
            solve_mod.solve(problem.replace(solver={"max_iter": WARM_ITERATIONS}))  # untimed: warms the compile cache
            m = timed_solve(problem)
            sol = m["sol"]
            ms = 1e3 * sol.solve_time / sol.iterations if sol.iterations else math.nan
            ok = m["build"] <= m["ipopt"]
            status = sol.return_status if sol.success else f"{sol.return_status} (NOT converged)"
            print(f"  {name:<18} {n:4d} {sol.iterations:4d} {m['ipopt']:8.2f} {ms:7.1f} {m['transcription']:9.2f} "
                  f"{m['nlpsol']:8.3f} {m['build']:8.2f} {'met' if ok else 'NOT met':>12} {m['rest']:6.2f} "
                  f"{m['wall']:7.2f}  {x_per_cycle(sol):+9.4f}  {status}", flush=True)
            targets.append((f"build <= IPOPT, {name} N={n}", ok,
                            f"build {m['build']:.2f} s vs IPOPT {m['ipopt']:.2f} s"))
            if sol.iterations:
                pts.append((n, ms, m["build"]))
        if len(pts) >= 2:
            logn = np.log([p[0] for p in pts])
            p_it = np.polyfit(logn, np.log([p[1] for p in pts]), 1)[0]
            p_build = np.polyfit(logn, np.log([p[2] for p in pts]), 1)[0]
            print(f"  {name}: IPOPT time per iteration ~ N^{p_it:.2f}, build ~ N^{p_build:.2f} "
                  f"(least squares in log-log over N = {', '.join(str(p[0]) for p in pts)})")


# -- 2. a second solve of the same structure --------------------------------------------------

def resolve(targets):
    base = sp.load_problem("vis-kinodynamic-x").replace(intervals=PEER_N)
    other = base.replace(limits=dataclasses.replace(base.limits, alpha_dot=(-1.8, 1.8)),
                         objective=Objective(maximize="x", effort=0.08))
    system = base.build_system()
    print(f"2. second solve of the same structure with new parameters (vis-kinodynamic-x, N = {PEER_N}): "
          f"alpha_dot {base.limits.alpha_dot} -> {other.limits.alpha_dot}, effort {base.objective.effort} -> "
          f"{other.objective.effort}")
    first = timed_solve(base)
    second = timed_solve(other, cold=False)
    same_key = base.structure_key() == other.structure_key()
    n_solvers, n_tr = len(solve_mod._SOLVERS), len(solve_mod._TRANSCRIPTIONS)
    for label, m in (("first (cold)", first), ("second", second)):
        sol = m["sol"]
        print(f"  {label:<13} NLP build {1e3 * m['build']:7.1f} ms (transcription {1e3 * m['transcription']:6.1f}, "
              f"nlpsol {1e3 * m['nlpsol']:6.1f})  IPOPT {m['ipopt']:5.2f} s {sol.iterations:3d} it  "
              f"wall - IPOPT {m['wall'] - m['ipopt']:5.2f} s (seed search {m['seeds']:.2f}, other "
              f"{m['wall'] - m['ipopt'] - m['build'] - m['seeds']:.2f}; re-simulation afterwards "
              f"{m['resim']:.2f})  x/cycle {x_per_cycle(sol):+.4f}  {sol.return_status}")
    vmax = float(np.max(np.abs(second["sol"].to_gait().sample(
        np.linspace(0, float(other.period), REFINE * PEER_N, endpoint=False))[1])))
    print(f"  structure keys equal: {same_key}; after both solves len(_SOLVERS) = {n_solvers}, "
          f"len(_TRANSCRIPTIONS) = {n_tr} ({'reused' if n_solvers == 1 and n_tr == 1 else 'NOT reused'}); "
          f"second solve max |alpha_dot| {vmax:.4f} rad/s (box 1.8), limits violation "
          f"{curve_violation(second['sol'], other, system):.1e}")
    reused = n_solvers == 1 and n_tr == 1
    targets.append(("second solve reuses the transcription and the IPOPT instance (len(_SOLVERS) == 1)", reused,
                    f"_SOLVERS {n_solvers}, _TRANSCRIPTIONS {n_tr}"))
    targets.append((f"second solve NLP build < {1e3 * TARGET_RESOLVE_BUILD:.0f} ms",
                    second["build"] < TARGET_RESOLVE_BUILD,
                    (f"{1e3 * second['build']:.1f} ms; rest of solve() besides IPOPT "
                     f"{second['wall'] - second['ipopt']:.2f} s")))


# -- 3. peers -----------------------------------------------------------------------------

def cli_wall(args: list[str], repeats: int) -> tuple[float, int, str]:
    """Median wall (s) of ``python -m snakeplan.cli ARGS`` in a fresh process, the last
    return code and the last line of its stderr."""
    times, rc, err = [], 0, ""
    for _ in range(repeats):
        t0 = time.perf_counter()
        # (with Python's bytecode cache, as an installed copy runs)
        done = subprocess.run([sys.executable, "-m", "snakeplan.cli", *args], stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True, check=False, env=CHILD_ENV)
        times.append(time.perf_counter() - t0)
        rc = done.returncode
        err = (done.stderr.strip().splitlines() or [""])[-1]
    return statistics.median(times), rc, err


def peers(args, targets):
    print(f"3. peers (N = {', '.join(map(str, ROCKIT_N))}, measured in this run)")
    kd = sp.load_problem("vis-kinodynamic-x").replace(intervals=PEER_N)
    system = kd.build_system()  # built once, outside every timing
    ro = None
    if args.skip_rockit:
        print("  rockit: skipped (--skip-rockit)")
    else:
        try:
            from bench_rockit import _rockit_version, solve_rockit
        except ImportError as exc:
            print(f'  rockit is not installed ({exc}); pip install ".[bench]" to compare; skipped')
        else:
            for n in ROCKIT_N:
                prob = kd.replace(intervals=n)
                r = solve_rockit(prob, n)
                ours = timed_solve(prob)
                viol = curve_violation(ours["sol"], prob, system)
                print(f"  N={n}: rockit {_rockit_version()} vis-kinodynamic-x: wall {r['wall_s']:.2f} s (build "
                      f"{r['build_s']:.2f}, IPOPT {r['solve_s']:.2f} s, {r['iterations']} it), x/cycle {r['x']:+.4f}, "
                      f"{r['status']}, limits violated between nodes by up to {r['limit_violation']:.1e}")
                print(f"  N={n}: snakeplan solve(): wall {ours['wall']:.2f} s (build {ours['build']:.2f}, IPOPT "
                      f"{ours['ipopt']:.2f} s, {ours['sol'].iterations} it; re-simulation afterwards {ours['resim']:.2f} s), "
                      f"x/cycle {x_per_cycle(ours['sol']):+.4f}, {ours['sol'].return_status}, limits violated by up to "
                      f"{viol:.1e}")
                print(f"  N={n}: wall rockit / snakeplan solve(): {r['wall_s'] / ours['wall']:.1f}x"
                      + ("" if r["success"] else " (rockit did not converge: its time to give up)"))
                if n == PEER_N:
                    ro = r

    if args.skip_baseline:
        print("  SLSQP baseline: skipped (--skip-baseline)")
    else:
        kin = sp.load_problem("vis-kinematic-x")
        wall, res, x, rho_res = baseline(kin, args.baseline_iterations)
        ours = timed_solve(kin)
        print(f"  baseline Fourier(4) + SLSQP (<= {args.baseline_iterations} iterations) + solve_ivp, vis-kinematic-x: "
              f"{wall:.1f} s, {res.nit} it, status {res.status} ({res.message}), x/cycle {x:+.4f}, "
              f"max |p| at the 24 samples {rho_res:.1e}")
        x_ours = x_per_cycle(ours["sol"])
        print(f"  snakeplan solve() vis-kinematic-x N={kin.intervals}: wall {ours['wall']:.2f} s "
              f"({ours['sol'].iterations} it), x/cycle {x_ours:+.4f}, {ours['sol'].return_status}")
        print(f"  wall baseline / snakeplan solve(): {wall / ours['wall']:.1f}x; x snakeplan / baseline "
              f"{x_ours / x if x else math.nan:.1f}")

    if ro is None:
        return
    folder = tempfile.mkdtemp(prefix="snakeplan-bench-solve-")
    cmd = ["solve", "vis-kinodynamic-x", "--intervals", str(PEER_N), "--quiet", "-o", os.path.join(folder, "kd.json")]
    cli_wall(cmd, 1)  # the compile cache for this N, should no row above have warmed it
    wall, rc, err = cli_wall(cmd, 3)
    # the command exits 1 also when it wrote a solution that failed its verification (e.g. a
    # prediction error just over tolerance): its wall is then still the whole pipeline's, so
    # the written file, not the exit code, says whether the run counts
    try:
        written = sp.Solution.load(os.path.join(folder, "kd.json"))
        viol = curve_violation(written, kd, system)
    except Exception as exc:  # noqa: BLE001  (reported, not fatal: a benchmark prints what it can)
        viol = math.nan
        err = err or f"{type(exc).__name__}: {exc}"
    ratio = ro["wall_s"] / wall
    # a rockit run that stops at its iteration limit gives no answer: its wall is not a time
    # to the same result, so the target counts only against a converged rockit
    ok = ratio >= TARGET_ROCKIT_RATIO and viol <= LIMIT_TOL and bool(ro["success"])
    print(f"  end to end: `snakeplan solve vis-kinodynamic-x --intervals {PEER_N}` in a fresh process {wall:.2f} s "
          f"(median of 3, exit {rc}{'' if rc == 0 else ': ' + err}), its curve violates the limits by up to {viol:.1e}; "
          f"rockit {ro['wall_s']:.2f} s in this process, violating them between nodes by up to "
          f"{ro['limit_violation']:.1e}: {ratio:.1f}x, target >= {TARGET_ROCKIT_RATIO:.0f}x {verdict(ok).strip()}")
    targets.append((f"end to end >= {TARGET_ROCKIT_RATIO:.0f}x faster than rockit, limits on the whole curve", ok,
                    (f"CLI {wall:.2f} s vs rockit {ro['wall_s']:.2f} s = {ratio:.1f}x; violation snakeplan "
                     f"{viol:.1e}, rockit between nodes {ro['limit_violation']:.1e}; CLI exit {rc}; rockit "
                     f"{ro['status']}")))


# -- the SLSQP baseline ------------------------------------------------------------------------

def baseline(problem, iterations):
    """Fourier (4 harmonics) + SLSQP + solve_ivp, finite-difference gradients, same limits;
    for the purely kinematic family |p| <= KIN_BAND at 24 sample times (as equalities they
    outnumber the 18 coefficients and SLSQP stops at once)."""
    T = problem.period
    K = 4
    lo, hi = problem.limits.alpha
    vmax = problem.limits.alpha_dot[1]
    ts = np.linspace(0, T, 49)
    tk = np.linspace(0, T, 25)[:-1]

    def unpack(p):
        mean = p[:2]
        a = p[2:2 + 2 * K].reshape(2, K)
        b = p[2 + 2 * K:].reshape(2, K)
        return mean, a, b

    def gait(p):
        mean, a, b = unpack(p)
        w = 2 * math.pi / T
        k = np.arange(1, K + 1)

        def r(t):
            return mean + a @ np.cos(k * w * t) + b @ np.sin(k * w * t)

        def rdot(t):
            return a @ (-k * w * np.sin(k * w * t)) + b @ (k * w * np.cos(k * w * t))
        return r, rdot

    cache = {}

    def simulate(p):
        key = p.tobytes()
        if key not in cache:
            r, rdot = gait(p)
            rhs = numpy_vis_rhs(r, rdot)
            cache[key] = solve_ivp(rhs, (0, T), [0.0, 0.0, 0.0, 0.0], method="DOP853", rtol=1e-8, atol=1e-10,
                                   dense_output=True)
        return cache[key]

    def objective(p):
        _, a, b = unpack(p)
        w = 2 * math.pi / T
        k = np.arange(1, K + 1)
        effort = 0.5 * np.sum((a**2 + b**2) * (k * w) ** 4)  # (1/T) integral |rddot|^2
        return -simulate(p).y[1, -1] + EFFORT * effort

    def constraints(p):
        r, rdot = gait(p)
        R = np.array([r(t) for t in ts])
        V = np.array([rdot(t) for t in ts])
        out = [(R - lo).ravel(), (hi - R).ravel(), (vmax - np.abs(V)).ravel()]
        return np.concatenate(out)

    def kinematic(p):
        sol = simulate(p)
        return sol.sol(tk)[0]  # p (unscaled momentum) == 0  <=>  rho == 0

    p0 = np.zeros(2 + 4 * K)
    p0[2] = 0.35 * hi  # the same loop snakeplan's default seed starts from
    p0[2 + 2 * K + K] = 0.35 * hi
    cons = [{"type": "ineq", "fun": constraints}]
    if problem.family == "kinematic":
        cons.append({"type": "ineq", "fun": lambda p: KIN_BAND - np.abs(kinematic(p))})
    t0 = time.perf_counter()
    res = minimize(objective, p0, method="SLSQP", constraints=cons,
                   options={"maxiter": iterations, "ftol": 1e-8})
    wall = time.perf_counter() - t0
    x = simulate(res.x).y[1, -1]
    rho_res = float(np.max(np.abs(kinematic(res.x))))
    return wall, res, x, rho_res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", default=",".join(PROBLEMS),
                    help=f"comma-separated named problems of the N table (default {','.join(PROBLEMS)})")
    ap.add_argument("--max-n", type=int, default=INTERVALS[-1], help="largest N of the table (default 480)")
    ap.add_argument("--max-iter", type=int, default=300, help="IPOPT max_iter in the table (default 300)")
    ap.add_argument("--skip-rockit", action="store_true", help="no rockit, hence no end-to-end comparison")
    ap.add_argument("--skip-baseline", action="store_true", help="no SLSQP baseline")
    ap.add_argument("--baseline-iterations", type=int, default=40)
    args = ap.parse_args(argv)
    names = [n.strip() for n in args.problems.split(",") if n.strip()]
    ns = [n for n in INTERVALS if n <= args.max_n]

    t_start = time.perf_counter()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    print(f"snakeplan, Radau-3, IPOPT + MUMPS (CasADi {ca.__version__}); {os.cpu_count()} cores, load average "
          f"{load:.2f}; compile cache {os.environ.get('SNAKEPLAN_CACHE') or '~/.cache/snakeplan'}", flush=True)
    targets = []
    restore = _instrument()
    try:
        if ns and names:
            scaling(names, ns, args.max_iter, targets)
        resolve(targets)
        peers(args, targets)
    finally:
        restore()
    print("targets:")
    for label, ok, value in targets:
        print(f"  {verdict(ok)}  {label} ({value})")
    print(f"(benchmark run {time.perf_counter() - t_start:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
