"""The ``snakeplan`` command line: argument parsing and dispatch only.

Exit codes: 0 success; 1 a computation failed (e.g. a gait reaches a singular
configuration, or a solution disagrees with its re-simulation); 2 a usage or input error;
3 a failed optimum: the solver did not converge, or its optimum is motionless or of another
family (said in words; the file is still written, never over a good one); 130 / 143
interrupted by SIGINT / SIGTERM (existing files are left as they were). Errors are one line
on stderr, mapped to their exit code in :func:`main` alone, without a traceback unless
``--debug`` is given.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from contextlib import nullcontext

from ._version import __version__
from .bounds import MAX_CYCLES, MAX_FRAMES, MAX_GRID, MAX_PLAN_CYCLES, check_count
from .errors import InputError, OptimumError, SnakeplanError, did_you_mean, exit_code
from .files import check_output
from .results import PREDICTION_TOL, failed_target, optimum_failure, write_certified


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (usage stays available through --help)."""

    def error(self, message):
        raise InputError(f"{message} (usage: {self.prog} --help)")


def _params(items) -> dict[str, str]:
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            from .errors import shown

            raise InputError(f"--param expects KEY=VALUE, got {shown(item)}")
        out[key.strip()] = value.strip()
    return out


def _cmd_systems(args) -> int:
    from . import systems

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
    from . import gaits

    for name in gaits.names():
        g = gaits.get(name)
        print(f"{name}  T = {g.period:.6g} s")
        for base, expr in zip(("alpha1", "alpha2"), g.expressions):
            print(f"    {base}(t) = {expr}")
    return 0


def _cmd_evaluate(args) -> int:
    from . import gaits, systems
    from .simulate import evaluate

    check_count(args.cycles, MAX_CYCLES, "--cycles", low=1)
    if not math.isfinite(args.rho0):
        raise InputError(f"--rho0 must be a finite number, got {args.rho0}")
    if args.period is not None:
        from .schema.problem import check_period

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
    from . import problems

    rows = problems.describe()
    width = max(len(n) for n, _ in rows)
    for name, desc in rows:
        print(f"{name:<{width}}  {desc}")
    return 0


def _overrides(items) -> dict:
    from .problems import parse_value

    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            from .errors import shown

            raise InputError(f"--set expects KEY=VALUE (a dotted key of the problem file), got {shown(item)}")
        out[key.strip()] = parse_value(value.strip())
    return out


def _problem_overrides(args) -> dict:
    """The changes to the problem file that --set, --intervals and --starts ask for."""
    overrides = _overrides(getattr(args, "set", None))
    if getattr(args, "intervals", None) is not None:
        overrides["transcription.intervals"] = args.intervals
    if getattr(args, "starts", None) is not None:
        overrides["solver.starts"] = args.starts
    return overrides


def _add_problem_arguments(p) -> None:
    """PROBLEM, --set and --intervals: how show, solve and sweep name and change a problem."""
    p.add_argument("problem", help="a named problem (see `snakeplan list`) or a path to a .toml file")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a key of the problem file, e.g. transcription.intervals=40 (repeatable)")
    p.add_argument("--intervals", type=int, help="collocation intervals N (same as --set transcription.intervals=N)")


def _load(args):
    from .problems import load_problem

    return load_problem(args.problem, _problem_overrides(args))


def _cmd_show(args) -> int:
    from .problems import problem_to_toml

    print(problem_to_toml(_load(args)), end="")
    return 0


class _ProgressLine:
    """IPOPT progress: one updating line on a terminal, a plain line every 10 iterations otherwise."""

    def __init__(self, stream):
        self.stream = stream
        self.tty = stream.isatty()
        self.shown = False

    def __call__(self, iteration, objective):
        if self.tty:
            self.stream.write(f"\r  IPOPT iteration {iteration:4d}   objective {objective:+.6e}")
            self.stream.flush()
            self.shown = True
        elif iteration % 10 == 0:
            self.stream.write(f"  IPOPT iteration {iteration:4d}   objective {objective:+.6e}\n")

    def close(self):
        if self.tty and self.shown:
            self.stream.write("\n")


def _problem_source(name) -> str:
    """The file a PROBLEM argument reads (as the loader resolves it), for the output checks."""
    from .problems import problem_path

    return str(problem_path(name))


def _cmd_solve(args) -> int:
    from .verify_worker import Verifier

    with Verifier() if not args.no_verify else nullcontext() as verifier:  # its import runs beside the solve
        return _solve_command(args, verifier)


def _solve_command(args, verifier) -> int:
    from .ocp import solve

    problem = _load(args)
    source = _problem_source(args.problem)
    out = args.output or f"{problem.name}.json"
    check_output(out, suffix="json", inputs=[source], force=args.force)  # before any work
    if args.plot:
        from . import plot

        plot.check_picture_path(args.plot)
        check_output(args.plot, inputs=[source], others=[out], force=args.force)
    progress = None if args.quiet else _ProgressLine(sys.stderr)
    try:
        sol = solve(problem, callback=progress)
    finally:
        if progress is not None:
            progress.close()
    pred = sol.predicted["displacement"]
    try:
        m = sol.motion
    except SnakeplanError as exc:  # the curve cannot be re-simulated: write it, marked failed
        sol = dataclasses.replace(sol, success=False, detail=f"the solution could not be re-simulated: {_one_line(exc)}")
        target = failed_target(out)
        sol.save(target)
        raise SnakeplanError(f"{problem.name}: the solution could not be re-simulated ({_one_line(exc)}); "
                             f"wrote {target}") from None
    if not sol.success:
        worst = ", ".join(f"{k} ({v:.1e})" for k, v in sol.most_violated()) or "none"
        failure = f"the solver did not converge ({sol.return_status}); most violated: {worst}"
    else:
        failure = optimum_failure(problem, sol, m)
    if failure is not None:
        out = failed_target(out)
    err = max(abs(pred[k] - v) for k, v in m.displacement.as_dict().items())
    report = write_certified(out, sol.to_dict(), force=args.force, inputs=[source], verify_it=not args.no_verify,
                             verifier=verifier)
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
    if failure is not None:
        raise OptimumError(f"{problem.name}: {failure}; {out} is {'marked failed' if not sol.success else 'written'}")
    if report is not None and not report.verified:
        bad = ", ".join(c.name for c in report.checks if not c.passed)
        raise SnakeplanError(f"{problem.name}: {out} failed its independent verification ({bad})")
    if err > PREDICTION_TOL:
        raise SnakeplanError(f"{problem.name}: the NLP's displacement disagrees with the re-simulation by {err:.1e} "
                             f"(tolerance {PREDICTION_TOL:g}); try more intervals (--intervals)")
    return 0


def _triple(text, what) -> tuple:
    from .errors import shown
    from .expressions import constant

    parts = str(text).replace(" ", "").split(",")
    if len(parts) != 3 or not all(parts):
        raise InputError(f"{what} expects three numbers X,Y,THETA (pi allowed), got {shown(str(text))}")
    try:
        return tuple(constant(p) for p in parts)
    except InputError as exc:
        raise InputError(f"{what} expects X,Y,THETA: {exc}") from None


def _sweep_line(ev) -> str:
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
    from .sweep import run_sweep

    if not args.vary:
        raise InputError("give at least one --vary KEY=START:STOP:COUNT or KEY=v1,v2,...")
    if args.workers is not None and args.workers < 0:
        raise InputError(f"--workers must be >= 0 (0: serial, without Dask), got {args.workers}")
    out = args.output or f"{os.path.splitext(os.path.basename(args.problem))[0]}-sweep"
    if args.plot:
        from . import plot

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
    from . import plot
    from .sweep import load_sweep

    picture = args.plot or str(res.directory / "sweep.png")
    try:
        plot.save_figure(plot.sweep(*load_sweep(res.directory)), picture)
        print(f"  wrote {picture}")
    except (InputError, SnakeplanError) as exc:  # the sweep's results and exit code stand
        print(f"snakeplan: warning: no picture of the sweep ({exc})", file=sys.stderr)
    if count["failed"]:
        bad = ", ".join(r["point"] for r in res.rows if r["status"] == "failed")
        print(f"snakeplan: error: {count['failed']} point(s) not solved ({bad}); recorded as failed in {res.table}",
              file=sys.stderr)
        return 3
    return 1 if count["unverified"] else 0


def _cmd_plan(args) -> int:
    from .verify_worker import Verifier

    with Verifier() if not args.no_verify else nullcontext() as verifier:  # its import runs beside the plan
        return _plan_command(args, verifier)


def _base_problem(args):
    """The problem ``--base`` names (with ``--set``), on ``--system`` / ``--param`` if given:
    the period, limits and transcription of a plan's phases or a gait library."""
    from .problems import load_problem

    base = load_problem(args.base, _overrides(args.set))
    if args.system or args.param:
        base = base.replace(system=args.system or base.system, params=_params(args.param) or {}, robot=None)
    return base


def _cmd_library(args) -> int:
    """Print the gait library (capabilities per family along x, y, theta) of a system."""
    from .planning import PLAN_FAMILIES, PlanProblem, gait_library, steady_reference
    from .planning.strategy import _junction

    base = _base_problem(args)
    if args.plot:
        from . import plot

        plot.check_picture_path(args.plot)
        check_output(args.plot, force=args.force)  # before any solve
    system = base.build_system()
    fams = PLAN_FAMILIES if args.families is None else tuple(f.strip() for f in args.families.split(","))
    pp = PlanProblem(base=base, families=fams, name=f"{system.name}-library")
    junction = _junction(pp, system)
    rows, libs = [], {}
    for fam in pp.families:
        if fam != "kinematic" and system.reduced.n_p != 1:
            continue  # momentum families need a mixed system with one momentum
        t0 = time.perf_counter()
        lib = libs[fam] = gait_library(pp, system, junction, fam)
        row = {"family": fam, "x": lib["x"][0], "y": lib["y"][0], "theta": lib["theta"][0],
               "seeds": len(lib["seeds"]), "source": lib["source"]}
        if args.steady and fam != "kinematic":
            row["steady_references"] = {d: steady_reference(pp, system, junction, fam, d) is not None
                                        for d in ("x", "y", "theta")}
        rows.append({**row, "time_s": time.perf_counter() - t0})
    if args.json:
        print(json.dumps({"system": system.name, "params": dict(system.params), "junction": junction.tolist(),
                          "intervals": base.intervals, "period": base.period, "families": rows}, indent=1))
        return 0
    print(f"{system.name} ({', '.join(f'{k}={v:g}' for k, v in system.params.items())}): the most one cycle "
          f"moves along each body direction, from rest at the junction ({', '.join(f'{v:g}' for v in junction)}), "
          f"N = {base.intervals}")
    print(f"  {'family':<12} {'x (m)':>8} {'y (m)':>8} {'theta (rad)':>11}  source")
    for r in rows:
        print(f"  {r['family']:<12} {r['x']:8.4f} {r['y']:8.4f} {r['theta']:11.4f}  {r['source']} ({r['time_s']:.1f} s)")
        if "steady_references" in r:
            have = [d for d, ok in r["steady_references"].items() if ok]
            print(f"  {'':<12} steady reference phases along {', '.join(have) or 'no direction'}"
                  + (f" (none converged along {', '.join(d for d in r['steady_references'] if d not in have)})"
                     if len(have) < 3 else ""))
    if args.plot:
        plot.save_figure(plot.library(system, libs, junction, base.limits.bounds("alpha", system.m)), args.plot,
                         force=args.force)
        print(f"  wrote {args.plot}")
    return 0


def _plan_command(args, verifier) -> int:
    from .files import write_json
    from .obstacles import from_text
    from .planning import PlanProblem, load_plan_problem, plan, plan_to_dict

    if args.problem:
        pp = load_plan_problem(args.problem, _overrides(args.set))
    else:
        if not args.goal:
            raise InputError("give a planning problem (see `snakeplan list`, marked [plan]) or --goal X,Y,THETA")
        base = _base_problem(args)
        base.build_system()  # unknown systems and bad parameters fail here, before any solve
        pp = PlanProblem(base=base, goal=(0.0, 0.0, 0.0), name="plan")
    changes = {}
    if args.goal:
        changes["goal"] = _triple(args.goal, "--goal")
    if args.start:
        changes["start"] = _triple(args.start, "--start")
    if args.families is not None:
        changes["families"] = tuple(f.strip() for f in args.families.split(","))
    if args.max_cycles is not None:
        changes["max_cycles"] = check_count(args.max_cycles, MAX_PLAN_CYCLES, "--max-cycles", low=1)
    if args.obstacle:
        changes["obstacles"] = tuple(from_text(o) for o in args.obstacle)
    if args.strategy:
        changes["strategy"] = args.strategy
    if args.keep_out:
        changes["keep_out"] = args.keep_out
    if args.no_refine:
        changes["refine"] = False
    if args.tolerance is not None:
        changes["tolerance"] = args.tolerance
    pp = pp.replace(**changes)
    out = args.output or f"{pp.name}.json"
    inputs = [_problem_source(args.problem or args.base)]
    check_output(out, suffix="json", inputs=inputs, force=args.force)  # before any work
    if args.plot:
        from . import plot

        plot.check_picture_path(args.plot)
        check_output(args.plot, inputs=inputs, others=[out], force=args.force)
    say = None if args.quiet else (lambda line: print(f"  {line}", file=sys.stderr))
    pl = plan(pp, progress=say)
    data = plan_to_dict(pl)
    if not pl.success:
        out = failed_target(out)
        write_json(out, data, force=args.force, inputs=inputs)
        raise OptimumError(f"{pl.message}; wrote {out} (marked failed)")
    t_verify = time.perf_counter()
    report = write_certified(out, data, force=args.force, inputs=inputs, verify_it=not args.no_verify,
                             verifier=verifier)
    t_verify = time.perf_counter() - t_verify
    d = data.get("displacement", {"x": 0.0, "y": 0.0, "theta": 0.0})  # the empty plan stores no motion
    how = pl.strategy
    rec = pl.refinement
    if rec is not None:
        how += (f", refined jointly: {rec['cycles_before']} -> {rec['cycles_after']} cycles, effort "
                f"{rec['effort_before']:.3g} -> {rec['effort_after']:.3g}" if rec["accepted"]
                else f", joint refinement {rec['stopped']}" if rec["solves"] == 0 and "stopped" in rec
                else ", joint refinement found nothing better")
    print(f"{pp.name}: {pl.message} ({how}), {pl.iterations} IPOPT iterations, {pl.solve_time:.1f} s")
    for k, ph in enumerate(data["plan"]["phases"]):
        leg = ", ".join(f"{v:+.4f}" for v in ph["leg"])
        print(f"  phase {k + 1}: {ph['cycles']} cycle(s) of a {ph['family']} gait, t = {ph['t_start']:.2f}-"
              f"{ph['t_end']:.2f} s, moves ({leg})")
    print(f"  displacement   x = {d['x']:+.6f} m   y = {d['y']:+.6f} m   theta = {d['theta']:+.6f} rad (from the start)")
    if report is not None:
        goal = [c for c in report.checks if c.name.startswith("goal")]
        bad = [c.name for c in report.checks if not c.passed]
        print(f"  verification   {'verified' if report.verified else 'FAILED: ' + ', '.join(bad)}; goal error "
              + ", ".join(f"{c.name[6:-1]} {c.worst:.1e}" for c in goal) + f" (tolerance {pp.tolerance:g})")
    stages = {**pl.stages, "write and verify": t_verify}
    print("  time           " + ", ".join(f"{k} {v:.1f} s" for k, v in stages.items()))
    print(f"  wrote {out}")
    if args.plot and not pl.phases:
        print(f"  no picture: the plan is empty ({args.plot} not written)")
    elif args.plot:
        from . import plot

        plot.save_figure(plot.plan(pl.system, data), args.plot, force=args.force, inputs=inputs)
        print(f"  wrote {args.plot}")
    return 0 if report is None or report.verified else 1


def _plan_file(path):
    """(data, system) of a plan file (a successful one: it has a curve), else None."""
    from .files import load_json
    from .solution import SCHEMA
    from .systems import from_data as system_from_data

    data = load_json(path, SCHEMA)
    if data.get("requested_family") != "plan":
        return None
    if not data["status"]["success"]:
        raise InputError(f"{path}: the plan did not reach its goal ({data['plan'].get('message', '')}); nothing to draw")
    if not data["plan"].get("phases"):
        raise InputError(f"{path}: the plan is empty (its start is its goal); nothing to draw")
    return data, system_from_data(data, path)


def _plot_targets(args) -> list:
    """(label, system, motion) for each TARGET: a solution or plan file (its own system,
    re-simulated) or a built-in gait name on --system with --param."""
    import numpy as np

    from . import gaits, systems
    from .gaits import HermiteGait
    from .simulate import evaluate
    from .solution import Solution

    out, system = [], None
    for target in args.targets:
        found = _plan_file(target) if target.lower().endswith(".json") else None
        if found is not None:
            data, psys = found
            gait = HermiteGait(np.append(data["collocation"]["grid"], data["period"]), data["collocation"]["r"],
                               data["collocation"]["rdot"], name=data["problem"].get("name", "plan"))
            n = sum(ph["cycles"] for ph in data["plan"]["phases"])
            m = evaluate(psys, gait, cycles=1, full_model=args.full_model, start=tuple(data["plan"]["start"]),
                         samples_per_cycle=400 * n)
            out.append((gait.name, psys, m))
        elif target.lower().endswith(".json"):
            sol = Solution.load(target)
            cycles = args.cycles or sol.cycles
            m = evaluate(sol.system, sol.to_gait(), cycles=cycles, rho0=sol.problem.rho0, full_model=args.full_model)
            out.append((sol.problem.name, sol.system, m))
        else:
            gait = gaits.get(target)
            if system is None:
                system = systems.get(args.system, _params(args.param))
            out.append((gait.name, system, evaluate(system, gait, cycles=args.cycles or 1, full_model=args.full_model)))
    return out


def _cmd_plot(args) -> int:
    from . import gaits, plot, systems

    if args.kind not in plot.KINDS:
        raise InputError(f"unknown plot kind {args.kind!r}{did_you_mean(args.kind, plot.KINDS)}; valid kinds: "
                         f"{', '.join(plot.KINDS)}")
    n = len(args.targets)
    if args.kind in ("motion", "gait") and not n:
        raise InputError(f"`plot {args.kind}` needs a TARGET: a gait name ({', '.join(gaits.names())}) "
                         "or a solution file")
    if args.animate and (args.kind != "motion" or n != 1):
        raise InputError("--animate draws one motion: use it with `plot motion` and a single TARGET")
    if args.kind == "gait" and n != 1:
        raise InputError(f"`plot gait` draws one gait; got {n} targets")
    if args.kind == "plan" and (n != 1 or not args.targets[0].lower().endswith(".json")):
        raise InputError("`plot plan` draws one plan file (written by `snakeplan plan`)")
    if args.kind == "sweep" and n != 1:
        raise InputError("`plot sweep` draws one sweep folder (written by `snakeplan sweep`)")
    stem = args.kind + (f"-{os.path.splitext(os.path.basename(os.path.normpath(args.targets[0])))[0]}" if n else "")
    out = args.output or f"{stem}.png"
    plot.check_picture_path(out)  # before any work: a bad name should cost nothing
    inputs = [t for t in args.targets if os.path.exists(t)]
    check_output(out, inputs=inputs, force=args.force)
    if args.animate:
        plot.check_picture_path(args.animate, animation=True)
        check_output(args.animate, inputs=inputs, others=[out], force=args.force)
        check_count(args.frames, MAX_FRAMES, "--frames", low=1)
    if args.grid is not None:
        check_count(args.grid, MAX_GRID, "--grid", low=2)
    if args.cycles is not None:
        check_count(args.cycles, MAX_CYCLES, "--cycles", low=1)
    if args.kind == "sweep":
        from .sweep import load_sweep

        plot.save_figure(plot.sweep(*load_sweep(args.targets[0])), out, force=args.force, inputs=inputs)
        print(f"wrote {out}")
        return 0
    if args.kind == "plan":
        found = _plan_file(args.targets[0])
        if found is None:
            raise InputError(f"{args.targets[0]}: not a plan file (no [plan] table); try `plot motion`")
        plot.save_figure(plot.plan(found[1], found[0]), out, force=args.force, inputs=inputs)
        print(f"wrote {out}")
        return 0
    targets = _plot_targets(args)
    if args.kind in ("height", "gamma", "delta-rho"):
        system = targets[0][1] if targets else systems.get(args.system, _params(args.param))
        curves = [(label, m.r[: (m.t.size - 1) // m.cycles + 1]) for label, _, m in targets]
        draw = {"height": plot.height, "gamma": plot.gamma, "delta-rho": plot.delta_rho}[args.kind]
        fig = draw(system, curves=curves, **({"grid": args.grid} if args.grid else {}))
    elif args.kind == "motion":
        fig = plot.motion([s for _, s, _ in targets], [m for _, _, m in targets], labels=[t[0] for t in targets])
    else:
        label, system, m = targets[0]
        fig = plot.gait(system, m, direction=args.direction, label=label, **({"grid": args.grid} if args.grid else {}))
    plot.save_figure(fig, out, force=args.force, inputs=inputs)
    print(f"wrote {out}")
    if args.animate:
        _, system, m = targets[0]
        plot.animate(system, m, args.animate, frames=args.frames, force=args.force, inputs=inputs + [out])
        print(f"wrote {args.animate} ({args.frames} frames)")
    return 0


def _cmd_verify(args) -> int:
    from .problems import load_problem
    from .verify import VerifyTolerances, verify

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


_FORCE_HELP = ("replace a symbolic link or a file of another kind at an output path, or write into a device "
               "in place (the input file and directories are never replaced)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="snakeplan", description="Gait planning for mixed non-holonomic locomoting robots.")
    parser.add_argument("--version", action="version", version=f"snakeplan {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    p = sub.add_parser("systems", help="list the built-in systems with their kind and parameters")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_systems)

    p = sub.add_parser("gaits", help="list the built-in gaits (the paper's Table 1)")
    p.set_defaults(func=_cmd_gaits)

    p = sub.add_parser("list", help="list the named planning problems")
    p.set_defaults(func=_cmd_list)

    for cmd, helptext, func in (("show", "print a problem with its defaults filled in", _cmd_show),
                                ("solve", "solve a named problem (or a problem file) and write the solution", _cmd_solve)):
        p = sub.add_parser(cmd, help=helptext)
        _add_problem_arguments(p)
        p.add_argument("--starts", type=int, help="extra random starts (same as --set solver.starts=K)")
        if cmd == "solve":
            p.add_argument("-o", "--output", help="solution file (default: NAME.json in this folder)")
            p.add_argument("--force", action="store_true", help=_FORCE_HELP)
            p.add_argument("--quiet", action="store_true", help="no IPOPT progress")
            p.add_argument("--no-verify", action="store_true", help="skip the independent verification")
            p.add_argument("--plot", metavar="FILE.png", help="also draw the solved gait (see `snakeplan plot gait`)")
        p.set_defaults(func=func)

    p = sub.add_parser("verify", help="check solution files by independent re-simulation (exit 0 verified, "
                                      "1 failed, 2 input error, 3 solver not converged)")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("--against", metavar="PROBLEM", help="also check the file is not stale for this problem")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="with --against: the overrides the file was solved with (as given to solve)")
    p.add_argument("--intervals", type=int, help="with --against: the --intervals the file was solved with")
    p.add_argument("--tol", action="append", metavar="NAME=VALUE", help="override a named tolerance (repeatable)")
    p.set_defaults(func=_cmd_verify)

    p = sub.add_parser("plan", help="plan a motion from a start pose to a goal pose with a sequence of gaits "
                                    "(exit 0 verified, 1 failed verification, 2 input error, 3 not reachable)")
    p.add_argument("problem", nargs="?", help="a planning problem (named, marked [plan] in `snakeplan list`, "
                                              "or a .toml file with a [goal] table)")
    p.add_argument("--goal", metavar="X,Y,THETA", help="goal pose (m, m, rad; pi allowed, e.g. 1,0.5,pi/4)")
    p.add_argument("--start", metavar="X,Y,THETA", help="start pose (default 0,0,0)")
    p.add_argument("--families", metavar="F1,F2", help="allowed gait families (kinematic, dynamic, kinodynamic)")
    p.add_argument("--max-cycles", type=int, help="most cycles of one phase (default 40)")
    p.add_argument("--obstacle", action="append", metavar="SHAPE",
                   help="an obstacle (repeatable): a disc X,Y,R, box:XMIN,YMIN,XMAX,YMAX or polygon:X1,Y1,X2,Y2,... "
                        "(convex)")
    p.add_argument("--strategy", choices=("auto", "direct", "turn-move-turn", "corridor"),
                   help="phase structure (default auto)")
    p.add_argument("--keep-out", choices=("origin", "wheels", "body"),
                   help="what keeps out of the obstacles: the body origin (default), also every wheel, "
                        "or the whole body (origin, wheels and links)")
    p.add_argument("--tolerance", type=float, help="allowed final pose error, m and rad (default 1e-3)")
    p.add_argument("--no-refine", action="store_true",
                   help="keep the phases as solved one after another (no joint refinement in one NLP)")
    p.add_argument("--system", help="built-in system (with --goal; default that of --base)")
    p.add_argument("--param", action="append", metavar="KEY=VALUE", help="system parameter (repeatable)")
    p.add_argument("--base", default="vis-kinodynamic-x",
                   help="problem whose period, limits and transcription the phases use (with --goal)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key of the problem file")
    p.add_argument("-o", "--output", help="plan file (default NAME.json)")
    p.add_argument("--force", action="store_true", help=_FORCE_HELP)
    p.add_argument("--plot", metavar="FILE.png", help="also draw the plan")
    p.add_argument("--quiet", action="store_true", help="no per-phase progress")
    p.add_argument("--no-verify", action="store_true", help="skip the independent verification")
    p.set_defaults(func=_cmd_plan)

    p = sub.add_parser("library", help="the planner's gait library of a system: how far each family moves along "
                                       "x, y, theta in one cycle (solved once, then loaded from the cache)")
    p.add_argument("system", nargs="?", help="built-in system (default that of --base)")
    p.add_argument("--param", action="append", metavar="KEY=VALUE", help="system parameter (repeatable)")
    p.add_argument("--base", default="vis-kinodynamic-x",
                   help="problem whose period, limits and transcription the library uses")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key of the problem file")
    p.add_argument("--families", metavar="F1,F2", help="families (default all three)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--plot", metavar="PICTURE", help="draw the library's gaits over the height functions")
    p.add_argument("--steady", action="store_true",
                   help="also solve (or load) the steady reference phases that phases of 3 or more cycles start from")
    p.add_argument("--force", action="store_true", help="replace an existing picture that is not one")
    p.set_defaults(func=_cmd_library)

    p = sub.add_parser("sweep", help="solve a problem over a grid of parameter or limit values, warm-starting "
                                     "each point from its neighbour, on Dask (exit 0 all solved, 1 some unverified, "
                                     "2 input error, 3 some failed)")
    _add_problem_arguments(p)
    p.add_argument("--vary", action="append", metavar="KEY=START:STOP:COUNT",
                   help="a dotted key of the problem file and its values: START:STOP:COUNT or v1,v2,... "
                        "(repeatable: a Cartesian grid; e.g. system.params.L=0.3:0.9:7, limits.alpha_dot=1,2,3)")
    p.add_argument("--workers", type=int, help="processes of a local Dask cluster (default: CPU count; 0: serial)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://HOST:8786")
    p.add_argument("-o", "--output", metavar="DIR", help="sweep folder (default NAME-sweep); rerun to resume")
    p.add_argument("--no-continuation", action="store_true", help="start every point cold")
    p.add_argument("--no-retry", action="store_true", help="do not retry failed points")
    p.add_argument("--no-verify", action="store_true", help="skip the independent verification of each point")
    p.add_argument("--jit", action="store_true", help="compile each point's derivatives (pays off for long solves)")
    p.add_argument("--plot", metavar="FILE.png", help="picture of the sweep (default DIR/sweep.png)")
    p.add_argument("--quiet", action="store_true", help="no per-point progress")
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser("plot", help="draw height/gamma functions, Delta_rho, a motion, a gait, a plan or a sweep "
                                    "(PNG, SVG, PDF)")
    p.add_argument("kind", help="height, gamma, delta-rho, motion, gait, plan or sweep")
    p.add_argument("targets", nargs="*", metavar="TARGET",
                   help="built-in gait names or solution files (motion: several in a grid; height/gamma/delta-rho: "
                        "curves drawn on top)")
    p.add_argument("--system", default="variable_inertia_snakeboard", help="built-in system for gait names and fields")
    p.add_argument("--param", action="append", metavar="KEY=VALUE", help="system parameter (repeatable)")
    p.add_argument("--cycles", type=int, help="gait cycles (default 1; a solution's own count)")
    p.add_argument("--full-model", action="store_true", help="simulate motions on the full unreduced model")
    p.add_argument("--grid", type=int, help="points per base axis for fields")
    p.add_argument("--direction", choices=("x", "y", "theta"), help="gait: whose height function is drawn")
    p.add_argument("--animate", metavar="FILE.gif", help="motion: also write an animated GIF")
    p.add_argument("--frames", type=int, default=60, help="frames of the animation (default 60)")
    p.add_argument("-o", "--output", help="picture file (default KIND[-TARGET].png)")
    p.add_argument("--force", action="store_true", help=_FORCE_HELP)
    p.set_defaults(func=_cmd_plot)

    p = sub.add_parser("evaluate", help="drive a system's base along a gait and report the motion")
    p.add_argument("gait", nargs="?", help="built-in gait name, e.g. table1-kinodynamic-1")
    p.add_argument("--expr", action="append", metavar="EXPR",
                   help="closed-form component r_i(t) (repeat once per base variable) instead of a named gait")
    p.add_argument("--period", type=float, help="period of an --expr gait (s); default 2 pi")
    p.add_argument("--system", default="variable_inertia_snakeboard", help="built-in system (see `snakeplan systems`)")
    p.add_argument("--param", action="append", metavar="KEY=VALUE", help="system parameter (repeatable)")
    p.add_argument("--cycles", type=int, default=1, help="number of gait cycles (default 1)")
    p.add_argument("--rho0", type=float, default=0.0, help="initial scaled momentum (default 0)")
    p.add_argument("--full-model", action="store_true", help="integrate the full unreduced Lagrange-d'Alembert model")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_evaluate)
    return parser


def main(argv=None) -> int:
    """Run the CLI; returns the exit code (see the module docstring)."""
    import signal

    from . import interrupts

    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    previous = interrupts.install()  # SIGINT and SIGTERM end the command, inside native code too
    try:
        args = build_parser().parse_args(argv)
        if not getattr(args, "func", None):
            build_parser().print_help()
            return 2
        return int(args.func(args))
    except SnakeplanError as exc:
        if debug:
            raise
        print(f"snakeplan: error: {_one_line(exc)}", file=sys.stderr)
        return exit_code(exc)
    except BrokenPipeError:  # output piped into e.g. `head`
        sys.stderr.close()
        return 0
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"snakeplan: interrupted by {signal.Signals(signum).name}; files already there were left as they were",
              file=sys.stderr)
        return 128 + signum
    except MemoryError:
        print("snakeplan: error: out of memory", file=sys.stderr)
        return 1
    except Exception as exc:  # a bug: still one line, and the way to the traceback
        if debug:
            raise
        print(f"snakeplan: internal error: {type(exc).__name__}: {_one_line(exc)} (rerun with --debug for the "
              "traceback, and please report it)", file=sys.stderr)
        return 1
    finally:
        interrupts.restore(previous)


def _one_line(exc) -> str:
    """An error's message on one line (IPOPT and CasADi messages can span several)."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    return "; ".join(lines) if lines else type(exc).__name__


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
