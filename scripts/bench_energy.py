"""Benchmark: the work-optimal gait against today's acceleration-optimal one, for the same displacement.

For each named problem (default vis-kinematic-x, snakeboard-forward, vis-kinodynamic-x), in one
process:

(a) the problem as named: maximize x per cycle under the acceleration effort
    (``effort_kind = "accel"``, the problem's own weight);
(b) the work-optimal gait for the same displacement: the same problem with
    ``Objective(target=(x, y, theta) of (a)'s re-simulated displacement, target_mode="equality",
    effort=1.0, effort_kind="work")`` (smoothing ``work_smoothing`` 0.01 W, the default), warm
    started from (a) (``guess=`` (a)'s Solution: its iterate and multipliers when the NLP layout
    is the same, else its curve; the ``start`` column says which).

Each gait is measured on its re-simulated motion (``Solution.motion``, the reduced model's
torques, exact positive part): work per metre (J/m), positive work per cycle (J, ``work`` over
the motion divided by its cycles), peak |tau| over the joints and samples (N m), peak |power|
(W); the displacement; the NLP build split into transcription (``Transcription`` and its
derivative assembly ``tr.derivatives``, timed by wrapping ``solve``'s ``_transcription``) and
nlpsol creation (``Solution.build_time``); IPOPT's wall (``Solution.solve_time``), iterations
and return status; and the verdict of ``snakeplan.verification.verify`` (full model included),
with the names of the failed checks. Every solve starts from ``clear_caches()`` (a cold NLP
build); the compile cache of the point functions on disk is used as it is (a first build at a
new N compiles them, about 1.5 s, and shows in the transcription column). Then the reduction
of work per metre, (b) against (a), in percent, and whether (b) reached (a)'s displacement.

A (b) that does not converge is printed as it is: its status, and its numbers marked "(NOT
converged)"; its reduction is the one of the iterate IPOPT stopped at.

Usage: python scripts/bench_energy.py [--problems vis-kinematic-x,snakeboard-forward,vis-kinodynamic-x]
       [--intervals N] [--max-iter 500] [--skip-verify]
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import time

import casadi as ca
import numpy as np

from snakeplan.errors import SnakeplanError
from snakeplan.ocp import Objective, clear_caches
from snakeplan.problems.loader import load_problem
from snakeplan.verification import verify

# the module, not the function snakeplan.ocp re-exports under the same name: its
# _transcription is wrapped with a timer
solve_mod = importlib.import_module("snakeplan.ocp.solve")

PROBLEMS = ("vis-kinematic-x", "snakeboard-forward", "vis-kinodynamic-x")
#: Weight of the work term of the work-optimal problem (b).
WORK_EFFORT = 1.0

SPENT = {"transcription": 0.0}


def _instrument():
    """Wrap solve's transcription with a timer (into SPENT) that also assembles the derivatives.

    ``tr.derivatives`` is built lazily, inside nlpsol's creation: assembling it here keeps
    ``Solution.build_time`` to nlpsol alone. Returns a function that restores the original."""
    original = solve_mod._transcription

    def transcription(problem, system):
        t0 = time.perf_counter()
        try:
            tr = original(problem, system)
            tr.derivatives  # noqa: B018  (assembled here, timed as transcription)
            return tr
        finally:
            SPENT["transcription"] += time.perf_counter() - t0

    solve_mod._transcription = transcription

    def restore():
        solve_mod._transcription = original
    return restore


def timed_solve(problem) -> dict:
    """One cold ``solve(problem)`` (caches cleared), timed by step."""
    clear_caches()
    SPENT["transcription"] = 0.0
    t0 = time.perf_counter()
    sol = solve_mod.solve(problem)
    wall = time.perf_counter() - t0
    return {"sol": sol, "wall": wall, "transcription": SPENT["transcription"], "nlpsol": sol.build_time,
            "ipopt": sol.solve_time}


def measure(sol) -> dict:
    """The re-simulated motion's energy numbers (NaN where the curve does not re-simulate)."""
    nan = {"x": math.nan, "y": math.nan, "theta": math.nan, "wpm": math.nan, "work": math.nan,
           "tau": math.nan, "power": math.nan, "error": ""}
    try:
        mo = sol.motion
        d = mo.displacement
        return {"x": float(d.x), "y": float(d.y), "theta": float(d.theta), "wpm": float(mo.work_per_metre),
                "work": float(mo.work) / sol.cycles, "tau": float(np.max(np.abs(mo.tau))),
                "power": float(np.max(np.abs(mo.power))), "error": ""}
    except SnakeplanError as exc:
        return {**nan, "error": f"{type(exc).__name__}: {exc}"}


def verdict(sol, skip: bool) -> tuple[str, str]:
    """('yes' | 'NO (failed checks)' | 'skipped', the failed checks' worst against tolerance)."""
    if skip:
        return "skipped", ""
    try:
        rep = verify(sol)
    except SnakeplanError as exc:
        return f"NO ({type(exc).__name__}: {exc})", ""
    if rep.verified:
        return "yes", ""
    bad = [c for c in rep.checks if not c.passed]
    return ("NO (" + ", ".join(c.name for c in bad) + ")",
            "; ".join(f"{c.name} {c.worst:.2e} > {c.tolerance:.0e}: {c.detail}" for c in bad))


HEADER = (f"  {'gait':<12} {'J/m':>7} {'J/cycle':>8} {'|tau| Nm':>8} {'|P| W':>7} {'x m':>8} {'y m':>8} "
          f"{'theta':>8}  {'transcr s':>9} {'nlpsol s':>8} {'IPOPT s':>7} {'it':>5}  {'start':<17} "
          f"{'status':<44} verified")


def row(label, m, e, ver) -> str:
    sol = m["sol"]
    status = sol.return_status if sol.success else f"{sol.return_status} (NOT converged)"
    line = (f"  {label:<12} {e['wpm']:7.3f} {e['work']:8.3f} {e['tau']:8.3f} {e['power']:7.3f} {e['x']:+8.4f} "
            f"{e['y']:+8.4f} {e['theta']:+8.4f}  {m['transcription']:9.2f} {m['nlpsol']:8.3f} {m['ipopt']:7.2f} "
            f"{sol.iterations:5d}  {sol.start:<17} {status:<44} {ver[0]}")
    if e["error"]:
        line += f"\n  {'':<12} re-simulation failed: {e['error']}"
    if ver[1]:
        line += f"\n  {'':<12} failed checks: {ver[1]}"
    return line


def compare(name, intervals, max_iter, skip_verify) -> dict:
    overrides = {"transcription.intervals": intervals} if intervals else {}
    base = load_problem(name, overrides)
    if max_iter is not None:
        base = base.replace(solver={**base.solver, "max_iter": max_iter})
    print(f"{name} (N = {base.intervals}, cycles {base.cycles}, family {base.family}; (a) maximize x, effort "
          f"{base.objective.effort:g} accel; (b) target = (a)'s displacement, equality, effort {WORK_EFFORT:g} "
          f"work, smoothing {base.objective.work_smoothing:g} W)", flush=True)
    print(HEADER)
    ma = timed_solve(base)
    ea = measure(ma["sol"])
    print(row("(a) accel", ma, ea, verdict(ma["sol"], skip_verify)), flush=True)
    if not math.isfinite(ea["x"]):
        print("  (a) has no re-simulated displacement: no target for (b)")
        return {"name": name, "ok": False}
    work_obj = Objective(target=(ea["x"], ea["y"], ea["theta"]), target_mode="equality", effort=WORK_EFFORT,
                         effort_kind="work", work_smoothing=base.objective.work_smoothing)
    mb = timed_solve(base.replace(objective=work_obj, guess=ma["sol"]))
    eb = measure(mb["sol"])
    print(row("(b) work", mb, eb, verdict(mb["sol"], skip_verify)), flush=True)
    red = 100.0 * (1.0 - eb["wpm"] / ea["wpm"])
    miss = max(abs(eb[k] - ea[k]) for k in ("x", "y", "theta"))
    conv = "" if mb["sol"].success else f" (NOT converged: {mb['sol'].return_status}, iterate where IPOPT stopped)"
    print(f"  work per metre (b) vs (a): {ea['wpm']:.3f} -> {eb['wpm']:.3f} J/m, {red:+.1f} % less{conv}; "
          f"work per cycle {ea['work']:.3f} -> {eb['work']:.3f} J; (b)'s re-simulated displacement misses "
          f"(a)'s by {miss:.1e}; NLP objective (b) {mb['sol'].objective:.4f} (smoothed work, J)", flush=True)
    return {"name": name, "ok": mb["sol"].success, "red": red, "status": mb["sol"].return_status,
            "wall": ma["wall"] + mb["wall"]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", default=",".join(PROBLEMS),
                    help=f"comma-separated named problems (default {','.join(PROBLEMS)})")
    ap.add_argument("--intervals", type=int, help="collocation intervals (default: each problem's own)")
    ap.add_argument("--max-iter", type=int, help="IPOPT max_iter of both solves (default: the problem's, 500)")
    ap.add_argument("--skip-verify", action="store_true", help="do not verify the solutions")
    args = ap.parse_args(argv)
    names = [n.strip() for n in args.problems.split(",") if n.strip()]

    t_start = time.perf_counter()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    print(f"snakeplan work-optimal vs accel-optimal gaits (CasADi {ca.__version__}); {os.cpu_count()} cores, "
          f"load average {load:.2f}; compile cache {os.environ.get('SNAKEPLAN_CACHE') or '~/.cache/snakeplan'}",
          flush=True)
    results = []
    restore = _instrument()
    try:
        for name in names:
            results.append(compare(name, args.intervals, args.max_iter, args.skip_verify))
    finally:
        restore()
    print("summary (work per metre, (b) vs (a)):")
    for r in results:
        if "red" not in r:
            print(f"  {r['name']:<20} no comparison")
            continue
        tag = "converged" if r["ok"] else f"NOT converged ({r['status']})"
        print(f"  {r['name']:<20} {r['red']:+6.1f} % less   (b) {tag}   both solves {r['wall']:.1f} s wall")
    print(f"(benchmark run {time.perf_counter() - t_start:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
