"""Benchmark: `snakeplan verify FILE` at N = 60 against its 0.3 s target.

Solves vis-kinodynamic-x and vis-kinematic-x at N = 60 into a temporary folder (or uses the
files given with --files), then, per file, after one warm-up and as the median of --repeat
runs:
  * verify(path) in-process: the total, the re-simulation (the integration of both models)
    and the rest (reading, structure, curve checks, dense evaluations), against the target;
  * the right-hand-side evaluations (solve_ivp's nfev) of each way to integrate: both models
    stacked in one piecewise integration (what verify does), each model alone piecewise,
    and the previous approach (one solve_ivp over the whole motion per model, the piece of
    the curve found in every call), with the ratio of the verify totals.

Usage: python scripts/bench_verify.py [--repeat 5] [--files A.json B.json]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import statistics
import tempfile
import time

import snakeplan.verification.checks as verify_module
from snakeplan.verification import resimulation as verify_sim
from snakeplan.verification.curve import Curve
from snakeplan.cli import main
from snakeplan.files import load_json
from snakeplan.solution import SCHEMA
from snakeplan.systems import from_data as system_from_data
from snakeplan.verification import verify

TARGET = 0.3  # s, at N = 60 (the issue "A solve costs little more than IPOPT")
PROBLEMS = ("vis-kinodynamic-x", "vis-kinematic-x")


def median_time(fn, repeat):
    fn()  # warm-up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def previous(system, curve, t_end, rho0, intervals):
    """The previous approach: each model in one solve_ivp over the whole motion."""
    return (verify_sim.reduced_ivp(system, curve, t_end, rho0, intervals, piecewise=False),
            verify_sim.full_ivp(system, curve, t_end, rho0, intervals, piecewise=False))


def timed_verify(path, repeat, resimulate):
    """(median total s, median re-simulation s, report) of verify(path) with ``resimulate``."""
    spent = []

    def wrapped(*args):
        t0 = time.perf_counter()
        out = resimulate(*args)
        spent.append(time.perf_counter() - t0)
        return out

    saved = verify_module.resimulate
    verify_module.resimulate = wrapped
    try:
        total = median_time(lambda: verify(path), repeat)
        report = verify(path)
    finally:
        verify_module.resimulate = saved
    return total, statistics.median(spent[1:]), report


def bench(path, repeat):
    data = load_json(path, SCHEMA)
    system = system_from_data(data, path)
    col, T, C = data["collocation"], float(data["period"]), int(data["cycles"])
    curve = Curve(col["grid"], col["r"], col["rdot"], T)
    rho0, n = float(data["problem"]["gait"]["rho0"]), C * len(col["grid"])
    args = (system, curve, C * T, rho0, n)
    print(f"{os.path.basename(path)}  (N = {len(col['grid'])}, {C} cycle(s))")

    ways = {"stacked, piecewise (verify)": lambda: verify_sim.resimulate(*args),
            "reduced alone, piecewise": lambda: (verify_sim.reduced_ivp(*args), None),
            "full alone, piecewise": lambda: (None, verify_sim.full_ivp(*args)),
            "previous: whole motion, each model": lambda: previous(*args)}
    for label, fn in ways.items():
        red, full = fn()
        calls = " + ".join(f"{name} {r.nfev}" for name, r in (("reduced", red), ("full", full)) if r is not None)
        if red is not None and full is not None and red.nfev == full.nfev and "stacked" in label:
            calls = f"both {red.nfev} (one call evaluates both models)"
        print(f"  {label:<36} {median_time(fn, repeat) * 1e3:7.1f} ms  nfev {calls}")

    new_total, new_sim, rep = timed_verify(path, repeat, verify_sim.resimulate)
    old_total, old_sim, old_rep = timed_verify(path, repeat, previous)
    for label, total, sim in (("verify", new_total, new_sim), ("verify, previous approach", old_total, old_sim)):
        print(f"  {label:<36} {total * 1e3:7.1f} ms  (re-simulation {sim * 1e3:6.1f} ms, "
              f"rest {(total - sim) * 1e3:5.1f} ms)")
    print(f"  speed-up {old_total / new_total:.1f}x; target {TARGET} s: {'met' if new_total <= TARGET else 'not met'}")
    diff = max(abs(a.worst - b.worst) for a, b in zip(rep.checks, old_rep.checks))
    print(f"  verdict {'verified' if rep.verified else 'FAILED'} (previous: "
          f"{'verified' if old_rep.verified else 'FAILED'}); largest change of a check's worst {diff:.1e}")
    return new_total


def main_(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--files", nargs="*", help="solution files (default: solve the two problems at N = 60)")
    args = ap.parse_args(argv)
    paths = args.files
    if not paths:
        folder = tempfile.mkdtemp(prefix="snakeplan-bench-verify-")
        paths = []
        for name in PROBLEMS:
            path = os.path.join(folder, f"{name}-60.json")
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
                main(["solve", name, "--intervals", "60", "-o", path])  # written even if it fails a check
            paths.append(path)
    totals = [bench(p, args.repeat) for p in paths]
    print(f"worst verify {max(totals):.3f} s: target {TARGET} s {'met' if max(totals) <= TARGET else 'not met'}")


if __name__ == "__main__":
    main_()
