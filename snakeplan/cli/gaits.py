"""The commands about gaits: systems, gaits, evaluate, list, show, solve, sweep, verify."""

from __future__ import annotations

import json
import math
import os
import sys
from contextlib import nullcontext

from ..bounds import MAX_CYCLES, check_count
from ..errors import InputError, SnakeplanError, exit_code
from ..files import check_output
from ..results import PREDICTION_TOL, certify
from .common import (
    _load,
    _one_line,
    _params,
    _problem_overrides,
    _problem_source,
    _ProgressLine,
)


def _cmd_systems(args) -> int:
    """Print the built-in systems with their kind, base and parameters (``--json``: as JSON)."""
    from .. import systems

    if args.json:
        data = []
        for name in systems.names():
            entry = systems.spec(name)
            sysm = systems.get(name)
            data.append({
                "name": name, "description": entry.description, "kind": sysm.kind,
                "base": list(sysm.base_names),
                "params": {p.name: {"default": p.default, "unit": p.unit, "meaning": p.meaning} for p in entry.params},
            })
        print(json.dumps(data, indent=2))
        return 0
    for name in systems.names():
        entry = systems.spec(name)
        sysm = systems.get(name)
        print(f"{name}  [{sysm.kind}; base ({', '.join(sysm.base_names)})]")
        print(f"    {entry.description}")
        for p in entry.params:
            print(f"    {p.name} = {p.default:g} {p.unit}  -- {p.meaning}")
    return 0

def _cmd_gaits(args) -> int:
    """Print the built-in gaits with their periods and expressions."""
    from .. import gaits

    for name in gaits.names():
        g = gaits.get(name)
        print(f"{name}  T = {g.period:.6g} s")
        for base, expr in zip(("alpha1", "alpha2"), g.expressions):
            print(f"    {base}(t) = {expr}")
    return 0

def _cmd_evaluate(args) -> int:
    """Drive a system's base along a gait and print the motion (``--json``: one JSON object)."""
    from .. import gaits, systems
    from ..simulate import evaluate

    check_count(args.cycles, MAX_CYCLES, "--cycles", low=1)
    if not math.isfinite(args.rho0):
        raise InputError(f"--rho0 must be a finite number, got {args.rho0}")
    if args.period is not None:
        from ..schema.problem import check_period

        check_period(args.period, "--period")
    system = systems.get(args.system, _params(args.param))
    if args.expr:
        if args.gait:
            raise InputError("give either a gait name or --expr, not both")
        gait = gaits.ExpressionGait(args.expr, args.period if args.period is not None else 2 * 3.141592653589793,
                                    name="expression")
    elif args.gait:
        gait = gaits.get(args.gait)
    else:
        raise InputError(f"name a gait ({', '.join(gaits.names())}) or give --expr")
    motion = evaluate(system, gait, cycles=args.cycles, rho0=args.rho0, full_model=args.full_model)
    summary = motion.summary()
    summary["params"] = system.params
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    params = ", ".join(f"{k}={v:g}" for k, v in system.params.items())
    d = motion.displacement
    print(f"{gait.name} on {system.name} ({params}): {motion.model} model, "
          f"{motion.cycles} cycle(s) of T = {gait.period:.6g} s")
    print(f"  displacement   x = {d.x:+.6f} m   y = {d.y:+.6f} m   theta = {d.theta:+.6f} rad")
    print("  I_GEO (body)   " + "  ".join(f"{v:+.6f}" for v in motion.I_geo))
    print("  I_DYN (body)   " + "  ".join(f"{v:+.6f}" for v in motion.I_dyn))
    print(f"  max |rho|      {motion.rho_max_abs:.6g}")
    print(f"  family         {motion.family}")
    if motion.model == "full":
        print(f"  constraint residual (max |omega qdot|)  {motion.constraint_residual:.2e}")
    return 0

def _cmd_list(args) -> int:
    """Print the named planning problems with their descriptions."""
    from .. import problems

    rows = problems.describe()
    width = max(len(n) for n, _ in rows)
    for name, desc in rows:
        print(f"{name:<{width}}  {desc}")
    return 0

def _cmd_show(args) -> int:
    """Print a problem as TOML, with its defaults filled in."""
    from ..problems import problem_to_toml

    print(problem_to_toml(_load(args)), end="")
    return 0

def _cmd_solve(args) -> int:
    """Solve a problem and write its solution, verified by a worker started beside the solve (unless --no-verify)."""
    from ..verification.worker import Verifier

    with Verifier() if not args.no_verify else nullcontext() as verifier:  # its import runs beside the solve
        return _solve_command(args, verifier)

def _solve_command(args, verifier) -> int:
    """Solve the problem, write and certify its solution, and print the summary (for :func:`_cmd_solve`)."""
    from ..ocp import solve

    problem = _load(args)
    source = _problem_source(args.problem)
    out = args.output or f"{problem.name}.json"
    check_output(out, suffix="json", inputs=[source], force=args.force)  # before any work
    if args.plot:
        from .. import plot

        plot.check_picture_path(args.plot)
        check_output(args.plot, inputs=[source], others=[out], force=args.force)
    progress = None if args.quiet else _ProgressLine(sys.stderr)
    try:
        sol = solve(problem, callback=progress)
    finally:
        if progress is not None:
            progress.close()
    done = certify(sol, out, force=args.force, inputs=[source], verify_it=not args.no_verify, verifier=verifier)
    m, out, report, err = sol.motion, done.path, done.report, done.prediction_error
    d = m.displacement
    print(f"{problem.name}: {sol.return_status} after {sol.iterations} iterations, {sol.solve_time:.2f} s"
          f" ({sol.starts_tried} start(s); best from {sol.start})")
    print(f"  displacement   x = {d.x:+.6f} m   y = {d.y:+.6f} m   theta = {d.theta:+.6f} rad  (per {sol.cycles} cycle(s))")
    print(f"  family         {m.family} (requested {problem.family}); max |rho| = {m.rho_max_abs:.3g}")
    verdict = "agrees" if err <= PREDICTION_TOL else "DISAGREES"
    print(f"  re-simulation  {verdict} with the NLP: max |displacement error| = {err:.2e} (tolerance {PREDICTION_TOL:g})")
    if report is not None:
        bad = [c.name for c in report.checks if not c.passed]
        print(f"  verification   {'verified' if report.verified else 'FAILED: ' + ', '.join(bad)}"
              f" ({len(report.checks)} checks, independent re-simulation incl. the full model)")
    print(f"  wrote {out}")
    if args.plot:
        plot.save_figure(plot.gait(sol.system, m, label=problem.name), args.plot, force=args.force, inputs=[source])
        print(f"  wrote {args.plot}")
    done.raise_for_outcome(problem.name)
    return 0

def _sweep_line(ev) -> str:
    """Return the progress line of one event of a sweep."""
    row = ev.row
    values = ", ".join(f"{k.split('.')[-1]}={row[k]}" for k in row if "." in k)
    if row["status"] == "failed":
        what = f"FAILED ({row['return_status']})"
    else:
        motion = f", {row['motion']:+.5g}" if row.get("motion") is not None else ""
        what = f"{row['status']} {row.get('family')}{motion} ({row.get('iterations')} it, {row.get('start')})"
    if ev.resumed:
        what = f"{what}; finished before, skipped"
    eta = f", ~{ev.remaining:.0f} s left" if ev.remaining is not None and ev.done < ev.total else ""
    tag = "retry" if ev.retry else f"{ev.done:>{len(str(ev.total))}}/{ev.total}"
    return f"[{tag}] {row['point']} {values}: {what} | {ev.failures} failed | {ev.elapsed:.0f} s{eta}"

def _cmd_sweep(args) -> int:
    """Solve a problem over a grid of values, print the summary and draw the sweep."""
    from ..sweep import run_sweep

    if not args.vary:
        raise InputError("give at least one --vary KEY=START:STOP:COUNT or KEY=v1,v2,...")
    if args.workers is not None and args.workers < 0:
        raise InputError(f"--workers must be >= 0 (0: serial, without Dask), got {args.workers}")
    out = args.output or f"{os.path.splitext(os.path.basename(args.problem))[0]}-sweep"
    if args.plot:
        from .. import plot

        plot.check_picture_path(args.plot)
        check_output(args.plot, inputs=[_problem_source(args.problem)])  # before any work, as solve and plan

    def progress(ev):
        if not args.quiet:
            print(_sweep_line(ev), file=sys.stderr, flush=True)

    res = run_sweep(args.problem, args.vary, out, workers=args.workers, scheduler=args.scheduler,
                    overrides=_problem_overrides(args), continuation=not args.no_continuation, verify=not args.no_verify,
                    jit=args.jit, retry=not args.no_retry, progress=progress)
    count = {s: sum(r["status"] == s for r in res.rows) for s in ("solved", "unverified", "failed")}
    where = f"{res.workers} Dask worker(s)" if res.workers else "this process (serial)"
    print(f"sweep of {res.grid.size} points over {', '.join(res.grid.keys)} on {where}: {count['solved']} solved, "
          f"{count['unverified']} unverified, {count['failed']} failed; {len(res.skipped)} finished before; "
          f"{res.iterations} IPOPT iterations; {res.wall_time:.1f} s")
    print(f"  wrote {res.table} and {len(res.rows)} point files under {res.directory / 'points'}")
    from .. import plot
    from ..sweep import load_sweep

    picture = args.plot or str(res.directory / "sweep.png")
    try:
        plot.save_figure(plot.sweep(*load_sweep(res.directory), pareto=args.pareto), picture)
        print(f"  wrote {picture}")
    except (InputError, SnakeplanError) as exc:  # the sweep's results and exit code stand
        print(f"snakeplan: warning: no picture of the sweep ({exc})", file=sys.stderr)
    if count["failed"]:
        bad = ", ".join(r["point"] for r in res.rows if r["status"] == "failed")
        print(f"snakeplan: error: {count['failed']} point(s) not solved ({bad}); recorded as failed in {res.table}",
              file=sys.stderr)
        return 3
    return 1 if count["unverified"] else 0

def _cmd_verify(args) -> int:
    """Verify solution files by independent re-simulation and print each file's verdict."""
    from ..problems import load_problem
    from ..verification import VerifyTolerances, verify

    tol = VerifyTolerances.with_overrides(_params(args.tol))
    overrides = _problem_overrides(args)
    if overrides and not args.against:
        raise InputError("--set and --intervals change the problem of --against; give --against PROBLEM")
    against = load_problem(args.against, overrides) if args.against else None
    worst_code = 0
    for path in args.files:  # every file gets its own verdict, an unreadable one too
        try:
            report = verify(path, against=against, tol=tol)
        except SnakeplanError as exc:
            print(f"{path}: not verified")
            print(f"snakeplan: error: {_one_line(exc)}", file=sys.stderr)
            worst_code = max(worst_code, exit_code(exc))
            continue
        state = "verified" if report.verified else "FAILED"
        print(f"{path}: {state}{'' if report.converged else ' (the solver had not converged)'}")
        for line in report.lines():
            print(line)
        code = 0 if report.verified else 1
        if not report.converged:
            code = max(code, 3)
        worst_code = max(worst_code, code)
    return worst_code
