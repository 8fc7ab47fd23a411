"""The checks :func:`snakeplan.verification.verify` adds for a plan file (planning.plan_to_dict).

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

Before any check, :func:`~snakeplan.structure.plan.plan_structure` and
:func:`~snakeplan.structure.plan.goal_structure` (called by
:func:`snakeplan.structure.check_structure`) read the ``plan`` and ``problem.goal`` tables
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

#: Samples per cycle of a phase's window for its family (as planning.Plan.motion samples).
PHASE_SAMPLES_PER_CYCLE = 400


def signed_gaps(geoms, shape) -> np.ndarray:
    """Return the exact signed distances (m) of shapely points or segments to an obstacle.

    To the obstacle's :func:`~snakeplan.structure.plan.obstacle_shape`: the distance
    outside; inside (or crossing) minus the depth (a disc: radius minus the distance to the
    centre; a region: the largest distance to its boundary of the part inside, over nine
    points along it).

    Parameters
    ----------
    geoms : (n,) ndarray of shapely geometries
        Points or line segments (world frame, m).
    shape : shapely geometry or _Disc
        The obstacle's :func:`~snakeplan.structure.plan.obstacle_shape`.

    Returns
    -------
    (n,) ndarray
        The signed distance of each geometry (m): > 0 clear, <= 0 touching or inside.
    """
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
    """The closest approach to the plan's obstacles, accumulated over the dense grid.

    Of the body origin, and by ``keep_out`` of every wheel's contact point (``wheels``) and
    every link of the robot's drawing (``body``), with exact geometry (shapely); a system
    without a robot keeps its body origin out only.

    Parameters
    ----------
    data : dict
        The plan file's data (its ``plan`` table: start, obstacles, keep_out).
    system : MixedSystem
        The system rebuilt from the file.
    curve : Curve
        The stored base curve.

    Attributes
    ----------
    start : (3,) ndarray
        The plan's start pose (m, m, rad), world frame.
    shapes : list
        Each obstacle's :func:`~snakeplan.structure.plan.obstacle_shape`, made once.
    mode : str
        ``"origin"``, ``"wheels"`` or ``"body"``: the plan's keep_out (``"origin"`` without a
        robot).
    system : MixedSystem
        The system rebuilt from the file.
    curve : Curve
        The stored base curve.
    gap : float
        The smallest signed distance so far (m; negative inside an obstacle); inf before
        any pose and without obstacles.
    what : str
        What keeps out, in words (for the check's detail).
    """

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
        """Add the re-simulated body poses at times ``t`` to the closest approach.

        Parameters
        ----------
        t : (n,) ndarray
            Times (s): the base configuration r(t) places the wheels and links.
        pose : (3, n) ndarray
            The re-simulated body poses (x, y in m, theta in rad) from g(0) = identity; the
            plan's start composes them into the world frame.
        """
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
    """Return why a family label is not what the measurement gives.

    Following simulate.classify's rules: of the label's ways through
    :func:`~snakeplan.simulate.classify`, the one that agrees with the measurement longest
    names the quantity on the wrong side of its threshold.

    Parameters
    ----------
    label : str
        The family label (stored in the file).
    rho : float
        The measured max |rho|.
    geo : float
        The measured max |I_GEO| (m or rad).
    dyn : float
        The measured max |I_DYN| (m or rad).
    ftol : FamilyTolerances
        The thresholds of the families.

    Returns
    -------
    value : float
        The measured quantity (inf when ``label`` is not a family).
    limit : float
        The threshold it is on the wrong side of (0 when ``label`` is not a family).
    words : str
        The reason in words, e.g. ``max |rho| 0.02 > 1.0e-04``.
    """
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
    """Check that each phase, over its own time window, is of its family; the plan's label is measured.

    Each phase's window [t_start, t_end] is sampled at PHASE_SAMPLES_PER_CYCLE points per
    cycle: its max |rho| and the change of I_GEO and I_DYN over it are classified
    (:func:`~snakeplan.simulate.classify` with ``tol.family()``), and so is the whole plan's
    re-simulation against its label. Adds the ``family`` check: its worst is max |rho| of the
    kinematic phases, or what makes the first wrong label wrong.

    Parameters
    ----------
    rep : VerificationReport
        The report the check is added to.
    data : dict
        The plan file's data.
    sim : Resimulation
        The re-simulation of the whole plan.
    tol : VerifyTolerances
        The family tolerances (``rho``, ``geo``, ``dyn``).
    """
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
    """Check the legs' composition (the NLP's displacement of the plan) against the re-simulation.

    Adds the ``predicted`` check: the largest of the x and y differences and the wrapped
    theta difference, within the plan's tolerance.

    Parameters
    ----------
    rep : VerificationReport
        The report the check is added to.
    data : dict
        The plan file's data (its ``plan.tolerance``).
    pred : (3,) ndarray
        The file's ``predicted.displacement`` (m, m, rad).
    disp : (3,) ndarray
        The re-simulated displacement (m, m, rad).
    """
    err = max(float(np.max(np.abs(pred[:2] - disp[:2]))), abs(float(lie.wrap_angle(pred[2] - disp[2]))))
    rep.add("predicted", err, float(data["plan"]["tolerance"]),
            detail="the phases' composed legs vs the re-simulation, within the plan's tolerance")


def check_goal(rep, data, sim, gap, curve, tol):
    """Check the goal on each model, the obstacles on the dense trace, the junctions at rest.

    Adds ``goal (reduced model)`` and, where the full model was re-simulated, ``goal (full
    model)``: the pose error of the start composed with the re-simulated motion against the
    goal, within the plan's tolerance; with obstacles, ``obstacles``: the closest approach
    ``gap`` (m), which must not be negative; ``junctions``: |rdot| at every phase boundary
    (and |r - junction| where the problem fixes one), within ``tol.closure``.

    Parameters
    ----------
    rep : VerificationReport
        The report the checks are added to.
    data : dict
        The plan file's data.
    sim : Resimulation
        The re-simulation of the whole plan.
    gap : Obstacles
        The closest approach, accumulated over the dense re-simulation.
    curve : Curve
        The stored base curve.
    tol : VerifyTolerances
        Its ``closure`` is the junctions' tolerance.
    """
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
    """Check an empty plan: the start is the goal, and outside every obstacle.

    Adds ``goal`` (the start's pose error against the goal, within the plan's tolerance)
    and, with obstacles, ``obstacles`` for the start's body origin only: the wheels and links
    are not checked, an empty plan stores no base configuration.

    Parameters
    ----------
    rep : VerificationReport
        The report the checks are added to.
    data : dict
        The plan file's data.
    """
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
    """Compare the plan's part of the ``consistency`` check (``same(what, value, expected)``).

    The ``plan`` table repeats the problem's ``goal`` table (goal, start, tolerance,
    obstacles, keep_out); each phase's family is one of the goal's families and its cycles at
    most its max_cycles; the phases tile the plan's period (t_start, t_end); their start
    poses chain by their legs, and the legs compose to start * predicted.

    Parameters
    ----------
    data : dict
        The plan file's data.
    same : callable
        ``same(what, value, expected)`` records a difference (relative, for numbers) under
        the name ``what``.
    """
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
