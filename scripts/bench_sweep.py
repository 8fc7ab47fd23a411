"""Benchmark: a 16-point sweep serially and on a local Dask cluster, with and without continuation.

Prints, for one problem swept over 16 values of one key (default: vis-kinematic-x over the
variable inertia snakeboard's L/R, R = 1), in one process:

- the wall time of the sweep run serially (``--workers 0``, in this process) and on a Dask
  LocalCluster of 2 workers (including the cluster's start), and their ratio; the bound on
  the ratio is 16 / the continuation tree's critical path (9 solves for 16 points);
- the IPOPT iterations with continuation (warm starts from the neighbour) and without (every
  point cold, on the same cluster), and how many continuation saves;
- that the serial and the Dask sweeps agree (largest difference of the objective's measure).

Usage: python scripts/bench_sweep.py [--problem vis-kinematic-x] [--vary system.params.L=0.3:1.05:16]
       [--workers 2] [--intervals N]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time


def main(argv=None):
    from snakeplan.sweep import SweepGrid, parse_vary, run_sweep

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", default="vis-kinematic-x")
    ap.add_argument("--vary", default="system.params.L=0.3:1.05:16")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--intervals", type=int, help="collocation intervals (default: the problem's)")
    args = ap.parse_args(argv)
    overrides = {"transcription.intervals": args.intervals} if args.intervals else {}
    axis = parse_vary(args.vary)
    grid = SweepGrid([axis])
    print(f"{args.problem} over {axis.key} ({grid.size} points; critical path {grid.critical_path()} solves, "
          f"so {args.workers} workers can be at most {grid.size / grid.critical_path():.2f}x faster)")
    runs = {}
    with tempfile.TemporaryDirectory(prefix="snakeplan-bench-sweep-") as tmp:
        for label, workers, continuation in (("serial", 0, True), (f"{args.workers} workers", args.workers, True),
                                             (f"{args.workers} workers, cold", args.workers, False)):
            t0 = time.perf_counter()
            res = run_sweep(args.problem, [args.vary], os.path.join(tmp, label.replace(" ", "-").replace(",", "")),
                            workers=workers, overrides=overrides, continuation=continuation,
                            verify=continuation)  # the cold run counts iterations only
            runs[label] = (time.perf_counter() - t0, res)
            n = {s: sum(r["status"] == s for r in res.rows) for s in ("solved", "unverified", "failed")}
            print(f"  {label:<22} {runs[label][0]:7.1f} s   {res.iterations:5d} IPOPT iterations   "
                  f"{n['solved']} solved, {n['unverified']} unverified, {n['failed']} failed")
    (t_s, serial), (t_p, par), (_, cold) = runs.values()
    print(f"serial / {args.workers} workers wall time: {t_s / t_p:.2f}")
    saved = cold.iterations - par.iterations
    print(f"continuation: {par.iterations} iterations against {cold.iterations} cold ({saved} saved, "
          f"{100 * saved / max(cold.iterations, 1):.0f} %)")
    diffs = [abs(a["motion"] - b["motion"]) for a, b in zip(serial.rows, par.rows)
             if a["motion"] is not None and b["motion"] is not None]
    print(f"serial vs Dask: largest difference of the objective's measure {max(diffs, default=float('nan')):.1e}")


if __name__ == "__main__":
    main()
