"""Benchmark: evaluating a gait with snakeplan vs. the way a user would without it.

Prints, in one run:
  * the time to build the variable inertia snakeboard's symbolic reduction (uncached);
  * the time per evaluated cycle of a Table 1 gait with ``snakeplan.evaluate`` (CasADi
    reduced model, CVODES), both for the whole call and for the integration alone;
  * the same evaluation with a hand-written numpy right-hand side of the reduced equations
    and ``scipy.integrate.solve_ivp`` (DOP853, the right choice at this tolerance; RK45 too),
    at the same tolerance;
  * their ratio, and the agreement of the two answers (target <= 1e-8).

Usage: python scripts/bench_evaluate.py [--gait table1-kinodynamic-1] [--cycles 3] [--repeat 5]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.integrate import solve_ivp

import snakeplan as sp
from snakeplan import simulate
from snakeplan.systems import robots

TOL = 1e-12


#: Two Table 1 gaits written in numpy by hand, with their derivatives, as a user would.
S2 = math.sqrt(2.0)
NUMPY_GAITS = {
    "table1-kinodynamic-1": (
        lambda t: (-(math.pi / 2 * math.sin(t) + math.pi / 4 * math.cos(t)) / S2,
                   (-math.pi / 2 * math.sin(t) + math.pi / 4 * math.cos(t)) / S2),
        lambda t: (-(math.pi / 2 * math.cos(t) - math.pi / 4 * math.sin(t)) / S2,
                   (-math.pi / 2 * math.cos(t) - math.pi / 4 * math.sin(t)) / S2),
    ),
    "table1-dynamic-2": (
        lambda t: (math.pi / 10 * (2 * math.sin(3 * t) - 5), math.pi / 6 * (math.sin(t) - 3)),
        lambda t: (math.pi / 10 * 6 * math.cos(3 * t), math.pi / 6 * math.cos(t)),
    ),
}


def numpy_vis_rhs(gait_r, gait_rdot, m=1.0, R=1.0, L=0.5):
    """The reduced equations of the variable inertia snakeboard written out in numpy from
    the paper's (6)-(8): reconstruction (3) and the momentum equation in the unscaled p."""

    def blocks(a1, a2):
        s1, c1, s2, c2 = math.sin(a1), math.cos(a1), math.sin(a2), math.cos(a2)
        I = m * R * np.array([[2 / R, 0, -s1 + s2], [0, 2 / R, c1 - c2],
                              [-s1 + s2, c1 - c2, 2 * (L**2 + 2 * R**2) / R + 2 * L * (c1 + c2)]])
        IA = m * R * np.array([[-s1, s2], [c1, -c2], [2 * R + L * c1, 2 * R + L * c2]])
        w1 = np.array([-s1, c1, R + L * c1])
        w2 = np.array([s2, -c2, R + L * c2])
        dw1 = np.array([-c1, -s1, -L * s1])
        dw2 = np.array([c2, s2, -L * s2])
        return I, IA, w1, w2, dw1, dw2

    def rhs(t, y):
        p, th = y[0], y[3]
        (a1, a2), (ad1, ad2) = gait_r(t), gait_rdot(t)
        I, IA, w1, w2, dw1, dw2 = blocks(a1, a2)
        Om = np.cross(w1, w2)
        Om_dot = np.cross(dw1, w2) * ad1 + np.cross(w1, dw2) * ad2
        K = np.vstack([w1, w2, Om @ I])
        rd = np.array([ad1, ad2])
        xi = np.linalg.solve(K, np.array([-R * ad1, -R * ad2, p - Om @ IA @ rd]))
        mu = I @ xi + IA @ rd
        ad_star = np.array([xi[2] * mu[1], -xi[2] * mu[0], xi[1] * mu[0] - xi[0] * mu[1]])
        pdot = Om_dot @ mu + Om @ ad_star
        c, s = math.cos(th), math.sin(th)
        return [pdot, c * xi[0] - s * xi[1], s * xi[0] + c * xi[1], xi[2]]

    return rhs


def best_of(fn, repeat):
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gait", default="table1-kinodynamic-1", choices=sorted(NUMPY_GAITS))
    ap.add_argument("--cycles", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    board = robots.variable_inertia_snakeboard(1.0, 1.0, 0.5)  # uncached build
    red = board.reduced
    t_build = time.perf_counter() - t0
    gait = sp.gaits.get(args.gait)
    n = args.cycles
    T = n * gait.period

    t_cold, _ = best_of(lambda: sp.evaluate(board, gait, cycles=n), 1)  # builds the integrator
    t_eval, motion = best_of(lambda: sp.evaluate(board, gait, cycles=n), args.repeat)

    # integration alone: the CVODES call evaluate() makes, without set-up and post-processing
    import casadi as ca

    f = red.path_rhs
    t = ca.SX.sym("t")
    r, rd, _ = gait.function(t)
    x = ca.SX.sym("x", 11)
    outs = f(r, rd, x[0], x[1])
    ode = ca.vertcat(outs[0], outs[1], *sp.lie.body_to_world_rate(x[4], outs[2], ca), outs[3], outs[4])
    grid = list(np.linspace(0, T, n * simulate.SAMPLES_PER_CYCLE + 1)[1:])
    integ = ca.integrator("bench", "cvodes", {"t": t, "x": x, "ode": ode}, 0.0, grid,
                          {"abstol": TOL, "reltol": TOL, "linear_multistep_method": "adams"})
    x0 = np.zeros(11)
    x0[1] = math.log(float(red.h(gait.r([0.0])[0])))
    t_int, _ = best_of(lambda: integ(x0=x0), args.repeat)

    rhs = numpy_vis_rhs(*NUMPY_GAITS[gait.name])
    t_eval_grid = np.linspace(0, T, n * simulate.SAMPLES_PER_CYCLE + 1)
    base = {}
    for method in ("DOP853", "RK45"):
        reps = args.repeat if method == "DOP853" else 1
        base[method] = best_of(lambda: solve_ivp(rhs, (0, T), [0.0, 0.0, 0.0, 0.0], method=method, rtol=TOL,
                                                 atol=TOL, t_eval=t_eval_grid), reps)
    t_np, sol = base["DOP853"]
    agree = float(np.max(np.abs(sol.y[1:, -1] - motion.pose[-1])))
    sol_rk = base["RK45"][1]
    agree_rk = float(np.max(np.abs(sol_rk.y[1:, -1] - motion.pose[-1])))

    per = lambda s: 1e3 * s / n  # noqa: E731  (ms per cycle)
    print(f"gait {gait.name}, {n} cycles, tolerance {TOL:g}, best of {args.repeat}")
    print(f"  build + reduce variable_inertia_snakeboard      {1e3 * t_build:9.1f} ms")
    print(f"  snakeplan.evaluate, first call (builds CVODES)  {per(t_cold):9.2f} ms/cycle")
    print(f"  snakeplan.evaluate (whole call)                 {per(t_eval):9.2f} ms/cycle")
    print(f"  snakeplan CVODES integration alone              {per(t_int):9.2f} ms/cycle")
    print(f"  numpy rhs + solve_ivp DOP853 (baseline)         {per(t_np):9.2f} ms/cycle")
    print(f"  numpy rhs + solve_ivp RK45                      {per(base['RK45'][0]):9.2f} ms/cycle")
    print(f"  ratio baseline / evaluate                       {t_np / t_eval:9.1f} x")
    print(f"  ratio baseline / integration                    {t_np / t_int:9.1f} x")
    print(f"  final pose agreement snakeplan vs DOP853        {agree:9.2e}")
    print(f"  final pose agreement snakeplan vs RK45          {agree_rk:9.2e}")
    ok = per(t_eval) < 10.0 and t_np / t_eval >= 30.0 and agree <= 1e-8
    print(f"  targets (< 10 ms/cycle, >= 30x, <= 1e-8): {'met' if ok else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
