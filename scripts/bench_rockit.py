"""Benchmark: the gait problem vis-kinodynamic-x transcribed by rockit vs. by snakeplan.

The same optimal control problem is written a second time in rockit (PyPI ``rockit-meco``,
KU Leuven's optimal control front end to CasADi's Opti) and solved by the same IPOPT with the
same options (snakeplan's ``DEFAULT_IPOPT``: tol 1e-8, constr_viol_tol 1e-10, adaptive mu),
from the same seed (``best_seed``). The right-hand side is snakeplan's own
``ReducedDynamics.path_rhs``, so what differs is the transcription tool alone:

  * rockit: state (r, rdot) with rddot a piecewise-constant control (a C^1 piecewise
    quadratic base), rho, eta = ln h, the pose (x, y, theta) and the two phases of the
    objective's direction I_geo, I_dyn as states, all collocated by rockit's
    ``DirectCollocation`` (Radau, degree 3, N intervals, one collocation polynomial per
    interval); the NLP goes through ``casadi.Opti`` (MX graph, CasADi's own exact Hessian);
  * snakeplan: ``snakeplan.ocp.solve`` (C^1 cubic Hermite base, Radau-3 fiber states, the
    phases as exact quadratures, derivatives assembled interval by interval, compiled point
    derivatives; docs/optimizer.md).

Both have T = problem.period fixed, r(T) = r(0), rdot(T) = rdot(0), rho(0) = rho0,
eta(0) = ln h(r(0)), the pose from the identity, the kino-dynamic family constraint
(I_geo and I_dyn along x of the objective's sign, each >= kinodynamic_fraction of their sum),
the alpha and alpha_dot boxes, the singularity keep-out |r - s| >= margin around
``keep_out_points`` (none for this problem: the singular configurations (+-pi/2, -+pi/2) lie
0.37 rad outside the box) and the objective -x(T) + effort * integral |rddot|^2 dt / T.

Prints one line per N: rockit's build time (everything before IPOPT starts: the ocp, the seed
search and the seed's fiber integration, rockit's transcription and Opti's nlpsol with
CasADi's Hessian), IPOPT wall time (nlpsol's ``t_wall_total``), iterations, x per cycle (at
the collocated end state, and re-simulated by ``snakeplan.evaluate`` along rockit's curve,
which the cubic Hermite through rockit's knots reproduces exactly) and the largest violation
of the limits between nodes; snakeplan's build (wall - solve_time, which includes its seed
search and the re-simulation every Solution gets), solve, iterations and x; and the ratio of
the two wall times, measured in the same run, snakeplan after ``clear_caches()`` (its compiled
point derivatives come from its on-disk cache, warm after the first run ever). The system is
built, and rockit imported, once before either is timed.

Design. rddot is rockit's piecewise-constant control (not jerk): the base is then a C^1
piecewise quadratic, the nearest thing to snakeplan's C^1 piecewise cubic that rockit writes
directly (jerk control would make rddot continuous, a smaller space than snakeplan's
piecewise-linear, jumping rddot), and the effort integral ``ocp.integral(|u|^2,
grid='control')`` is exact. The guess is ``best_seed``: r, rdot as expressions of ``ocp.t``
(rockit evaluates them at every node and collocation root), rddot as the mean over each
interval (so integrating it reproduces the seed's rdot at the nodes), the fiber states
integrated along the seed by CVODES and interpolated. The base and the fiber are one vector
state each: rockit's ``set_initial`` costs per state symbol and per root (with nine state
symbols the build took 5.8 s at N = 60, with two 2.8 s).

Limits between nodes. rockit holds path constraints at the control nodes (``grid='control'``,
the default here). The violation is measured on 20 points per interval with
``sol.sample(expr, grid='integrator', refine=20)``, which evaluates rockit's own collocation
polynomials between the nodes; with rddot piecewise constant these are exact (rdot' - u and
r' - rdot are polynomials of degree 2 vanishing at the 3 Radau points, so rdot is linear and r
quadratic in each interval; checked: the cubic Hermite through the knots matches the dense
samples to 5e-15). rdot is linear, so its box holds wherever it holds at the nodes; r is
quadratic and can bulge past the box inside an interval by up to h |rdot|max / 4 (= pi/30 =
0.105 rad at N = 30). ``--limits inf`` uses rockit's ``grid='inf'`` instead: the box on the
Bernstein coefficients of each interval's state polynomial, i.e. on the whole curve, as
snakeplan does. It needs every joint angle and rate as a scalar state of its own (rockit
0.6.7 raises on a slice of a vector state, and on array bounds its spline code raises
UnboundLocalError). The keep-out is non-convex and held at the nodes in either mode.

Measured (2 cores, another job running; rockit-meco 0.6.7, CasADi 3.8.2), x per cycle (m),
[range of r2 in rad]:

  ==========================  ==============================  ==============================
  N                           30                              60
  rockit, limits at nodes     4.076 [-1.305, -0.16] viol .105 3.017 [-1.211, 0.04] viol .011
  rockit, --limits inf        2.894 [0.02, 1.2] (mirrored)    2.970 [-1.2, 0.03]
  rockit, --expand            2.367 [-1.239, 0.35] viol .039  2.378 [-1.210, 0.34] viol .010
  snakeplan                   2.323 [-1.2, 0.33]              3.073 [-1.2, 0.005]
  snakeplan, seeded by the    3.100 / 2.965 / 2.949           2.979 / 2.979 / 2.331
  three rockit curves
  ==========================  ==============================  ==============================

Time, one run with limits at the nodes: N = 30 rockit 2.5 s wall (build 1.3, IPOPT 1.1 s,
38 iterations) vs. snakeplan 1.1 s (0.9, 0.2 s, 27): 2.4x; N = 60 4.7 s (2.6, 2.0 s, 40) vs.
1.4 s (1.0, 0.4 s, 30): 3.6x (--limits inf: 3.9x, 8.6x; its Bernstein constraints double the
build). Per iteration at N = 60 rockit's IPOPT spends ~23 ms on itself and ~40 ms in the
functions (the MX Hessian of the Lagrangian ~26 ms per call): its NLP has 2771 variables,
every state at every collocation root, against snakeplan's 1445.

Why rockit's x differs from snakeplan's by more than a few %: (1) with limits at the nodes,
rockit's optimum at N = 30 uses the bulge of r2 past -1.2 rad between nodes (a larger
feasible set); its x is physical (re-simulated: 4.047) but for a curve the box does not
contain. (2) The problem has several local optima in two families, one near x = 2.32-2.38
(r2 reaching +0.33 rad) and one near 2.9-3.1 (r2 <= 0.04 rad, or its mirror image); which
one IPOPT reaches from the same seed depends on the tool, on N, on the order of the variables
and on round-off (``--expand`` changes only the latter and changes the family). Within a
family the tools agree: re-optimized by snakeplan at the same N, rockit's curves move by
0.3-2 % (2.970 -> 2.979, 3.017 -> 2.979, 2.378 -> 2.331, the base spaces differ: quadratic
vs. cubic pieces), and every rockit optimum re-simulated by ``snakeplan.evaluate`` gives
rockit's x to 1e-4 (0.7 % for the N = 30 node-limited curve, the collocation error of its
bang-bang rates) and is measured kinodynamic. So both tools solve the same physical problem.

``--problem vis-kinematic-x`` also works (no rho, eta, phases; |rdot^T sigma rdot| <= 1e-7 at
the collocation roots, ``grid='integrator_roots'``), but rockit's piecewise-quadratic base
cannot follow the rho_dot = 0 fields: 3 conditions per interval on 2 free parameters (the
over-determination docs/optimizer.md gives as the reason for snakeplan's cubic), and IPOPT
ends at a nearly motionless curve, x = 0.0026 / 0.0052 m per cycle after 332 / 385
iterations (snakeplan: 0.154 / 0.156), 7 / 29 s of IPOPT.

Usage: python scripts/bench_rockit.py [--intervals 30,60] [--problem vis-kinodynamic-x]
       [--limits nodes|inf] [--expand]
"""

from __future__ import annotations

import argparse
import math
import time

import casadi as ca
import numpy as np
from rockit import DirectCollocation, Ocp

import snakeplan as sp
from snakeplan import lie
from snakeplan.analysis import keep_out_points
from snakeplan.gaits import HermiteGait
from snakeplan.ocp import clear_caches, solve
from snakeplan.ocp.rows import KINEMATIC_BAND
from snakeplan.ocp.seeds import best_seed
from snakeplan.ocp.solve import DEFAULT_IPOPT, default_guess, ipopt_options

#: Points per interval at which the limits are measured between rockit's nodes.
REFINE = 20


def _fiber_seed(problem, system, gait, times, scale, kinematic):
    """The fiber states along the seed gait, integrated with CVODES from the problem's initial
    state (as snakeplan's ``guess_from_gait`` does): array (n_fiber, len(times))."""
    red = system.reduced
    i_dir, _ = problem.objective.direction
    t = ca.SX.sym("t")
    r, rd, _ = gait.function(t * scale)
    rd = rd * scale
    if kinematic:
        z = ca.SX.sym("z", 3)  # x, y, theta
        ode = ca.vertcat(*lie.body_to_world_rate(z[2], -red.A(r) @ rd, ca))
        z0 = np.zeros(3)
    else:
        z = ca.SX.sym("z", 7)  # rho, eta, x, y, theta, I_geo, I_dyn (along the objective)
        rho_dot, eta_dot, xi, xi_geo, xi_dyn = red.path_rhs(r, rd, z[0], z[1])
        ode = ca.vertcat(rho_dot, eta_dot, *lie.body_to_world_rate(z[4], xi, ca), xi_geo[i_dir], xi_dyn[i_dir])
        z0 = np.zeros(7)
        z0[0] = float(problem.rho0)
        z0[1] = math.log(float(red.h(gait.r([0.0])[0])))
    F = ca.integrator("fiber_seed", "cvodes", {"t": t, "x": z, "ode": ode}, 0.0, list(times[1:]),
                      {"abstol": 1e-10, "reltol": 1e-10, "max_num_steps": 100000})
    return np.hstack([z0[:, None], np.array(F(x0=z0)["xf"].full())])


def solve_rockit(problem, intervals, limits="nodes", expand=False) -> dict:
    """Solve ``problem`` (family kinodynamic, or kinematic) with rockit's direct collocation.

    Parameters
    ----------
    problem : snakeplan.Problem
        Its system, period, limits, objective (``maximize``), family, degree and scheme are
        used; ``intervals`` replaces its own.
    intervals : int
        N, the number of control (and collocation) intervals.
    limits : {"nodes", "inf"}
        Hold the alpha and alpha_dot boxes at the control nodes (rockit's ``grid='control'``)
        or on the whole curve (``grid='inf'``, Bernstein coefficients).
    expand : bool
        Pass ``expand=True`` to nlpsol (Opti's MX graph expanded to SX).

    Returns
    -------
    dict
        ``build_s`` (s before IPOPT starts), ``solve_s`` (IPOPT wall s), ``iterations``,
        ``x`` (displacement along x per cycle, collocated), ``success``, ``status``,
        ``limit_violation`` (largest violation of the boxes and of the keep-out on 20 points
        per interval, rad or rad/s, >= 0), ``wall_s`` (total), and ``gait`` (a
        :class:`~snakeplan.gaits.HermiteGait` reproducing rockit's base curve exactly, for
        re-simulation).
    """
    t_start = time.perf_counter()
    system = problem.build_system()
    red = system.reduced
    m = system.m
    T = float(problem.period)
    N = int(intervals)
    kinematic = problem.family == "kinematic"
    if problem.family not in ("kinodynamic", "kinematic") or problem.objective.maximize is None or problem.cycles != 1:
        raise ValueError("solve_rockit writes one-cycle kinodynamic or kinematic problems with a 'maximize' objective")
    lim = problem.limits
    lo, hi = lim.bounds("alpha", m)
    vlo, vhi = lim.bounds("alpha_dot", m)
    margin = float(lim.singularity_margin)
    points = keep_out_points(system, margin, float(np.min(lo)), float(np.max(hi))) if margin > 0 else np.zeros((0, m))
    i_dir, sign = problem.objective.direction

    ocp = Ocp(t0=0, T=T)
    # the base (r, rdot) as one vector state, the fiber as another: rockit's set_initial with
    # an expression of time costs per state symbol and per collocation root (measured at
    # N = 60: a 5.8 s build with nine state symbols, 2.8 s with two). grid='inf' constraints
    # accept plain state symbols only (rockit 0.6.7 raises on a slice of a vector state), so
    # with limits="inf" every joint angle and rate is a scalar state of its own
    if limits == "inf":
        q_parts = [ocp.state() for _ in range(2 * m)]
        q = ca.vertcat(*q_parts)
    else:
        q = ocp.state(2 * m)
        q_parts = None
    r, rd = q[:m], q[m:]
    u = ocp.control(m)  # rddot, piecewise constant
    if kinematic:  # rho = 0 all along: xi = -A rdot, and rho_dot = 0 is imposed instead
        z = ocp.state(3)  # x, y, theta
        xi = -red.A(r) @ rd
        g = z
        zdot = ca.vertcat(*lie.body_to_world_rate(g[2], xi, ca))
    else:
        z = ocp.state(7)  # rho, eta = ln h, x, y, theta, I_geo, I_dyn (along the objective)
        rho, eta, g, Igeo, Idyn = z[0], z[1], z[2:5], z[5], z[6]
        rho_dot, eta_dot, xi, xi_geo, xi_dyn = red.path_rhs(r, rd, rho, eta)
        zdot = ca.vertcat(rho_dot, eta_dot, *lie.body_to_world_rate(g[2], xi, ca), xi_geo[i_dir], xi_dyn[i_dir])
    if q_parts is None:
        ocp.set_der(q, ca.vertcat(rd, u))
    else:
        for j, e in enumerate(ca.vertsplit(ca.vertcat(rd, u))):
            ocp.set_der(q_parts[j], e)
    ocp.set_der(z, zdot)

    ocp.subject_to(ocp.at_t0(g) == 0)
    ocp.subject_to(ocp.at_tf(q) == ocp.at_t0(q))  # periodic base: r(T) = r(0), rdot(T) = rdot(0)
    if kinematic:
        # as snakeplan: |rdot^T sigma_rdot_rdot rdot| <= KINEMATIC_BAND at the collocation points
        kin = rd.T @ red.sigma_rdot_rdot(r) @ rd
        ocp.subject_to(-KINEMATIC_BAND <= (kin <= KINEMATIC_BAND), grid="integrator_roots")
    else:
        ocp.subject_to(ocp.at_t0(rho) == float(problem.rho0))
        ocp.subject_to(ocp.at_t0(eta) == ca.log(red.h(ocp.at_t0(r))))  # rho = h p needs h at the start
        ocp.subject_to(ocp.at_t0(ca.vertcat(Igeo, Idyn)) == 0)
        geo, dyn = sign * ocp.at_tf(Igeo), sign * ocp.at_tf(Idyn)
        f = float(problem.kinodynamic_fraction)
        ocp.subject_to(geo - f * (geo + dyn) >= 0)
        ocp.subject_to(dyn - f * (geo + dyn) >= 0)
        ocp.subject_to(geo + dyn >= 0)
    if q_parts is None:  # at the control nodes
        ocp.subject_to(ca.vertcat(lo, vlo) <= (q <= ca.vertcat(hi, vhi)))
    else:  # on the Bernstein coefficients of every interval's polynomial
        for j, (a_, b_) in enumerate(zip(np.concatenate([lo, vlo]), np.concatenate([hi, vhi]))):
            ocp.subject_to(float(a_) <= (q_parts[j] <= float(b_)), grid="inf")
    for s in points:  # non-convex: at the nodes in either mode (measured in between below)
        ocp.subject_to(ca.sumsqr(r - s) >= margin**2)
    ocp.add_objective(-sign * ocp.at_tf(g[i_dir]))
    if problem.objective.effort > 0:  # exact for piecewise-constant rddot
        ocp.add_objective(problem.objective.effort * ocp.integral(ca.sumsqr(u), grid="control") / T)

    ocp.method(DirectCollocation(N=N, M=1, degree=problem.degree, scheme=problem.scheme))
    # record_time: Opti's stats carry t_wall_total (IPOPT's call alone) only when asked
    ocp.solver("ipopt", {"ipopt": {**DEFAULT_IPOPT, **ipopt_options(problem)}, "print_time": False,
                         "record_time": True, "expand": bool(expand)})

    # the seed snakeplan uses; rddot as the mean over each interval, so that integrating the
    # control reproduces the seed's rdot at the nodes
    gait = best_seed(problem, system) or default_guess(problem, system)
    scale = gait.period / T
    _, Vk, _ = gait.sample(np.linspace(0, T, N + 1) * scale)
    ocp.set_initial(u, (np.diff(Vk * scale, axis=0) / (T / N)).T)
    # states as expressions of time, evaluated by rockit at every node and collocation root
    # (a numeric array on the control grid hits a bug in rockit 0.6.7's DirectCollocation,
    # NameError: kron, and would put the interval-start value at every root); the fiber
    # along the seed is integrated by CVODES and interpolated linearly on 20 points/interval
    r_t, rd_t, _ = gait.function(ocp.t * scale)
    dense = np.linspace(0, T, REFINE * N + 1)
    Z = _fiber_seed(problem, system, gait, dense, scale, kinematic)
    ocp.set_initial(q, ca.vertcat(r_t, rd_t * scale))
    ocp.set_initial(z, ca.interpolant("fiber_seed", "linear", [dense], Z.T.ravel().tolist())(ocp.t))

    t_call = time.perf_counter()
    sol = ocp.solve_limited()  # transcribes, builds Opti's nlpsol, runs IPOPT; no raise on failure
    t_end = time.perf_counter()
    stats = sol.stats
    solve_s = float(stats.get("t_wall_total", t_end - t_call))
    build_s = (t_end - t_start) - solve_s

    _, xT = sol.sample(g[i_dir], grid="control")
    ts, Rs = sol.sample(r, grid="integrator", refine=REFINE)  # rockit's polynomials between nodes
    _, Vs = sol.sample(rd, grid="integrator", refine=REFINE)
    ts, Rs, Vs = np.asarray(ts, dtype=float).ravel(), np.atleast_2d(Rs), np.atleast_2d(Vs)
    viol = max(0.0, float(np.max(Rs - hi)), float(np.max(lo - Rs)), float(np.max(Vs - vhi)), float(np.max(vlo - Vs)))
    for s in points:
        viol = max(viol, float(np.max(margin - np.linalg.norm(Rs - s, axis=1))))
    knots = slice(0, None, REFINE)
    curve = HermiteGait(ts[knots], Rs[knots][:-1], Vs[knots][:-1], name=f"rockit-N{N}")
    return {"build_s": build_s, "solve_s": solve_s, "iterations": int(stats.get("iter_count", 0)),
            "x": float(np.ravel(xT)[-1]), "success": bool(stats.get("success", False)),
            "status": str(stats.get("return_status", "unknown")), "limit_violation": viol,
            "wall_s": time.perf_counter() - t_start, "gait": curve}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--intervals", default="30,60", help="comma-separated N (default 30,60)")
    ap.add_argument("--problem", default="vis-kinodynamic-x", help="vis-kinodynamic-x or vis-kinematic-x")
    ap.add_argument("--limits", choices=("nodes", "inf"), default="nodes",
                    help="rockit's boxes at the control nodes (default) or on the whole curve (grid='inf')")
    ap.add_argument("--expand", action="store_true", help="rockit: expand Opti's MX graph to SX")
    args = ap.parse_args(argv)
    Ns = [int(v) for v in args.intervals.split(",") if v.strip()]
    base = sp.load_problem(args.problem)
    system = base.build_system()  # built (and cached) once, outside both timings
    print(f"{args.problem}: rockit {_rockit_version()} DirectCollocation {base.scheme}-{base.degree}, rddot piecewise "
          f"constant, limits at {'the nodes' if args.limits == 'nodes' else 'the whole curve (grid inf)'}"
          f"{', expand' if args.expand else ''}  vs  snakeplan.solve; IPOPT DEFAULT_IPOPT, same seed")
    for N in Ns:
        problem = base.replace(intervals=N)
        ro = solve_rockit(problem, N, limits=args.limits, expand=args.expand)
        x_sim = sp.evaluate(system, ro["gait"], cycles=1, rho0=problem.rho0).displacement.x
        clear_caches()
        t0 = time.perf_counter()
        sol = solve(problem)
        wall = time.perf_counter() - t0
        ok = "" if ro["success"] and sol.success else f"  [rockit {ro['status']}, snakeplan {sol.return_status}]"
        print(f"N={N:<4d} rockit build {ro['build_s']:5.2f} s solve {ro['solve_s']:5.2f} s {ro['iterations']:4d} it "
              f"x {ro['x']:+.4f} (re-sim {x_sim:+.4f}) viol {ro['limit_violation']:.1e} | "
              f"snakeplan build {wall - sol.solve_time:5.2f} s solve {sol.solve_time:5.2f} s {sol.iterations:4d} it "
              f"x {sol.displacement.x:+.4f} | wall rockit/snakeplan {ro['wall_s'] / wall:5.1f}x{ok}", flush=True)
    return 0


def _rockit_version() -> str:
    from importlib.metadata import version

    return version("rockit-meco")


if __name__ == "__main__":
    raise SystemExit(main())
