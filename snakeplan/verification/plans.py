"""The checks :func:`snakeplan.verify.verify` adds for a plan file (planning.plan_to_dict).

A plan file stores the whole plan as one closed base curve (its phases' knots, each repeated
once per cycle of the phase), re-simulated from g(0) = identity, and a ``plan`` table: the
start and goal poses (world frame), the goal tolerance, the obstacles and the phases (family,
cycles, period, time window, leg and start pose). The checks here read that table:

* ``goal (reduced model)``, ``goal (full model)``: the start composed with the re-simulated
  motion ends within the plan's tolerance of the goal;
* ``obstacles``: the body origin (and, with ``keep_out = "wheels"``, every wheel's contact
  point; with ``"body"``, also every link of the robot's drawing) stays outside every disc,
  box and polygon on the dense re-simulated trace, by exact geometry (shapely);
* ``junctions``: the phases meet at rest;
* ``family``: each phase, over its own time window, is measured to be of its family, and
  the whole plan's label is the measured one;
* ``predicted``: the legs the phases were solved for compose to the re-simulated motion,
  within the plan's tolerance (the planner accepts a plan by that tolerance);
* the plan's part of ``consistency``: the ``plan`` table repeats the problem's ``goal``
  table, the phases tile the plan's period, their start poses chain by their legs.

Before any check, :func:`plan_structure` and :func:`goal_structure` (called by
:func:`snakeplan.verify_schema.check_structure`) read the ``plan`` and ``problem.goal`` tables
by type and range: the tolerance the goal is held to must be in (0, MAX_PLAN_TOLERANCE] (a
file must not claim any goal with a huge one), every pose and obstacle within MAX_POSE, as
the planner requires of its problem.

An *empty plan* (success, no phases: the start is the goal within the tolerance) has no
curve; it is checked by ``goal`` (the start is the goal) and ``obstacles`` (the start's body
origin is outside every disc).
"""

from __future__ import annotations

import math

import numpy as np

from .. import lie
from ..simulate import FamilyTolerances, classify
from ..structure import POSE
from ..structure.plan import _Disc, obstacle_shape

#: What keeps out of the obstacles (the plan's keep_out).
#: Samples per cycle of a phase's window for its family (as planning.Plan.motion samples).
PHASE_SAMPLES_PER_CYCLE = 400


def signed_gaps(geoms, shape) -> np.ndarray:
    """Exact signed distances (m) of shapely points or segments (n,) to an obstacle's
    :func:`obstacle_shape`: the distance outside; inside (or crossing) minus the depth (a
    disc: radius minus the distance to the centre; a region: the largest distance to its
    boundary of the part inside, over nine points along it)."""
    import shapely

    if isinstance(shape, _Disc):
        return shapely.distance(geoms, shape.centre) - shape.radius
    gap = shapely.distance(geoms, shape)
    hit = np.flatnonzero(gap <= 0.0)
    if hit.size:
        inside = shapely.intersection(geoms[hit], shape)
        fractions = np.linspace(0.0, 1.0, 9)
        depth = [float(np.max(shapely.distance(shapely.line_interpolate_point(g, fractions, normalized=True)
                                               if g.geom_type == "LineString" else g, shape.boundary)))
                 if not g.is_empty else 0.0 for g in inside]
        gap[hit] = -np.asarray(depth)
    return gap


class Obstacles:
    """The closest approach to the plan's obstacles, accumulated over the dense grid: of the
    body origin, and by ``keep_out`` of every wheel's contact point (``wheels``) and every link
    of the robot's drawing (``body``), with exact geometry (shapely)."""

    def __init__(self, data, system, curve):
        plan = data["plan"]
        self.start = np.asarray(plan["start"], dtype=float)
        self.shapes = [obstacle_shape(o) for o in plan["obstacles"]]  # once, not per piece of the grid
        robot = system.robot
        self.mode = plan["keep_out"] if robot is not None else "origin"
        self.system, self.curve = system, curve
        self.gap = math.inf
        if self.mode == "origin":
            self.what = "the body origin"
        elif self.mode == "wheels":
            self.what = f"the body origin and {len(robot.wheels)} wheels"
        else:
            self.what = f"the body origin, {len(robot.wheels)} wheels and {len(robot.links)} links"

    def add(self, t, pose):
        """Times t (n,) s and the re-simulated body poses (3, n) from g(0) = identity."""
        import shapely

        if not self.shapes:
            return
        world = lie.compose(self.start, pose)  # (3, n): the body frame in the world

        def place(P):  # body-frame points (n, 2) at each pose -> world (n, 2)
            return np.stack(lie.compose(world, (P[:, 0], P[:, 1], 0.0))[:2], axis=1)

        geoms = [shapely.points(world[:2].T)]
        if self.mode != "origin":
            d = self.system.robot.drawing(self.curve.sample(t)[0])  # body frame, (n, nw, 2), (n, nl, 2, 2)
            Cw, L = d["wheel_contacts"], d["links"]
            geoms += [shapely.points(place(Cw[:, j])) for j in range(Cw.shape[1])]
            if self.mode == "body":
                geoms += [shapely.linestrings(np.stack([place(L[:, j, 0]), place(L[:, j, 1])], axis=1))
                          for j in range(L.shape[1])]
        for shape in self.shapes:
            for g in geoms:
                self.gap = min(self.gap, float(np.min(signed_gaps(g, shape))))


def label_reason(label, rho, geo, dyn, ftol: FamilyTolerances):
    """Why a family label is not what the measurement gives: (the measured quantity, the
    threshold it is on the wrong side of, the words), following simulate.classify's rules."""
    # each label's ways through classify: (quantity, needs it above (True) or at most the threshold)
    paths = {"kinematic": [[("rho", False), ("geo", True)], [("rho", True), ("geo", True), ("dyn", False)]],
             "dynamic": [[("rho", True), ("geo", False), ("dyn", True)]],
             "kinodynamic": [[("rho", True), ("geo", True), ("dyn", True)]],
             "none": [[("rho", False), ("geo", False)], [("rho", True), ("geo", False), ("dyn", False)]]}
    value = {"rho": rho, "geo": geo, "dyn": dyn}
    limit = {"rho": ftol.rho, "geo": ftol.geo, "dyn": ftol.dyn}
    words = {"rho": "max |rho|", "geo": "max |I_GEO|", "dyn": "max |I_DYN|"}
    best = None
    for p in paths.get(label, []):  # the label's way that agrees with the measurement longest
        for depth, (q, above) in enumerate(p):
            if (value[q] > limit[q]) != above:
                if best is None or depth > best[0]:
                    best = (depth, q, above)
                break
    if best is None:
        return math.inf, 0.0, f"label {label!r} is not a family"
    _, q, above = best
    rel = "<=" if above else ">"
    return value[q], limit[q], f"{words[q]} {value[q]:.3g} {rel} {limit[q]:.1e}"


def check_phases(rep, data, sim, tol):
    """Each phase, over its own time window, is of its family; the plan's label is measured."""
    ftol = tol.family()
    n_p = sim.n_p
    bad, worst, limit = [], 0.0, tol.rho
    for k, ph in enumerate(data["plan"]["phases"]):
        t0, t1 = float(ph["t_start"]), float(ph["t_end"])
        tt = np.linspace(t0, t1, PHASE_SAMPLES_PER_CYCLE * int(ph["cycles"]) + 1)
        Y = sim.at(tt)
        rho = float(np.max(np.abs(Y[:n_p]))) if n_p else 0.0
        geo = Y[n_p + 4:n_p + 7, -1] - Y[n_p + 4:n_p + 7, 0]
        dyn = Y[n_p + 7:n_p + 10, -1] - Y[n_p + 7:n_p + 10, 0]
        measured = classify(rho, geo, dyn, ftol)
        if ph["family"] == "kinematic":
            worst = max(worst, rho)
        if measured != ph["family"]:
            w, lim, why = label_reason(ph["family"], rho, float(np.max(np.abs(geo))), float(np.max(np.abs(dyn))),
                                        ftol)
            if not bad:  # the line shows the first phase that is not what it says
                worst, limit = w, lim
            bad.append(f"phase {k + 1} label {ph['family']!r} but measured {measured!r}: {why}")
    measured = classify(sim.rho_dense, sim.I_geo, sim.I_dyn, ftol)
    if data["family"] != measured:
        w, lim, why = label_reason(data["family"], sim.rho_dense, float(np.max(np.abs(sim.I_geo))),
                                    float(np.max(np.abs(sim.I_dyn))), ftol)
        if not bad:
            worst, limit = w, lim
        bad.append(f"label {data['family']!r} but the whole plan measured {measured!r}: {why}")
    n = len(data["plan"]["phases"])
    rep.add("family", worst, limit, passed=not bad,
            detail="; ".join(bad) or f"{n} phase(s) measured as planned, the plan as labelled ({measured}); "
                                     "worst: max |rho| of the kinematic phases")


def check_predicted(rep, data, pred, disp):
    """The legs' composition (the NLP's displacement of the plan) vs the re-simulation."""
    err = max(float(np.max(np.abs(pred[:2] - disp[:2]))), abs(float(lie.wrap_angle(pred[2] - disp[2]))))
    rep.add("predicted", err, float(data["plan"]["tolerance"]),
            detail="the phases' composed legs vs the re-simulation, within the plan's tolerance")


def check_goal(rep, data, sim, gap, curve, tol):
    """Goal on each model, obstacles on the dense trace, junctions at rest."""
    plan = data["plan"]
    start, goal = np.asarray(plan["start"], dtype=float), np.asarray(plan["goal"], dtype=float)
    ends = {"reduced": sim.pose_end}
    if sim.full is not None and sim.full.success:
        ends["full"] = sim.full.y[:3, -1]
    for label, end in ends.items():
        world = lie.compose(start, end)
        rep.add(f"goal ({label} model)", lie.pose_error(world, goal), float(plan["tolerance"]),
                detail=f"final pose ({world[0]:+.5f}, {world[1]:+.5f}, {world[2]:+.5f})")
    if plan["obstacles"]:
        rep.add("obstacles", max(-gap.gap, 0.0), 0.0, detail=f"closest approach of {gap.what} {gap.gap:+.4f} m")
    bounds = [ph["t_start"] for ph in plan["phases"]] + [plan["phases"][-1]["t_end"]]
    Rj, RDj, _ = curve.sample(np.asarray(bounds, dtype=float))
    worst, where = float(np.max(np.abs(RDj))), "phases meet at rest"
    junction = data["problem"]["goal"].get("junction")
    if junction is not None:  # and at the configuration the problem fixed
        worst = max(worst, float(np.max(np.abs(Rj - np.asarray(junction, dtype=float)))))
        where += f" at the junction {list(junction)}"
    rep.add("junctions", worst, tol.closure, detail=where)


def check_empty(rep, data):
    """An empty plan: the start is the goal, and outside every obstacle."""
    plan = data["plan"]
    start, goal = np.asarray(plan["start"], dtype=float), np.asarray(plan["goal"], dtype=float)
    rep.add("goal", lie.pose_error(start, goal), float(plan["tolerance"]),
            detail=f"no phases: the start ({start[0]:+.5f}, {start[1]:+.5f}, {start[2]:+.5f}) is the goal")
    if plan["obstacles"]:
        import shapely

        origin = shapely.points(start[None, :2])
        gap = min(float(signed_gaps(origin, obstacle_shape(ob))[0]) for ob in plan["obstacles"])
        note = "; the wheels and links are not checked: an empty plan stores no base configuration" \
            if plan["keep_out"] != "origin" else ""
        rep.add("obstacles", max(-gap, 0.0), 0.0, detail=f"the start's body origin is {gap:+.4f} m clear{note}")


def consistency(data, same):
    """The plan's part of the ``consistency`` check (``same(what, value, expected)``)."""
    plan, goal = data["plan"], data["problem"]["goal"]
    same("plan.goal", list(plan["goal"]), list(goal["pose"]))
    same("plan.start", list(plan["start"]), list(goal["start"]))
    same("plan.tolerance", plan["tolerance"], goal["tolerance"])
    same("plan.obstacles", plan["obstacles"], goal["obstacles"])
    same("plan.keep_out", plan["keep_out"], goal["keep_out"])
    phases = plan["phases"]
    if not phases:
        return
    t, pose = 0.0, np.asarray(plan["start"], dtype=float)
    for k, ph in enumerate(phases):
        where = f"plan.phases[{k}]"
        same(f"{where}.family in problem.goal.families", ph["family"] in goal["families"], True)
        same(f"{where}.cycles <= problem.goal.max_cycles", ph["cycles"] <= goal["max_cycles"], True)
        same(f"{where}.t_start", ph["t_start"], t)
        t = float(ph["t_start"]) + int(ph["cycles"]) * float(ph["period"])
        same(f"{where}.t_end", ph["t_end"], t)
        for i, k_ in enumerate(POSE):
            same(f"{where}.pose_start.{k_}", ph["pose_start"][i], float(pose[i]))
        pose = lie.compose(np.asarray(ph["pose_start"], dtype=float), np.asarray(ph["leg"], dtype=float))
    same("period (the phases' cycles x periods)", data["period"], t)
    # the legs compose to start * predicted
    rel = lie.relative(np.asarray(plan["start"], dtype=float), pose)
    for i, k in enumerate(POSE):
        same(f"predicted.displacement.{k} (the composed legs)", data["predicted"]["displacement"][k], float(rel[i]))
