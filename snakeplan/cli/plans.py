"""The commands about plans: plan, library, plot."""

from __future__ import annotations

import json
import os
import sys
import time
from contextlib import nullcontext

from ..bounds import MAX_CYCLES, MAX_FRAMES, MAX_GRID, MAX_PLAN_CYCLES, check_count
from ..errors import InputError, did_you_mean
from ..files import check_output
from .common import (
    _base_problem,
    _overrides,
    _params,
    _problem_source,
    _triple,
)


def _cmd_plan(args) -> int:
    """Plan a motion to a goal pose and write it, verified by a worker started beside the plan (unless --no-verify)."""
    from ..verification.worker import Verifier

    with Verifier() if not args.no_verify else nullcontext() as verifier:  # its import runs beside the plan
        return _plan_command(args, verifier)

def _cmd_library(args) -> int:
    """Print the gait library (capabilities per family along x, y, theta) of a system."""
    from ..planning import PLAN_FAMILIES, PlanProblem, gait_library, steady_reference
    from ..planning.strategy import _junction

    base = _base_problem(args)
    if args.plot:
        from .. import plot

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
    """Plan the motion, write and certify the plan file, and print the summary (for :func:`_cmd_plan`)."""
    from ..obstacles import from_text
    from ..planning import PlanProblem, load_plan_problem, plan, plan_to_dict
    from ..planning.files import certify_plan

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
        from .. import plot

        plot.check_picture_path(args.plot)
        check_output(args.plot, inputs=inputs, others=[out], force=args.force)
    say = None if args.quiet else (lambda line: print(f"  {line}", file=sys.stderr))
    pl = plan(pp, progress=say)
    data = plan_to_dict(pl)
    t_verify = time.perf_counter()
    done = certify_plan(pl, out, force=args.force, inputs=inputs, verify_it=not args.no_verify, verifier=verifier,
                        data=data)
    if done.failure is not None:  # (a plan's failed verification is reported below, exit 1)
        done.raise_for_outcome()
    report = done.report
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
        from .. import plot

        plot.save_figure(plot.plan(pl.system, data), args.plot, force=args.force, inputs=inputs)
        print(f"  wrote {args.plot}")
    return 0 if report is None or report.verified else 1

def _plan_file(path):
    """Return (data, system) of a plan file (a successful one: it has a curve), else None."""
    from ..files import load_json
    from ..solution import SCHEMA
    from ..systems import from_data as system_from_data

    data = load_json(path, SCHEMA)
    if data.get("requested_family") != "plan":
        return None
    if not data["status"]["success"]:
        raise InputError(f"{path}: the plan did not reach its goal ({data['plan'].get('message', '')}); nothing to draw")
    if not data["plan"].get("phases"):
        raise InputError(f"{path}: the plan is empty (its start is its goal); nothing to draw")
    return data, system_from_data(data, path)

def _plot_targets(args) -> list:
    """Return (label, system, motion) for each TARGET.

    A TARGET is a solution or plan file (its own system, re-simulated) or a built-in gait
    name on --system with --param.
    """
    import numpy as np

    from .. import gaits, systems
    from ..gaits import HermiteGait
    from ..simulate import evaluate
    from ..solution import Solution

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
    """Draw a picture of one kind (height, gamma, delta-rho, motion, gait, plan or sweep)."""
    from .. import gaits, plot, systems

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
    if args.pareto is not None and args.kind != "sweep":
        raise InputError("--pareto and --no-pareto choose the picture of `plot sweep`")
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
        from ..sweep import load_sweep

        plot.save_figure(plot.sweep(*load_sweep(args.targets[0]), pareto=args.pareto), out, force=args.force,
                         inputs=inputs)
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
