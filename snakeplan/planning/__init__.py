"""Motion planning: from a start pose to a goal pose with a sequence of gaits.

A plan is a sequence of phases; each phase is a whole number of cycles of one closed gait of
an allowed family. All phases start and end at rest at one *junction* configuration
(r = junction, rdot = 0) with rho = 0, so consecutive phases join continuously in r, rdot
and rho, and the whole plan is itself one closed base curve. A purely kinematic gait repeats
its per-cycle displacement d exactly, so n cycles move the robot by d^n on SE(2), and a phase
needs only a one-cycle NLP with the target d = exp(log(g) / n). A phase with momentum is a
start-up cycle, n - 2 steady cycles and a stopping cycle (:mod:`snakeplan.ocp.steady`): one
NLP of three cycles whatever n is, started from the family's steady reference phase along the
leg's most demanding direction (:func:`steady_reference`, cached with the gait library).

Strategies:

``direct``
    one phase: the goal's n-th root per cycle, for the fewest n (and the allowed family)
    that the limits admit;
``turn-move-turn``
    in the spirit of Bullo & Lewis's concatenation of kinematic motions: turn towards the
    goal, translate along the body x axis, turn to the goal heading -- three phases, each
    a pure displacement per cycle;
``corridor``
    one phase per segment of a polyline around the obstacles (:mod:`snakeplan.planning.corridor`,
    OMPL), a segment with no phase of its own split into turn-move-turn;
``auto``
    ``corridor`` when the straight line from start to goal passes an obstacle closer than the
    clearance; else ``direct``, then ``turn-move-turn`` if no direct plan exists within
    ``max_cycles``.

Obstacles (discs, boxes, convex polygons: :mod:`snakeplan.obstacles`) keep the body origin
out (``keep_out = "wheels"``: and every wheel's contact point; ``"body"``: and every link of
the robot's drawing), with a clearance; the verifier checks the re-simulated trace on a dense
grid. A phase with momentum among obstacles repeats one rest-to-rest cycle; it is solved
first without keep-out rows and kept if its re-simulated footprint keeps the clearance,
else solved again with the rows at every collocation point of every cycle
(:func:`snakeplan.planning.phases._clear_or_kept_out`).

A sequential plan that stands is re-simulated in one piece and its last phase re-aimed by
the whole plan's miss (:func:`snakeplan.planning.strategy._closed`).

Joint refinement (``refine = True``, the default): the strategies solve the phases one after
another, each with its leg fixed; a plan of two or more phases is then refined in one NLP
(:mod:`snakeplan.ocp.multiphase`) in which only the composition of the legs must equal the
goal, so displacement is traded between the phases for the least total effort, and a phase's
cycles are removed while the others can take up its motion (fewer cycles first, then less
effort). A refinement is kept only if it re-simulates to the goal and to the phases' families
as the sequential plan was required to; otherwise the sequential plan stands. Fewer cycles
are tried for at most REFINE_MAX_SECONDS, and a plan of more than REFINE_MAX_PHASES phases is
not refined.

The package, one concept per module (each imports only those listed above it):

``problem``
    :class:`PlanProblem`, the plan's families, strategies and keep-out choices,
    :func:`load_plan_problem`;
``result``
    what a plan is: its phases (:class:`PlanPhase`) and the result (:class:`Plan`), re-simulated
    in one piece;
``corridor``
    the corridor around the obstacles on the straight line (OMPL);
``guesses``
    the curves a phase's NLP starts from (at rest at the junction, reversed, shrunk, the
    traced kinematic polygons);
``phases``
    one phase: its NLPs (steady, or one cycle repeated), the attempts and their corrections,
    the keep-out rows among obstacles;
``store``
    the gait libraries on disk;
``library``
    the gait library (:func:`gait_library`) and the steady reference phases
    (:func:`steady_reference`), cached in memory and on disk;
``search``
    the cycle search: the fewest cycles, and their family, of the phase for one leg;
``refinement``
    the joint refinement of all phases in one NLP;
``strategy``
    :func:`plan`: the strategies, the legs solved one after another, the refinement or the
    closing re-aim;
``files``
    the plan file (:func:`plan_to_dict`, :func:`save_plan`).
"""

from .files import plan_problem_to_dict, plan_to_dict, save_plan
from .library import gait_library, steady_reference
from .problem import (
    KEEP_OUT,
    PLAN_FAMILIES,
    STRATEGIES,
    PlanProblem,
    load_plan_problem,
)
from .result import Plan, PlanPhase
from .strategy import plan

__all__ = ["KEEP_OUT", "PLAN_FAMILIES", "STRATEGIES", "Plan", "PlanPhase", "PlanProblem", "gait_library",
           "load_plan_problem", "plan", "plan_problem_to_dict", "plan_to_dict", "save_plan", "steady_reference"]
