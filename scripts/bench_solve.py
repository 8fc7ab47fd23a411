"""Benchmark: solving gait NLPs with snakeplan vs. a Fourier + SLSQP + solve_ivp baseline.

Prints, in one run:
  * build time (seed search + transcription + derivative assembly) and solve time (IPOPT
    iterations, wall time, share in function evaluations) for the named problems
    vis-kinematic-x and vis-kinodynamic-x at N = 60;
  * the same for N = 30, 60, 120, 240 (vis-kinodynamic-x), to show how the cost grows with N;
  * the kinematic-x goal solved the way a user would without snakeplan: a Fourier-parameterised
    gait under the same limits optimized by scipy.optimize.minimize (SLSQP) around a
    solve_ivp simulation of a hand-written numpy model, and the time ratio.

Usage: python scripts/bench_solve.py [--baseline-iterations 40] [--skip-baseline]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize

import snakeplan as sp
from snakeplan.ocp import clear_caches, solve

# builds are timed from nothing: a fresh folder for the compiled derivative functions, so
# that "build" includes compiling them (once per problem structure)
os.environ["SNAKEPLAN_CACHE"] = tempfile.mkdtemp(prefix="snakeplan-bench-")

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_evaluate import numpy_vis_rhs  # noqa: E402

#: Effort weight of the baseline's objective (that of the named problem vis-kinematic-x).
EFFORT = 0.01
KIN_BAND = 1e-4


def run(problem):
    """Solve from a cold cache: returns (build s, Solution)."""
    clear_caches()
    t0 = time.perf_counter()
    sol = solve(problem)
    total = time.perf_counter() - t0
    return total - sol.solve_time, sol


def row(label, build, sol):
    share = sol.function_time / sol.solve_time if sol.solve_time else float("nan")
    x = sol.displacement.x
    print(f"  {label:<22} build {build:6.2f} s  solve {sol.solve_time:6.2f} s  {sol.iterations:4d} it  "
          f"fn share {share:4.0%}  x/cycle {x:+.4f} m  {sol.return_status}  family {sol.family}")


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
        mean, a, b = unpack(p)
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
    ap.add_argument("--baseline-iterations", type=int, default=40)
    ap.add_argument("--skip-baseline", action="store_true")
    ap.add_argument("--baseline-only", action="store_true", help="skip the snakeplan scaling table")
    args = ap.parse_args(argv)

    print("snakeplan, variable inertia snakeboard, Radau-3, IPOPT + MUMPS (cold caches; build includes compiling the point derivatives)")
    results = {}
    for fam in ("kinematic", "kinodynamic"):
        build, sol = run(sp.load_problem(f"vis-{fam}-x").replace(intervals=60))
        results[fam] = (build, sol)
        row(f"vis-{fam}-x N=60", build, sol)
    if not args.baseline_only:
        print("cost growth with N (vis-kinodynamic-x):")
        for n in (30, 60, 120, 240):
            build, sol = run(sp.load_problem("vis-kinodynamic-x").replace(intervals=n))
            row(f"N={n}", build, sol)
    if args.skip_baseline:
        return 0
    print(f"baseline: Fourier(4) + SLSQP (<= {args.baseline_iterations} iterations) + solve_ivp, kinematic-x")
    wall, res, x, rho_res = baseline(sp.load_problem("vis-kinematic-x"), args.baseline_iterations)
    build, sol = results["kinematic"]
    print(f"  SLSQP: {wall:.1f} s, {res.nit} iterations, status {res.status} ({res.message}), x/cycle {x:+.4f} m, "
          f"max |p| at the 24 samples {rho_res:.1e}")
    ours = build + sol.solve_time
    print(f"  snakeplan kinematic-x N=60: {ours:.2f} s (build + solve), x/cycle {sol.displacement.x:+.4f} m")
    print(f"  time ratio baseline / snakeplan: {wall / ours:.1f} x;  objective ratio (x): "
          f"{sol.displacement.x / x if x else float('nan'):.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
