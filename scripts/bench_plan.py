"""Benchmark: motion planning to goals at increasing distances.

Prints, for the variable inertia snakeboard (the base of the named problem vis-plan-mixed),
the time to plan to goals along a ray at increasing distance (all with the same heading),
the number of phases and cycles found, the phase solves tried and the IPOPT iterations, and
the time to verify each plan (independent re-simulation incl. the full model). The gait
library (3 one-cycle solves per family, and for the families with momentum the steady
reference phases along x, y and theta) is built once, first, and reported separately.
Two ratios: each plan's time over the first goal's (how cost grows with the distance), and
over one one-cycle gait solve at the same N measured in the same run (vis-kinodynamic-x, or
snakeboard-forward for the snakeboard, its NLP built from nothing): what a plan costs in
gait solves. With
``--strategy turn-move-turn`` the plans have three phases and the joint refinement runs: the
"refined" column gives the cycles before -> after and the time it took.

``--scenes line,wall,boxes`` adds the obstacle scenes, from rest at the origin: ``line`` a
disc of 0.1 m on the straight line to (1, 0.5, pi/4); ``wall`` three discs of 0.15 m across
the line to (1.5, 0, 0) with a 0.3 m gap below it; ``boxes`` a corridor 0.5 m wide between
two boxes 1.4 m long to (2, 0, 0). ``--problem snakeboard-plan`` plans the original
snakeboard instead (its named problem's base). The ``stages`` column splits the plan time:
library, corridor search, phase solves, refinement.

Usage: python scripts/bench_plan.py [--problem vis-plan-mixed|snakeboard-plan] [--families ...]
                                    [--distances 0.5,1,2,5,10] [--scenes line,wall,boxes]
                                    [--strategy auto|direct|turn-move-turn|corridor] [--intervals N]
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time

# builds are timed from nothing: a fresh folder for the compiled derivative functions
os.environ["SNAKEPLAN_CACHE"] = tempfile.mkdtemp(prefix="snakeplan-bench-")

from snakeplan.obstacles import Disc, Polygon  # noqa: E402
from snakeplan.planning import (  # noqa: E402
    gait_library,
    load_plan_problem,  # noqa: E402
    plan,
    save_plan,
    steady_reference,
)
from snakeplan.verification import verify  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", default="kinematic,dynamic,kinodynamic")
    ap.add_argument("--distances", default="0.5,1,2,5,10", help="goal distances along the ray (m)")
    ap.add_argument("--heading", type=float, default=math.pi / 4, help="goal heading (rad)")
    ap.add_argument("--strategy", default="auto", choices=("auto", "direct", "turn-move-turn", "corridor"))
    ap.add_argument("--problem", default="vis-plan-mixed", help="the named plan problem whose base is planned")
    ap.add_argument("--scenes", default="", help="obstacle scenes: line, wall, boxes (comma-separated)")
    ap.add_argument("--intervals", type=int, default=None, help="collocation intervals (default the problem's, 60)")
    args = ap.parse_args(argv)
    fams = tuple(f for f in args.families.split(",") if f)
    over = {"transcription.intervals": args.intervals} if args.intervals else None
    base = load_plan_problem(args.problem, over).replace(families=fams, strategy=args.strategy, start=(0.0, 0.0, 0.0),
                                                         obstacles=())
    system = base.base.build_system()
    t0 = time.perf_counter()
    lo, hi = base.base.limits.alpha
    import numpy as np

    junction = np.full(system.m, 0.5 * (lo + hi))
    for fam in fams:
        gait_library(base, system, junction, fam)
        if fam != "kinematic":  # and the steady reference phases (what `snakeplan library --steady` solves)
            for d in ("x", "y", "theta"):
                steady_reference(base, system, junction, fam, d)
    print(f"gait library ({', '.join(fams)}) with the steady references: {time.perf_counter() - t0:.1f} s")
    from snakeplan.ocp.solve import clear_caches, solve
    from snakeplan.problems import load_problem

    # the system's own one-cycle gait problem: kino-dynamic, maximize x
    reference = {"variable_inertia_snakeboard": "vis-kinodynamic-x", "snakeboard": "snakeboard-forward"}[system.name]
    one = load_problem(reference, {"transcription.intervals": base.base.intervals})
    clear_caches()  # the one-cycle solve pays its NLP build, as a plan's first phase does
    t1 = time.perf_counter()
    ref = solve(one)
    gait_s = time.perf_counter() - t1
    print(f"one one-cycle gait solve ({reference}, N = {one.intervals}): {gait_s:.2f} s, "
          f"{ref.iterations} iterations, {ref.return_status}")
    print(f"{'goal (x, y, theta)':<28} {'plan s':>7} {'ratio':>6} {'x gait':>6} {'phases':>6} {'cycles':>6} {'solves':>6} "
          f"{'IPOPT it':>8} {'verify s':>8} {'refined':>14} {'stages (lib/corr/phase/ref s)':>29}  goal error (full model)")
    rows = []
    for dist in (float(v) for v in args.distances.split(",") if v):
        goal = (dist * math.cos(math.atan2(0.5, 1.0)), dist * math.sin(math.atan2(0.5, 1.0)), args.heading)
        rows.append((f"({goal[0]:.2f}, {goal[1]:.2f}, {goal[2]:.2f})", goal, ()))
    for name in (v for v in args.scenes.split(",") if v):
        rows.append((f"scene {name}", *SCENES[name]))
    first = None
    with tempfile.TemporaryDirectory() as tmp:
        for label, goal, obstacles in rows:
            t1 = time.perf_counter()
            pl = plan(base.replace(goal=goal, obstacles=obstacles, name="bench"))
            dt = time.perf_counter() - t1
            first = first or dt
            st = pl.stages
            stages = "/".join(f"{st.get(k, 0.0):.1f}" for k in ("library", "corridor", "phase solves", "refinement"))
            if not pl.success:
                print(f"{label:<28} {dt:7.1f} {dt / first:6.2f} {dt / gait_s:6.1f}  not reachable "
                      f"({len(pl.tried)} lines tried) {stages:>29}")
                continue
            path = os.path.join(tmp, "p.json")
            save_plan(pl, path)
            t2 = time.perf_counter()
            rep = verify(path)
            vt = time.perf_counter() - t2
            err = next(c.worst for c in rep.checks if c.name == "goal (full model)")
            solves = pl.solves  # phase attempts, corrections, closing re-aims and joint solves
            rec = pl.refinement
            refined = "-" if rec is None else f"{rec['cycles_before']}->{rec['cycles_after']} {rec['time_s']:.0f}s"
            print(f"{label:<28} {dt:7.1f} {dt / first:6.2f} {dt / gait_s:6.1f} {len(pl.phases):6d} {pl.cycles:6d} {solves:6d} "
                  f"{pl.iterations:8d} {vt:8.1f} {refined:>14} {stages:>29}  {err:.1e} "
                  f"{'verified' if rep.verified else 'NOT VERIFIED'}")


#: The obstacle scenes: (goal, obstacles); see the module docstring.
SCENES = {
    "line": ((1.0, 0.5, math.pi / 4), (Disc(0.5, 0.25, 0.1),)),
    "wall": ((1.5, 0.0, 0.0), (Disc(0.75, 0.0, 0.15), Disc(0.75, 0.3, 0.15), Disc(0.75, -0.6, 0.15))),
    "boxes": ((2.0, 0.0, 0.0), (Polygon.from_box((0.3, 0.25, 1.7, 0.6)), Polygon.from_box((0.3, -0.6, 1.7, -0.25)))),
}


if __name__ == "__main__":
    main()
