"""One NLP for a sequence of phases joined by their poses: the planner's joint refinement.

Each phase is a gait transcription of its own (:mod:`snakeplan.ocp.transcription`) that
starts and ends at rest at the plan's junction with rho = 0, so consecutive phases already
join continuously in r, rdot and rho. What couples them is where they go on SE(2):

* the phases' displacements compose to the goal, D_1 D_2 ... D_P = start^-1 goal, where a
  phase of one transcribed cycle repeated q times moves the robot by D = d^q with d its
  transcribed displacement (purely kinematic cycles, and rest-to-rest cycles with
  momentum, repeat exactly), and a phase of start-up, steady and stopping cycles
  (:mod:`snakeplan.ocp.steady`) by D = D_a D_s^k D_b;
* with obstacles, every collocation point of every phase, placed at the world pose
  start D_1 ... D_(i-1) d^j the phases before it reached (a steady cycle's points once per
  repetition), keeps the robot's points and links out of every obstacle
  (:mod:`snakeplan.obstacles`).

The objective is the plan's total effort: per phase its cycles times its per-cycle effort
(one repeated cycle), or its own objective (a steady phase weighs its steady cycle k
times), so the optimizer may trade displacement between the phases.

Derivatives: each phase keeps its exact interval-by-interval Jacobian and Hessian
(:func:`snakeplan.ocp.derivatives.derivative_functions`); the coupling rows touch only the phases' poses,
so CasADi differentiates them directly in SX. The joint Jacobian is the phases' blocks on the
diagonal over the coupling rows, the Hessian the phases' diagonal blocks plus the coupling's.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import lie
from ..obstacles import keep_out_row
from .solve import DEFAULT_IPOPT, WARM_START, _Progress, _transcription, run_ipopt
from .steady import SteadyTranscription


def body_geometry(pose, r, robot=None, keep_out="origin"):
    """Return what keeps out of obstacles, in the world frame, as CasADi expressions.

    ``origin``: the body origin at ``pose``; ``wheels``: and every wheel's contact point
    c_w(r) of ``robot``; ``body``: and every link of the robot's drawing, as a segment.
    Without a robot only the origin keeps out.

    Parameters
    ----------
    pose : (3, 1) casadi.SX
        World pose (x, y, theta) of the body frame (m, m, rad).
    r : (m, 1) casadi.SX
        Base configuration (rad) at which the contact points and links are placed.
    robot : PlanarRobot, optional
        A system's bodies-and-wheels description (``system.robot``).
    keep_out : {"origin", "wheels", "body"}
        What keeps out.

    Returns
    -------
    points : list of (2, 1) casadi.SX
        World positions (m) of the origin and, unless ``origin``, the wheels' contact points.
    segments : list of tuple
        (a, b) pairs of (2, 1) casadi.SX, the links' world end points (m); empty unless ``body``.

    Raises
    ------
    InputError
        If a wheel's or link's geometry is not a 2-vector (:meth:`~snakeplan.mechanics.planar.PlanarRobot.point`).
    """
    points, segments = [pose[:2]], []
    if robot is None or keep_out == "origin":
        return points, segments

    def place(spec, what):
        c = robot.point(spec, r, what)
        return lie.compose(pose, ca.vertcat(c[0], c[1], 0.0), ca)[:2]

    points += [place(w.contact, f"wheel {w.name!r} contact") for w in robot.wheels]
    if keep_out == "body":
        segments += [(place(k.start, f"link {j + 1} start"), place(k.end, f"link {j + 1} end"))
                     for j, k in enumerate(robot.links)]
    return points, segments


def keep_out_rows(pose, r, robot, keep_out, obstacles, margin) -> tuple:
    """Build the rows that keep the body at ``pose`` at least ``margin`` from every obstacle.

    Each point and segment of :func:`body_geometry` at least ``margin`` from every obstacle
    (:func:`snakeplan.obstacles.keep_out_row`): row >= lower bound, with no upper bound.

    Parameters
    ----------
    pose : (3, 1) casadi.SX
        World pose (x, y, theta) of the body frame (m, m, rad).
    r : (m, 1) casadi.SX
        Base configuration (rad).
    robot : PlanarRobot or None
        A system's bodies-and-wheels description, as for :func:`body_geometry`.
    keep_out : {"origin", "wheels", "body"}
        What keeps out (:func:`body_geometry`).
    obstacles : sequence of snakeplan.obstacles.Disc or Polygon
        What the body keeps out of.
    margin : float
        Clearance (m).

    Returns
    -------
    rows : list of casadi.SX
        One scalar row per obstacle and point or segment, obstacle by obstacle.
    lbs : list of float
        Their lower bounds: (radius + margin)^2 (m^2) for a disc, whose row is a squared
        distance; ``margin`` (m) for a polygon.

    Raises
    ------
    InputError
        If a wheel's or link's geometry is not a 2-vector (:func:`body_geometry`).
    """
    points, segments = body_geometry(pose, r, robot, keep_out)
    rows, lbs = [], []
    for ob in obstacles:
        for q in points:
            e, lb = keep_out_row(ob, margin, point=q)
            rows.append(e)
            lbs.append(lb)
        for seg in segments:
            e, lb = keep_out_row(ob, margin, segment=seg)
            rows.append(e)
            lbs.append(lb)
    return rows, lbs


@dataclass(frozen=True)
class JointPhase:
    """One phase of a joint NLP.

    ``problem`` is its own gait problem (cycles C, at rest at the junction), repeated
    ``repeats`` times.

    Attributes
    ----------
    problem : Problem or SteadyPhaseProblem
        The phase's gait problem, at rest at the junction at its start and end.
    repeats : int
        How many times the transcribed motion repeats (1 for a steady phase: its problem's own
        ``repeats`` counts its steady cycles).
    """

    problem: object
    repeats: int = 1

    @property
    def cycles(self) -> int:
        """Gait cycles the phase takes in the plan.

        The transcribed motion of C cycles, repeated ``repeats`` times; the joint objective
        weighs the phase's objective by it.

        Returns
        -------
        int
            The problem's cycles C times ``repeats``.
        """
        return int(self.problem.cycles) * int(self.repeats)


@dataclass
class JointResult:
    """The outcome of :meth:`JointNLP.solve`.

    IPOPT's status, and per phase the decision vector, the constraint values and multipliers
    of its own rows, its per-cycle objective and its displacement D_i (3,).

    Attributes
    ----------
    success : bool
        IPOPT converged (``Solve_Succeeded``) to a finite objective.
    return_status : str
        IPOPT's return status.
    iterations : int
        IPOPT's iterations.
    solve_time, build_time : float
        Wall time (s) of IPOPT and of building the joint NLP.
    objective : float
        The joint objective, the plan's total effort (NaN when IPOPT threw).
    x : list of (n_i,) ndarray
        Per phase, its decision vector.
    g : list of (n_g_i,) ndarray
        Per phase, the values of its own constraint rows.
    lam_x : list of (n_i,) ndarray
        Per phase, the multipliers of its variable bounds.
    lam_g : list of (n_g_i,) ndarray
        Per phase, the multipliers of its own constraint rows.
    phase_objective : list of float
        Per phase, its own objective f_i (one cycle's for a repeated cycle, the whole
        phase's for a steady phase).
    legs : list of (3,) ndarray
        Per phase, its displacement D_i (m, m, rad).
    lam_coupling : (n_c,) ndarray or None
        The multipliers of the coupling rows (the composition's three, then the keep-out rows).
    """

    success: bool
    return_status: str
    iterations: int
    solve_time: float
    build_time: float
    objective: float
    x: list
    g: list
    lam_x: list
    lam_g: list
    phase_objective: list
    legs: list
    lam_coupling: np.ndarray | None = None


class JointNLP:
    """The joint NLP of a sequence of phases.

    Each phase has a transcription of its own (the cached one of its structure, or a new one
    when another phase of the plan already uses that); the coupling rows compose the phases'
    displacements to ``displacement`` and, with obstacles, keep every collocation point's
    body out of them (see the module docstring).

    Parameters
    ----------
    phases : sequence of JointPhase
        The phases, in order.
    system : MixedSystem
        The (built) system all phases use.
    start : (3,) array_like
        World start pose (m, m, rad).
    displacement : (3,) array_like
        The goal relative to the start, start^-1 goal (m, m, rad); its heading is met modulo
        2 pi (the representative nearest to the guess's heading).
    guess : sequence of (n_i,) ndarray
        A decision vector per phase (e.g. the phases solved one after another); clipped into
        the phase's variable bounds.
    obstacles : sequence of snakeplan.obstacles.Disc or Polygon, optional
        What the trace keeps out of, by ``clearance``.
    clearance : float, optional
        The keep-out margin (m).
    keep_out : {"origin", "wheels", "body"}, optional
        What keeps out (:func:`body_geometry`).

    Attributes
    ----------
    phases : list of JointPhase
        The phases.
    trs : list of Transcription
        Each phase's transcription.
    guess : list of (n_i,) ndarray
        The guess, within the variable bounds.
    sizes : list of int
        Each phase's number of decision variables n_i.
    target : (3,) ndarray
        The composed displacement asked for (m, m, rad), its heading the representative chosen.
    coupling : casadi.SX
        The coupling rows (n_c, 1): the composed displacement (3), then the keep-out rows.
    weights : list of float
        Each phase's weight in the objective: its cycles.
    nlp : dict
        ``{"x", "f", "g"}`` SX expressions for :func:`casadi.nlpsol`: the phases' rows, then
        the coupling rows.
    lbx, ubx : (n_x,) ndarray
        Variable bounds, phase after phase.
    lbg, ubg : (n_g,) ndarray
        Row bounds: the phases' rows, then the coupling rows.
    derivatives : dict
        The ``jac_g`` and ``hess_lag`` options of the joint NLP, or {} (CasADi's own).
    build_time : float
        Wall time (s) of building it.

    Raises
    ------
    InputError
        If a phase's problem cannot be transcribed on ``system`` or its numbers do not fit it
        (:class:`~snakeplan.ocp.transcription.Transcription`).
    """

    def __init__(self, phases, system, start, displacement, guess, obstacles=(), clearance=0.0, keep_out="origin"):
        t0 = time.perf_counter()
        self.phases = list(phases)
        # a transcription is cached by structure, and two phases of the same structure (the two
        # turns of a turn-move-turn plan) must not share one: its symbols would appear twice in x
        self.trs = []
        for ph in self.phases:
            tr = _transcription(ph.problem, system)
            if any(tr is t for t in self.trs):
                tr = type(tr)(ph.problem, system)
            self.trs.append(tr)
        # a transcription serves every problem of its structure: each phase's own numbers
        self._bounds = [tr.bounds(ph.problem) for ph, tr in zip(self.phases, self.trs)]
        self._params = [ca.DM(b["p"]) for b in self._bounds]
        self.guess = [np.clip(np.asarray(x, dtype=float), b["lbx"], b["ubx"]) for x, b in zip(guess, self._bounds)]
        self.sizes = [tr.x.numel() for tr in self.trs]
        X = ca.vertcat(*[tr.x for tr in self.trs])
        # where each phase goes: d its transcribed displacement, D = d^repeats
        self._legs = []
        for ph, tr, p in zip(self.phases, self.trs, self._params):
            if isinstance(tr, SteadyTranscription):  # a s^k b, k the phase's own number
                D = ca.substitute(tr.leg_expression(), tr.P, p)
                self._legs.append((None, D))
                continue
            d = self._pose(tr, tr.state_at_cycle_end(tr.C - 1))
            D = d
            for _ in range(ph.repeats - 1):
                D = lie.compose(D, d, ca)
            self._legs.append((d, D))
        total = self._legs[0][1]
        for _, D in self._legs[1:]:
            total = lie.compose(total, D, ca)
        target = np.asarray(displacement, dtype=float).copy()
        heading = float(ca.Function("heading", [X], [total[2]])(np.concatenate(self.guess)))
        target[2] += 2 * math.pi * round((heading - target[2]) / (2 * math.pi))
        self.target = target
        # the composition's rows are the composed displacement itself, bounded above and below
        # by the target: a new target (:meth:`retarget`) changes bounds, not the NLP
        rows, lb, ub = [total], [target.copy()], [target.copy()]
        W = ca.DM(np.asarray(start, dtype=float))
        for (d, D), ph, tr, p in zip(self._legs, self.phases, self.trs, self._params):
            if not obstacles:
                break
            if isinstance(tr, SteadyTranscription):
                placed = [(r, ca.substitute(pose, tr.P, p)) for r, pose in tr.world_points(W, ph.problem.repeats)]
            else:
                placed, Wq = [], W
                for _ in range(ph.repeats):
                    placed += [(pt.r, lie.compose(Wq, self._pose(tr, pt.z), ca)) for pt in tr.points]
                    Wq = lie.compose(Wq, d, ca)
            for r, pose in placed:
                es, lbs = keep_out_rows(pose, r, system.robot, keep_out, obstacles, clearance)
                rows += es
                lb += [np.array([v]) for v in lbs]
                ub += [np.array([np.inf])] * len(lbs)
            W = lie.compose(W, D, ca)
        self.coupling = ca.vertcat(*rows)
        # f_i is one cycle's effort for a repeated cycle, so a phase of n cycles weighs n; a
        # steady phase's objective is already its whole effort (cycles = repeats = 1 here)
        self.weights = [float(ph.cycles) for ph in self.phases]
        fs = [ca.substitute(tr.nlp["f"], tr.P, p) for tr, p in zip(self.trs, self._params)]
        f = sum(w * fi for w, fi in zip(self.weights, fs))
        g = ca.vertcat(*[ca.substitute(tr.nlp["g"], tr.P, p) for tr, p in zip(self.trs, self._params)], self.coupling)
        self._phase_f = ca.Function("phase_f", [X], fs)
        self.nlp = {"x": X, "f": f, "g": g}
        self.lbx = np.concatenate([b["lbx"] for b in self._bounds])
        self.ubx = np.concatenate([b["ubx"] for b in self._bounds])
        self.lbg = np.concatenate([b["lbg"] for b in self._bounds] + lb)
        self.ubg = np.concatenate([b["ubg"] for b in self._bounds] + ub)
        self._X = X
        self._target_row = sum(b["lbg"].size for b in self._bounds)  # (the first of the composition's three)
        self.derivatives = self._derivatives()
        self._solver = None
        self.build_time = time.perf_counter() - t0

    def retarget(self, displacement) -> None:
        """Ask the composed displacement to equal ``displacement`` instead.

        The bounds of its three rows change, the built NLP (and its IPOPT instance) stay. The
        heading is met modulo 2 pi: the representative nearest to the current target's heading.

        Parameters
        ----------
        displacement : (3,) array_like
            The new goal relative to the start, start^-1 goal (m, m, rad).
        """
        target = np.asarray(displacement, dtype=float).copy()
        target[2] += 2 * math.pi * round((self.target[2] - target[2]) / (2 * math.pi))
        self.target = target
        i = self._target_row
        self.lbg[i:i + 3] = target
        self.ubg[i:i + 3] = target

    @staticmethod
    def _pose(tr, z):
        i = tr._idx
        return ca.vertcat(z[i["x"]], z[i["y"]], z[i["theta"]])

    def _derivatives(self) -> dict:
        """Return the block-diagonal phase derivatives plus the coupling's (see the module docstring).

        {} (CasADi's own) if a phase has none.
        """
        per = [tr.derivatives for tr in self.trs]
        if not all(per):
            return {}
        X, c = self._X, self.coupling
        nc = c.numel()
        lam_c = ca.SX.sym("lam_c", nc)
        Jc = ca.Function("Jc", [X], [ca.jacobian(c, X)])
        Hc = ca.Function("Hc", [X, lam_c], [ca.triu(ca.hessian(ca.dot(lam_c, c), X)[0])])
        c_fn = ca.Function("c", [X], [c])
        ngs = [tr.ng for tr in self.trs]
        xm = ca.MX.sym("x", X.numel())
        pm = ca.MX.sym("p", 0, 1)
        lfm = ca.MX.sym("lam_f")
        lgm = ca.MX.sym("lam_g", sum(ngs) + nc)
        xs = ca.vertsplit(xm, np.cumsum([0] + self.sizes).tolist())
        lgs = ca.vertsplit(lgm, np.cumsum([0] + ngs + [nc]).tolist())
        gs, Js, Hs = [], [], []
        for i, (d, xi) in enumerate(zip(per, xs)):
            gi, Ji = d["jac_g"](xi, self._params[i])
            gs.append(gi)
            Js.append(Ji)
            Hs.append(d["hess_lag"](xi, self._params[i], self.weights[i] * lfm, lgs[i]))
        J = ca.vertcat(ca.diagcat(*Js), Jc(xm))
        H = ca.diagcat(*Hs) + Hc(xm, lgs[-1])
        return {
            "jac_g": ca.Function("jac_g", [xm, pm], [ca.vertcat(*gs, c_fn(xm)), J], ["x", "p"], ["g", "jac_g_x"]),
            "hess_lag": ca.Function("hess_lag", [xm, pm, lfm, lgm], [H], ["x", "p", "lam_f", "lam_g"],
                                    ["triu_hess_gamma_x_x"]),
        }

    def solve(self, options=None, start: JointResult | None = None) -> JointResult:
        """Solve with IPOPT from the guess, or warm from a previous result of this NLP.

        IPOPT runs with the gait solver's defaults, updated by ``options``, from the guess, or
        warm from a previous result ``start`` of this NLP (its x and multipliers, with IPOPT's
        warm-start options, as a gait solve from a solution). The IPOPT instance is built once
        per set of options. IPOPT's failures are data: a result always comes back.

        Parameters
        ----------
        options : dict, optional
            IPOPT options over :data:`~snakeplan.ocp.solve.DEFAULT_IPOPT`.
        start : JointResult, optional
            A previous result of this NLP to start from.

        Returns
        -------
        JointResult
            The outcome, per phase.

        Raises
        ------
        snakeplan.errors.Interrupted
            On an interrupt (Ctrl-C, SIGTERM) inside IPOPT: it stops the plan, not just this
            joint attempt.
        """
        ipopt = {**DEFAULT_IPOPT, **(options or {})}
        args = {"x0": np.concatenate(self.guess), "lbx": self.lbx, "ubx": self.ubx, "lbg": self.lbg, "ubg": self.ubg}
        if start is not None:
            args.update(x0=np.concatenate(start.x), lam_x0=np.concatenate(start.lam_x),
                        lam_g0=np.concatenate([*start.lam_g, start.lam_coupling]))
            ipopt = {**WARM_START, **ipopt}
        def make_solver():
            key = repr(sorted(ipopt.items()))
            if self._solver is None or self._solver[0] != key:
                progress = _Progress(self.lbx.size, self.lbg.size)  # (it lives with its IPOPT instance)
                self._solver = (key, ca.nlpsol("joint_plan", "ipopt", self.nlp,
                                               {"ipopt": ipopt, "print_time": False, "iteration_callback": progress,
                                                **self.derivatives}), progress)
            return self._solver[1], self._solver[2]

        # (an interrupt inside IPOPT stops the plan, not just this joint attempt)
        res, stats, t0, t1 = run_ipopt(make_solver, args)
        elapsed = t1 - t0
        x, g, lam_x, lam_g = res["x"], res["g"], res["lam_x"], res["lam_g"]
        xb = np.cumsum([0] + self.sizes)
        gb = np.cumsum([0] + [tr.ng for tr in self.trs])
        legs = ca.Function("legs", [self._X], [ca.horzcat(*[D for _, D in self._legs])])(x)
        per_f = [float(v) for v in self._phase_f.call([x])]  # (a list, also for one phase)
        status = str(stats.get("return_status", "unknown"))
        return JointResult(
            success=bool(stats.get("success", False)) and status == "Solve_Succeeded" and np.isfinite(res["f"]),
            return_status=status, iterations=int(stats.get("iter_count", 0)), solve_time=elapsed,
            build_time=self.build_time, objective=res["f"],
            x=[x[xb[i]:xb[i + 1]] for i in range(len(self.trs))],
            g=[g[gb[i]:gb[i + 1]] for i in range(len(self.trs))],
            lam_x=[lam_x[xb[i]:xb[i + 1]] for i in range(len(self.trs))],
            lam_g=[lam_g[gb[i]:gb[i + 1]] for i in range(len(self.trs))], lam_coupling=lam_g[gb[-1]:],
            phase_objective=per_f, legs=[np.array(legs.full())[:, i] for i in range(len(self.trs))])
