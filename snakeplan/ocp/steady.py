"""A momentum phase of any length from a fixed-size NLP: start-up, steady and stopping cycles.

Along a base curve the scaled momentum obeys rho_dot = h(r) rdot^T Sigma_bar(r) rdot, which
does not depend on rho. So a closed base curve s whose momentum change over a cycle is zero
keeps rho periodic *whatever rho it starts with*: started with rho = rho*, it repeats
exactly, in r, rdot and rho, and k repetitions move the robot by d_s^k on SE(2). A phase that
starts and ends at rest is then

    a . s^k . b

with a the start-up cycle (from rest at the junction with rho = 0 to the steady cycle's
start state, rho: 0 -> rho*), s the steady cycle (r, rdot and rho equal at its two ends) and
b the stopping cycle (back to rest at the junction with rho = 0). The NLP transcribes a, s and
b one after another as one curve of three cycles (:class:`SteadyTranscription`), whatever k
is: k is an NLP parameter, and the phase's displacement, its effort and its family
conditions weigh the steady cycle k times. The whole phase is one closed base curve of k + 2
cycles (:func:`phase_gait`), which is what a plan file stores and verify re-simulates.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import lie
from ..errors import InputError
from ..gaits import HermiteGait
from ..schema.problem import Objective, Problem
from .rows import _INF
from .transcription import Transcription

#: Cycles of a steady phase's NLP: start-up, steady, stopping.
SEGMENTS = 3


@dataclass(frozen=True)
class SteadyPhaseProblem(Problem):
    """A momentum phase a . s^``repeats`` . b (see the module docstring).

    ``period`` and ``intervals`` are those of the three transcribed cycles together (3 T,
    3 N); ``rest_at`` is the junction the phase starts and ends at, at rest with rho = 0;
    ``objective.target`` is the phase's displacement (equality), or with least-squares
    weights 0 only the direction of a kino-dynamic phase. ``repeats`` (k >= 0) is a number
    the built NLP takes as a parameter. The other fields are those of
    :class:`~snakeplan.schema.problem.Problem`.

    Attributes
    ----------
    period : float
        3 T (s), the three transcribed cycles together.
    intervals : int
        3 N, a multiple of :data:`SEGMENTS`.
    rest_at : (m,) tuple of float
        The junction (rad) the phase starts and ends at, at rest with rho = 0.
    objective : Objective
        Its target is the phase's displacement (m, m, rad).
    repeats : int
        The repetitions k >= 0 of the steady cycle s.

    Raises
    ------
    InputError
        If ``repeats`` is not a whole number >= 0, ``intervals`` not a multiple of 3, the
        family neither dynamic nor kino-dynamic, ``cycles`` not 1, ``rest_at`` unset, no
        target displacement, or custom costs, ``steady`` or ``retrace`` set.
    """

    repeats: int = 1

    def __post_init__(self):
        """Check the phase's fields on top of the problem's own.

        Beyond :class:`~snakeplan.schema.problem.Problem`'s own checks, ``repeats`` is made an
        int.

        Raises
        ------
        InputError
            If a field does not fit a steady phase (see the class docstring).
        """
        super().__post_init__()
        if isinstance(self.repeats, bool) or not isinstance(self.repeats, (int, np.integer)) or self.repeats < 0:
            raise InputError(f"a steady phase's repeats must be a whole number >= 0, got {self.repeats!r}")
        object.__setattr__(self, "repeats", int(self.repeats))
        if self.intervals % SEGMENTS:
            raise InputError(f"a steady phase transcribes {SEGMENTS} cycles: intervals must be a multiple of "
                             f"{SEGMENTS}, got {self.intervals}")
        if self.family not in ("dynamic", "kinodynamic") or self.cycles != 1 or self.rest_at is None:
            raise InputError("a steady phase is a dynamic or kino-dynamic motion of one transcribed curve "
                             "from rest at rest_at")
        if self.objective.target is None or self.costs or self.steady or self.retrace:
            raise InputError("a steady phase has a target displacement and no custom costs, steady or retrace")

    @property
    def cycle_period(self) -> float:
        """T (s): the period of each of the phase's k + 2 cycles.

        Every cycle of the phase (a, each repetition of s, b) lasts T; ``period`` covers the
        three transcribed ones.

        Returns
        -------
        float
            ``period`` / 3 (s).
        """
        return float(self.period) / SEGMENTS

    @property
    def phase_cycles(self) -> int:
        """Cycles the phase takes: k + 2.

        The start-up cycle a, k repetitions of the steady cycle s, the stopping cycle b.

        Returns
        -------
        int
            ``repeats`` + 2.
        """
        return self.repeats + 2


def steady_phase_problem(base: Problem, family: str, junction, leg, repeats: int, effort: float,
                         name: str, weights=None) -> SteadyPhaseProblem:
    """Build the steady phase that moves the robot by ``leg`` in ``repeats`` + 2 cycles from rest.

    The steady phase of ``base``'s system, limits, cycle period and intervals per cycle
    that moves the robot by ``leg`` in ``repeats`` + 2 cycles from rest at ``junction``, with
    rho0 = 0, no guess and no extra starts; ``base``'s other fields are kept, but not its
    custom constraints and costs.

    Parameters
    ----------
    base : Problem
        The system, limits, cycle period T (s) and intervals per cycle N.
    family : {"dynamic", "kinodynamic"}
        The phase's gait family.
    junction : (m,) array_like
        The configuration (rad) the phase starts and ends at, at rest.
    leg : (3,) array_like
        The displacement (m, m, rad) the phase moves the robot by.
    repeats : int
        The repetitions k >= 0 of the steady cycle.
    effort : float
        The objective's effort weight.
    name : str
        The problem's name.
    weights : (3,) array_like, optional
        Least-squares target weights instead of the equality (0s: the target gives only a
        kino-dynamic phase's direction).

    Returns
    -------
    SteadyPhaseProblem
        Of period 3 T and 3 N intervals.

    Raises
    ------
    InputError
        If the phase's fields are not valid (:class:`SteadyPhaseProblem`, :class:`Objective`).
    """
    obj = (Objective(target=tuple(float(v) for v in leg), target_mode="equality", effort=effort) if weights is None
           else Objective(target=tuple(float(v) for v in leg), target_mode="least_squares",
                          target_weights=tuple(weights), effort=effort))
    fields = {f: getattr(base, f) for f in Problem.__dataclass_fields__ if f not in ("constraints", "costs")}
    fields.update(family=family, cycles=1, rho0=0.0, steady=False, retrace=False, objective=obj, name=name,
                  rest_at=tuple(float(v) for v in junction), period=SEGMENTS * float(base.period),
                  intervals=SEGMENTS * int(base.intervals), guess=None, starts=0)
    return SteadyPhaseProblem(**fields, repeats=int(repeats))


class SteadyTranscription(Transcription):
    """The collocation NLP of a :class:`SteadyPhaseProblem`.

    The curve a, s, b of 3 N intervals (rest at the junction at its start, so at its end:
    the curve is closed), with the steady conditions at the knots N and 2 N, rho = 0 at the
    end, and the phase's displacement, effort and family conditions with the steady cycle
    weighed k times. Here N is the intervals per cycle, ``Ns``; the transcription's own
    ``N`` counts all 3 Ns intervals.

    Parameters
    ----------
    problem : SteadyPhaseProblem
        The phase.
    system : MixedSystem
        The (built) system, a mixed system with one momentum.

    Attributes
    ----------
    Ns : int
        Intervals per cycle.

    Raises
    ------
    InputError
        If ``problem`` is not a SteadyPhaseProblem or the system has no single momentum, or
        for the reasons of :class:`~snakeplan.ocp.transcription.Transcription`.
    """

    def __init__(self, problem: SteadyPhaseProblem, system):
        if not isinstance(problem, SteadyPhaseProblem):
            raise InputError("a SteadyTranscription needs a SteadyPhaseProblem")
        if system.reduced.n_p != 1:
            raise InputError(f"a steady phase needs a mixed system with one momentum; {system.name} is {system.kind}")
        self.Ns = problem.intervals // SEGMENTS
        super().__init__(problem, system)

    def _declare_parameters(self):
        super()._declare_parameters()
        self._params["repeats"] = (1, lambda P: np.array([float(P.repeats)]))
        self._param_sym["repeats"] = ca.SX.sym("repeats")
        self.P = ca.vertcat(*self._param_sym.values())

    # -- the segments' ends ----------------------------------------------------------------
    def _state_at_knot(self, k):
        """Return the full state (core states, phases) at knot k of the curve.

        At the start of interval k (k < 3 N), or the end of the curve (k = 3 N).
        """
        if k == self.N:
            return self.Zfull_end
        _c, _k, _a, Q = self._records[k]
        return ca.vertcat(self.Z[0][k][:, 0], Q)

    def _pose_at(self, k):
        z, i = self._state_at_knot(k), self._idx
        return ca.vertcat(z[i["x"]], z[i["y"]], z[i["theta"]])

    def segment_displacements(self):
        """Return each cycle's displacement (D_a, D_s, D_b), relative to its own start.

        D_a is the pose at the end of a (the phase starts at the identity), D_s and D_b the
        relative poses between the ends of consecutive cycles (:func:`snakeplan.lie.relative`).

        Returns
        -------
        D_a : (3, 1) casadi.SX
            The start-up cycle's displacement (m, m, rad).
        D_s : (3, 1) casadi.SX
            The steady cycle's displacement (m, m, rad).
        D_b : (3, 1) casadi.SX
            The stopping cycle's displacement (m, m, rad).
        """
        Ns = self.Ns
        P1, P2, P3 = self._pose_at(Ns), self._pose_at(2 * Ns), self._pose_at(3 * Ns)
        return P1, lie.relative(P1, P2, ca), lie.relative(P2, P3, ca)

    def leg_expression(self, repeats=None):
        """Return where the phase takes the robot: D_a D_s^k D_b.

        D_s^k is in closed form (:func:`snakeplan.lie.power`), so the expression's size does
        not grow with k, and k may be the NLP parameter.

        Parameters
        ----------
        repeats : int or casadi.SX, optional
            The repetitions k of the steady cycle; by default the NLP parameter ``repeats``.

        Returns
        -------
        (3, 1) casadi.SX
            The phase's displacement (m, m, rad).
        """
        k = self._param_sym["repeats"] if repeats is None else repeats
        D_a, D_s, D_b = self.segment_displacements()
        return lie.compose(lie.compose(D_a, lie.power(D_s, k, ca), ca), D_b, ca)

    def _weighted_phases(self):
        """Return the phase's I_GEO and I_DYN (each 3 x 1 SX): a's, k times s's, b's.

        Affine in the interval outputs with the parameter k as coefficient.
        """
        k = self._param_sym["repeats"]
        Q1 = self._state_at_knot(self.Ns)[self.nz:]
        Q2 = self._state_at_knot(2 * self.Ns)[self.nz:]
        Q3 = self.Zfull_end[self.nz:]
        Q = Q1 + k * (Q2 - Q1) + (Q3 - Q2)
        return Q[:3], Q[3:6]

    # -- the NLP ---------------------------------------------------------------------------
    def _family_constraints(self):
        Ns, R, V = self.Ns, self.R, self.V
        rho = self._idx["rho"]
        # the steady cycle repeats exactly: its ends share r, rdot and rho (eta = ln h(r) follows r)
        self._add("steady cycle (r, rdot)", ca.vertcat(R[:, Ns] - R[:, 2 * Ns], V[:, Ns] - V[:, 2 * Ns]), 0.0, 0.0,
                  linear=True)
        # and rho and eta = ln h: eta would follow r exactly, but the NLP integrates it, and the
        # stopping cycle's xi_dyn = Gamma rho / h reads it (with k = 0 the steady cycle is not
        # part of the motion, and its own collocation error would otherwise carry into b)
        eta = self._idx["eta"]
        self._add("steady cycle (rho, eta)", self.Z[0][Ns][[rho, eta], 0] - self.Z[0][2 * Ns][[rho, eta], 0], 0.0, 0.0,
                  linear=True)
        self._add("rho = 0 at the end of the phase", self.Zend[rho], 0.0, 0.0, linear=True)
        geo, dyn = self._weighted_phases()
        if self.problem.family == "dynamic":
            self._add("zero area (I_GEO = 0)", geo, 0.0, 0.0, linear=True)
        else:
            i, s = self.problem.objective.direction
            g_, d_ = s * geo[i], s * dyn[i]
            f = self._param_sym["kinodynamic_fraction"]
            self._add("kinodynamic", ca.vertcat(g_ - f * (g_ + d_), d_ - f * (g_ + d_), g_ + d_), 0.0, _INF,
                      linear=True)

    def _objective(self):
        obj = self.problem.objective
        leg = self.leg_expression()
        f = ca.SX(0.0)
        if obj.target_mode == "equality":
            self._add("target displacement", leg - self._param_sym["target"], 0.0, 0.0)
        else:
            f += ca.sumsqr(self._param_sym["sqrt_weights"] * (leg - self._param_sym["target"]))
        if obj.effort > 0:
            f += self._param_sym["effort"] * self.phase_effort() / (self.T / SEGMENTS)
        return f

    def phase_effort(self):
        """Return the integral of |rddot|^2 over the whole phase a s^k b.

        k is the parameter; k = 0 weighs s once. Exact for the piecewise-linear rddot, as
        :meth:`Transcription.effort_expression`.

        Returns
        -------
        casadi.SX
            The scalar integral (rad^2/s^3), with the steady cycle weighed max(k, 1) times.
        """
        _, _, c2, c3 = self._pieces()
        a, b = 2 * c2, 2 * c2 + 6 * self.h * c3
        per = self.h / 3 * ca.sum1(a * a + a * b + b * b)  # (1, 3 N): per interval
        Ns, k = self.Ns, self._param_sym["repeats"]
        # with k = 0 the steady cycle is not part of the motion; weighed once all the same, it
        # stays a smooth, well-resolved curve instead of whatever costs nothing
        return ca.sum2(per[:, :Ns]) + ca.fmax(k, 1) * ca.sum2(per[:, Ns:2 * Ns]) + ca.sum2(per[:, 2 * Ns:])

    def world_points(self, W, repeats: int):
        """Return (r, world pose) of every collocation point of the phase a s^k b started at W.

        The steady cycle's points are placed once per repetition.

        Parameters
        ----------
        W : (3, 1) casadi.DM or casadi.SX
            The phase's world start pose (m, m, rad).
        repeats : int
            The repetitions k of the steady cycle.

        Returns
        -------
        list of tuple
            (r, pose) per point: r (m, 1) casadi.SX, the base configuration (rad); pose
            (3, 1) casadi.SX, the world pose (m, m, rad).
        """
        Ns = self.Ns
        D_a, D_s, _ = self.segment_displacements()
        P1, P2 = self._pose_at(Ns), self._pose_at(2 * Ns)
        out = []
        for pt in self.points:
            k, r, z = pt.interval, pt.r, pt.z
            pose = ca.vertcat(z[self._idx["x"]], z[self._idx["y"]], z[self._idx["theta"]])
            if k < Ns:
                out.append((r, lie.compose(W, pose, ca)))
            elif k < 2 * Ns:
                local = lie.relative(P1, pose, ca)
                for j in range(repeats):
                    out.append((r, lie.compose(lie.compose(lie.compose(W, D_a, ca), lie.power(D_s, j, ca), ca),
                                               local, ca)))
            else:
                start = lie.compose(lie.compose(W, D_a, ca), lie.power(D_s, repeats, ca), ca)
                out.append((r, lie.compose(start, lie.relative(P2, pose, ca), ca)))
        return out


def phase_gait(solution, repeats: int, name: str | None = None) -> HermiteGait:
    """Build the whole phase a s^k b as one closed Hermite curve of k + 2 cycles.

    The knots of a, those of s repeated k times, those of b (all of one spacing T / N).

    Parameters
    ----------
    solution : Solution or HermiteGait
        A steady phase's Solution, or its three-cycle curve a, s, b as a HermiteGait of
        equally spaced knots.
    repeats : int
        The repetitions k of the steady cycle.
    name : str, optional
        The gait's name (default: the curve's name, or the solution's problem's, with ``-phase``).

    Returns
    -------
    HermiteGait
        The phase's base curve, of period (k + 2) T (s).

    Raises
    ------
    InputError
        If the curve's number of knots is not a multiple of 3.
    """
    if isinstance(solution, HermiteGait):
        R, V, period = np.asarray(solution.knot_r), np.asarray(solution.knot_rdot), solution.period
        name = name or f"{solution.name}-phase"
    else:
        R, V, period = solution.r, solution.rdot, solution.period
        name = name or f"{solution.problem.name}-phase"
    N = R.shape[0]
    if N % SEGMENTS:
        raise InputError(f"a steady phase's curve has a multiple of {SEGMENTS} knots, not {N}")
    Ns = N // SEGMENTS
    parts = [slice(0, Ns)] + [slice(Ns, 2 * Ns)] * int(repeats) + [slice(2 * Ns, N)]
    Rk = np.vstack([R[p] for p in parts])
    Vk = np.vstack([V[p] for p in parts])
    h = period / N
    return HermiteGait(np.arange(Rk.shape[0] + 1) * h, Rk, Vk, name=name)


def three_cycle_guess(gait: HermiteGait, scale: float = 1.0, about=None) -> HermiteGait:
    """Build a start for the steady NLP from a rest-to-rest cycle g: g three times.

    a = s = b = g (the steady cycle's ends then agree in r and rdot, not yet in rho), its
    excursion from ``about`` (default r(0)) scaled by ``scale``.

    Parameters
    ----------
    gait : HermiteGait
        The rest-to-rest cycle g, of period T (s).
    scale : float, optional
        Factor on the excursion from ``about`` (and on the rates).
    about : (m,) array_like, optional
        The centre of the scaling (rad); default r(0).

    Returns
    -------
    HermiteGait
        The three-cycle curve, of period 3 T (s), its knots those of g three times.
    """
    T = gait.period
    b = gait.breaks[:-1]
    r, rd, _ = gait.sample(b)
    centre = r[0] if about is None else np.asarray(about, dtype=float)
    r, rd = centre + scale * (r - centre), scale * rd
    t = np.concatenate([b, b + T, b + 2 * T, [3 * T]])
    return HermiteGait(t, np.vstack([r] * 3), np.vstack([rd] * 3), name=f"{gait.name}-x3")
