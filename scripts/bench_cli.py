"""Benchmark: where the wall time of `snakeplan solve PROBLEM` goes, step by step.

For each named gait problem (not the [plan] ones) this runs the command end to end in a fresh
process (the wall time a user waits), then the same steps in this process with a timer on
each: the import of the solve path, loading the problem, the seed search, the transcription
(NLP and derivative assembly), the nlpsol creation, IPOPT, the re-simulation of the result,
writing the file and the independent verification. It prints the share of each step and the
issue's targets as met or not:

* ``vis-kinodynamic-x`` end to end in at most 1.5 s;
* every problem's end-to-end wall at most 2.5x its IPOPT time.

The compile cache is warm (one solve of each problem first, as the targets say).

Usage: python scripts/bench_cli.py [--problems vis-kinodynamic-x,vis-kinematic-x] [--repeats 3]
"""

from __future__ import annotations

import argparse
import importlib
import os
import statistics
import subprocess
import sys
import tempfile
import time

TARGET_WALL_KD = 1.5
TARGET_RATIO = 2.5

#: The fresh processes run as an installed package does: with Python's bytecode cache (an
#: environment that sets PYTHONDONTWRITEBYTECODE recompiles every snakeplan module at each
#: start, ~0.1-0.3 s that no installed copy pays); the first run writes the cache.
CHILD_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def cli_wall(problem: str, folder: str, repeats: int) -> float:
    """Median wall time (s) of `snakeplan solve PROBLEM` in a fresh process."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "snakeplan.cli", "solve", problem, "--quiet", "-o",
                        os.path.join(folder, f"{problem}.json")], check=True, stdout=subprocess.DEVNULL, env=CHILD_ENV)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def import_time() -> float:
    """Wall time (s) of importing what `snakeplan solve` needs, in a fresh process."""
    code = ("import time; t = time.perf_counter(); import snakeplan as sp; sp.solve; sp.load_problem; "
            "import snakeplan.verification; print(time.perf_counter() - t)")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, env=CHILD_ENV)  # writes the cache
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, env=CHILD_ENV).stdout
    return float(out.strip())


def steps(problem_name: str, folder: str) -> dict:
    """Seconds per step of one solve in this process (caches cleared: a cold NLP build)."""
    from snakeplan.ocp import clear_caches
    from snakeplan.problems import load_problem
    from snakeplan.verification import verify

    solve_mod = importlib.import_module("snakeplan.ocp.solve")
    spent = {"seed search": 0.0, "transcription": 0.0}

    def timed(fn, key):
        def wrapper(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                spent[key] += time.perf_counter() - t0
        return wrapper

    originals = solve_mod.best_seed, solve_mod.Transcription
    solve_mod.best_seed = timed(originals[0], "seed search")
    solve_mod.Transcription = timed(originals[1], "transcription")
    try:
        clear_caches()
        t0 = time.perf_counter()
        problem = load_problem(problem_name)
        t1 = time.perf_counter()
        sol = solve_mod.solve(problem)
        t2 = time.perf_counter()
        sol.motion  # the re-simulation solve reports
        t3 = time.perf_counter()
        path = os.path.join(folder, f"{problem_name}-steps.json")
        sol.save(path)
        t4 = time.perf_counter()
        report = verify(path)
        t5 = time.perf_counter()
    finally:
        solve_mod.best_seed, solve_mod.Transcription = originals
    out = {"load": t1 - t0, **spent, "nlpsol creation": sol.build_time, "IPOPT": sol.solve_time}
    out["rest of solve"] = (t2 - t1) - sum(out[k] for k in ("seed search", "transcription", "nlpsol creation", "IPOPT"))
    out.update({"re-simulation": t3 - t2, "write": t4 - t3, "verify": t5 - t4})
    out["_iterations"], out["_verified"] = sol.iterations, report.verified
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", help="comma-separated named problems (default: every gait problem)")
    ap.add_argument("--repeats", type=int, default=3, help="end-to-end runs per problem (median)")
    args = ap.parse_args()
    from snakeplan import problems

    names = args.problems.split(",") if args.problems else [n for n in problems.names() if not problems.is_plan(n)]
    folder = tempfile.mkdtemp(prefix="snakeplan-bench-cli-")
    for n in names:  # warm the compile cache, as the targets assume
        cli_wall(n, folder, 1)
    imp = import_time()
    print(f"import of the solve path (fresh process): {imp:.2f} s")
    print(f"{'problem':<24} {'wall':>6} {'IPOPT':>6} {'ratio':>6}  steps (s, in this process)")
    verdicts = []
    for n in names:
        wall = cli_wall(n, folder, args.repeats)
        st = steps(n, folder)
        ratio = wall / st["IPOPT"] if st["IPOPT"] > 0 else float("inf")
        parts = "  ".join(f"{k} {v:.2f}" for k, v in st.items() if not k.startswith("_"))
        print(f"{n:<24} {wall:6.2f} {st['IPOPT']:6.2f} {ratio:6.1f}  {parts}  ({st['_iterations']} it, "
              f"{'verified' if st['_verified'] else 'NOT verified'})")
        verdicts.append((f"{n}: wall <= {TARGET_RATIO}x IPOPT", ratio <= TARGET_RATIO, f"{ratio:.1f}x"))
        if n == "vis-kinodynamic-x":
            verdicts.append((f"{n}: wall <= {TARGET_WALL_KD} s", wall <= TARGET_WALL_KD, f"{wall:.2f} s"))
    print("targets:")
    for label, ok, value in verdicts:
        print(f"  {'met    ' if ok else 'NOT met'}  {label} ({value})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
