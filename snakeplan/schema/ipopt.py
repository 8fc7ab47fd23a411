"""The IPOPT options a problem file (or ``--set solver.ipopt.NAME=VALUE``) may set.

A problem file is untrusted input, and IPOPT's options are not all harmless numbers:
``hsllib`` and ``pardisolib`` name a shared library IPOPT loads (its constructor runs),
``output_file`` names a file IPOPT truncates and writes, ``option_file_name`` a file it reads,
``linear_solver = "ma27"`` makes it look for an HSL library. So the ``[solver] ipopt`` table
is checked against one allowlist, :data:`OPTIONS`: tolerances, iteration and time limits,
barrier, scaling, initialization, warm-start, line-search, linear-solver and Hessian
settings, each with its type and range (or its allowed values). None of them names a file, a
library or a callback. Anything else is an :class:`~snakeplan.errors.InputError` naming the key
``solver.ipopt.NAME`` and the reason. Trusted Python code that needs another option passes it
through ``Problem.unchecked_ipopt``, which is never read from or written to a file.

The linear solvers listed are those this CasADi build ships and that solve a small NLP here
(``mumps`` and ``spral`` in PyPI casadi 3.x); ``pardiso`` crashes the process in this build
(segmentation fault, measured with casadi 3.8.2) and the HSL ones are absent.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from ..errors import did_you_mean, input_error, shown

#: Most IPOPT iterations (max_iter, acceptable_iter, ...) a file may ask for: IPOPT's own
#: default is 3000 and the named problems converge in a few hundred; the time limits below
#: bound the cost of an iteration.
MAX_IPOPT_ITER = 100_000
#: Most L-BFGS history pairs: each pair is two vectors of the NLP's size, and at snakeplan's
#: largest NLP (~1.2 million variables) 100 pairs are ~2 GB.
MAX_LBFGS_HISTORY = 100
#: Most extra MUMPS workspace (percent of its estimate): 1e9 % makes MUMPS fail to allocate
#: (Error_In_Step_Computation); 10 000 % is ten times IPOPT's default.
MAX_MUMPS_MEM_PERCENT = 10_000
#: IPOPT's own "off" value of its time limits (s); a larger number means the same.
MAX_SECONDS = 1e20

_HATCH = ("a problem file may not choose code, libraries or paths (trusted Python code can pass it in "
          "Problem.unchecked_ipopt)")


@dataclass(frozen=True)
class Option:
    """One allowed IPOPT option.

    The constructor takes the attributes below, in this order; the helpers of this module
    (``_pos``, ``_frac``, ``_flag``, ...) build the common kinds.

    Attributes
    ----------
    kind : str
        ``"real"`` (a finite number), ``"int"`` or ``"choice"`` (a string among ``choices``;
        ``yes``/``no`` options also take TOML booleans).
    doc : str
        What the option does, in one line.
    low, high : float or None
        Range of a number (None: unbounded on that side, still finite).
    open_low, open_high : bool
        Whether ``low`` / ``high`` themselves are excluded.
    choices : tuple of str
        Allowed values of a choice.
    """

    kind: str
    doc: str
    low: float | None = None
    high: float | None = None
    open_low: bool = False
    open_high: bool = False
    choices: tuple[str, ...] = ()

    def describe(self) -> str:
        """Return the type and range as text: ``a number in (0, 1]``, ``one of yes, no``.

        A yes/no choice adds ``(or true, false)``; an unbounded end shows as ``-inf`` / ``inf``
        with an open bracket.

        Returns
        -------
        str
            The text messages and :func:`markdown_table` show.
        """
        if self.kind == "choice":
            return "one of " + ", ".join(self.choices) + (" (or true, false)" if self.choices == _YES_NO else "")
        what = "an integer" if self.kind == "int" else "a number"
        if self.low is None and self.high is None:
            return f"{what} (finite)"
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        left = "(" if self.open_low or self.low is None else "["
        right = ")" if self.open_high or self.high is None else "]"
        return f"{what} in {left}{lo}, {hi}{right}"

    def check(self, value, source, key):
        """Return ``value`` as IPOPT takes it (float, int or str), else raise an InputError naming ``key``.

        A choice must be one of :attr:`choices` (a TOML boolean becomes ``"yes"`` / ``"no"``
        for a yes/no option); an int option takes an int or a float with a whole value; a real
        option takes a finite int or float. A bool is not a number. Numbers must lie in the
        range :attr:`low`, :attr:`high` (ends excluded as :attr:`open_low`, :attr:`open_high`
        say).

        Parameters
        ----------
        value : object
            The untrusted value.
        source : str or path-like
            The file (or ``--set``) the value came from, for the message; ``""`` for none.
        key : str
            The key in the message, ``solver.ipopt.NAME``.

        Returns
        -------
        float, int or str
            The value: a float for a real option, an int for an int option, a str for a
            choice.

        Raises
        ------
        InputError
            ``SOURCE: key KEY: must be DESCRIPTION, got VALUE`` (:meth:`describe`) for a wrong
            type, a value out of range or an unknown choice.
        """
        bad = input_error(source, key, f"must be {self.describe()}, got {shown(value)}")
        if self.kind == "choice":
            if isinstance(value, bool) and self.choices == _YES_NO:
                return "yes" if value else "no"  # TOML's true/false for IPOPT's yes/no
            if not isinstance(value, str) or value not in self.choices:
                raise bad
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad
        if self.kind == "int":
            if isinstance(value, float):
                if not value.is_integer():
                    raise bad
                value = int(value)
        else:
            try:
                value = float(value)
            except OverflowError:  # an integer beyond the float range
                raise bad from None
            if not math.isfinite(value):
                raise bad
        if self.low is not None and (value < self.low or (self.open_low and value == self.low)):
            raise bad
        if self.high is not None and (value > self.high or (self.open_high and value == self.high)):
            raise bad
        return value


_YES_NO = ("yes", "no")


def _real(doc, low=None, high=None, open_low=False, open_high=False) -> Option:
    return Option("real", doc, low, high, open_low, open_high)


def _pos(doc) -> Option:
    """Return a real option > 0."""
    return Option("real", doc, 0.0, None, open_low=True)


def _nonneg(doc) -> Option:
    """Return a real option >= 0."""
    return Option("real", doc, 0.0)


def _frac(doc) -> Option:
    """Return a real option in (0, 0.5] (IPOPT's bound_frac family)."""
    return Option("real", doc, 0.0, 0.5, open_low=True)


def _int(doc, low, high) -> Option:
    return Option("int", doc, low, high)


def _choice(doc, *choices) -> Option:
    return Option("choice", doc, choices=tuple(choices))


def _flag(doc) -> Option:
    return Option("choice", doc, choices=_YES_NO)


#: Every IPOPT option a problem file may set, by name (grouped as IPOPT's documentation).
OPTIONS: dict[str, Option] = {
    # termination
    "tol": _pos("desired convergence tolerance of the scaled NLP error"),
    "max_iter": _int("most iterations", 0, MAX_IPOPT_ITER),
    "max_wall_time": _real("wall-clock time limit (s)", 0.0, MAX_SECONDS, open_low=True),
    "max_cpu_time": _real("CPU time limit (s)", 0.0, MAX_SECONDS, open_low=True),
    "dual_inf_tol": _pos("absolute tolerance on the dual infeasibility"),
    "constr_viol_tol": _pos("absolute tolerance on the constraint violation"),
    "compl_inf_tol": _pos("absolute tolerance on the complementarity"),
    "acceptable_tol": _pos("'acceptable' convergence tolerance of the scaled NLP error"),
    "acceptable_iter": _int("consecutive 'acceptable' iterations before stopping there", 0, MAX_IPOPT_ITER),
    "acceptable_dual_inf_tol": _pos("'acceptable' threshold of the dual infeasibility"),
    "acceptable_constr_viol_tol": _pos("'acceptable' threshold of the constraint violation"),
    "acceptable_compl_inf_tol": _pos("'acceptable' threshold of the complementarity"),
    "acceptable_obj_change_tol": _nonneg("'acceptable' threshold of the relative objective change"),
    "diverging_iterates_tol": _pos("primal iterates above this count as diverging"),
    "mu_target": _nonneg("target value of the barrier parameter (0: an ordinary optimum)"),
    "s_max": _pos("scaling threshold of the NLP error"),
    # output (to the terminal only)
    "print_level": _int("verbosity of IPOPT's console output", 0, 12),
    "sb": _flag("'yes' suppresses IPOPT's banner"),
    "print_frequency_iter": _int("print every this many iterations", 1, MAX_IPOPT_ITER),
    "print_frequency_time": _nonneg("print at most every this many seconds"),
    "print_user_options": _flag("print the options set"),
    "print_timing_statistics": _flag("print the time spent in each part"),
    "print_info_string": _flag("print the per-iteration info string"),
    "inf_pr_output": _choice("which constraint violation the iteration output shows", "original", "internal"),
    # barrier parameter
    "mu_strategy": _choice("update strategy of the barrier parameter", "monotone", "adaptive"),
    "mu_oracle": _choice("oracle of the adaptive barrier update", "probing", "loqo", "quality-function"),
    "fixed_mu_oracle": _choice("oracle when the adaptive strategy switches to fixed mode", "probing", "loqo",
                               "quality-function", "average_compl"),
    "mu_init": _pos("initial barrier parameter"),
    "mu_max": _pos("largest barrier parameter of the adaptive strategy"),
    "mu_max_fact": _pos("factor of the initial bound on the adaptive barrier parameter"),
    "mu_min": _pos("smallest barrier parameter of the adaptive strategy"),
    "adaptive_mu_globalization": _choice("globalization of the adaptive strategy", "kkt-error",
                                         "obj-constr-filter", "never-monotone-mode"),
    "mu_linear_decrease_factor": _real("linear decrease factor of the monotone barrier update", 0.0, 1.0,
                                       open_low=True, open_high=True),
    "mu_superlinear_decrease_power": _real("superlinear decrease power of the monotone barrier update", 1.0, 2.0,
                                           open_low=True, open_high=True),
    "barrier_tol_factor": _pos("factor of mu in the barrier subproblem's stopping test"),
    "mu_allow_fast_monotone_decrease": _flag("allow skipping barrier subproblems in monotone mode"),
    "tau_min": _real("lower bound of the fraction-to-the-boundary parameter", 0.0, 1.0, open_low=True,
                     open_high=True),
    # NLP and scaling (the user-scaling and HSL equilibration methods are not available)
    "nlp_scaling_method": _choice("scaling of the NLP", "none", "gradient-based"),
    "nlp_scaling_max_gradient": _pos("gradient-based scaling: largest gradient after scaling"),
    "nlp_scaling_min_value": _nonneg("gradient-based scaling: smallest scaling factor"),
    "obj_scaling_factor": _real("factor of the objective (negative: maximize)"),
    "bound_relax_factor": _nonneg("relative relaxation of the variable and constraint bounds"),
    "honor_original_bounds": _flag("project the final point back into the original bounds"),
    "fixed_variable_treatment": _choice("how variables with equal bounds are handled", "make_parameter",
                                        "make_parameter_nodual", "make_constraint", "relax_bounds"),
    "check_derivatives_for_naninf": _flag("check the derivatives for NaN and Inf (slower)"),
    "kappa_d": _nonneg("weight of the linear damping term on one-sided bounds"),
    # initialization
    "bound_push": _pos("least absolute distance of the initial point from its bounds"),
    "bound_frac": _frac("least relative distance of the initial point from its bounds"),
    "slack_bound_push": _pos("least absolute distance of the initial slacks from their bounds"),
    "slack_bound_frac": _frac("least relative distance of the initial slacks from their bounds"),
    "constr_mult_init_max": _nonneg("largest initial constraint multiplier (larger ones are set to 0)"),
    "bound_mult_init_val": _pos("initial value of the bound multipliers"),
    "bound_mult_init_method": _choice("initialization of the bound multipliers", "constant", "mu-based"),
    "least_square_init_primal": _flag("least-squares initial primal point"),
    "least_square_init_duals": _flag("least-squares initial multipliers"),
    # warm start (warm_start_entire_iterate and warm_start_same_structure need callbacks or an
    # IPOPT instance CasADi does not keep: refused)
    "warm_start_init_point": _flag("start from the given primal and dual point"),
    "warm_start_bound_push": _pos("bound_push of a warm start"),
    "warm_start_bound_frac": _frac("bound_frac of a warm start"),
    "warm_start_slack_bound_push": _pos("slack_bound_push of a warm start"),
    "warm_start_slack_bound_frac": _frac("slack_bound_frac of a warm start"),
    "warm_start_mult_bound_push": _pos("least distance of the initial bound multipliers from 0"),
    "warm_start_mult_init_max": _real("largest initial multiplier of a warm start"),
    # line search and restoration
    "alpha_for_y": _choice("step size of the constraint multipliers", "primal", "bound-mult", "min", "max",
                           "full", "min-dual-infeas", "safer-min-dual-infeas", "primal-and-full",
                           "dual-and-full"),
    "alpha_for_y_tol": _nonneg("threshold of the 'full' step of alpha_for_y"),
    "max_soc": _int("most second-order correction steps", 0, 1000),
    "watchdog_shortened_iter_trigger": _int("shortened steps that trigger the watchdog (0: off)", 0, MAX_IPOPT_ITER),
    "watchdog_trial_iter_max": _int("most watchdog trial iterations", 1, MAX_IPOPT_ITER),
    "accept_every_trial_step": _flag("take every trial step (no line search)"),
    "recalc_y": _flag("recompute the multipliers by least squares"),
    "recalc_y_feas_tol": _pos("feasibility threshold of recalc_y"),
    "expect_infeasible_problem": _flag("detect infeasibility early"),
    "start_with_resto": _flag("start in the restoration phase"),
    "required_infeasibility_reduction": _real("infeasibility reduction the restoration phase must reach", 0.0, 1.0,
                                              open_high=True),
    "max_resto_iter": _int("most successive restoration iterations", 0, MAX_IPOPT_ITER),
    "soft_resto_pderror_reduction_factor": _nonneg("error reduction of a soft restoration step"),
    # linear solver (only those this CasADi build ships; see the module docstring)
    "linear_solver": _choice("linear solver of the KKT systems", "mumps", "spral"),
    "linear_system_scaling": _choice("scaling of the KKT systems (HSL's mc19 is not available)", "none",
                                     "slack-based"),
    "linear_scaling_on_demand": _flag("scale the KKT systems only when needed"),
    "max_refinement_steps": _int("most iterative refinement steps of a KKT solve", 0, 1000),
    "min_refinement_steps": _int("fewest iterative refinement steps of a KKT solve", 0, 1000),
    "neg_curv_test_tol": _nonneg("tolerance of the inertia test's negative curvature"),
    "mumps_mem_percent": _int("extra MUMPS workspace, percent of its estimate", 0, MAX_MUMPS_MEM_PERCENT),
    "mumps_pivtol": _real("MUMPS pivot tolerance", 0.0, 1.0),
    "mumps_pivtolmax": _real("largest MUMPS pivot tolerance", 0.0, 1.0),
    "spral_order": _choice("SPRAL ordering", "metis", "matching"),
    "spral_scaling": _choice("SPRAL scaling", "none", "mc64", "auction", "matching", "ruiz"),
    # Hessian
    "hessian_approximation": _choice("exact Hessian or L-BFGS", "exact", "limited-memory"),
    "limited_memory_max_history": _int("L-BFGS history pairs", 0, MAX_LBFGS_HISTORY),
    "limited_memory_update_type": _choice("quasi-Newton update", "bfgs", "sr1"),
    "limited_memory_initialization": _choice("initial L-BFGS matrix", "scalar1", "scalar2", "scalar3", "scalar4",
                                             "constant"),
    "limited_memory_init_val": _pos("value of the 'constant' initial L-BFGS matrix"),
    "limited_memory_max_skipping": _int("most successive skipped L-BFGS updates", 1, 1000),
    "limited_memory_special_for_resto": _flag("a special L-BFGS update in the restoration phase"),
}

#: Pairs (low option, its IPOPT default, high option, its IPOPT default) IPOPT requires in
#: order; it would refuse them only when the solve starts (Invalid_Option).
ORDERED = (("min_refinement_steps", 1, "max_refinement_steps", 10), ("mumps_pivtol", 1e-6, "mumps_pivtolmax", 0.1))

#: Options refused with a reason of their own (an exact name, or a name prefix ending in "_").
REFUSED = {
    "hsllib": "names a shared library IPOPT loads (its code runs)",
    "pardisolib": "names a shared library IPOPT loads (its code runs)",
    "output_file": "names a file IPOPT truncates and writes",
    "option_file_name": "names a file IPOPT reads its options from",
    "file_print_level": "sets the output of output_file, which a problem file may not name",
    "file_append": "sets the output of output_file, which a problem file may not name",
    "print_options_documentation": "prints IPOPT's whole option documentation",
    "print_options_mode": "sets print_options_documentation, which a problem file may not ask for",
    "print_advanced_options": "sets print_options_documentation, which a problem file may not ask for",
    "warm_start_entire_iterate": "needs the complete iterate from a callback snakeplan does not provide",
    "warm_start_same_structure": "reuses an IPOPT instance CasADi does not keep (IPOPT fails)",
    "skip_finalize_solution_call": "hides the solution from CasADi (a zero result reported as a success)",
    "jacobian_approximation": "replaces CasADi's exact derivatives",
    "derivative_test_": "runs IPOPT's derivative checker (dense, slow, prints every entry)",
    "derivative_test": "runs IPOPT's derivative checker (dense, slow, prints every entry)",
    "point_perturbation_radius": "belongs to IPOPT's derivative checker",
    "findiff_perturbation": "belongs to IPOPT's finite-difference derivatives",
    "ma27_": "an option of an HSL linear solver, which this build does not ship (it would load a library)",
    "ma57_": "an option of an HSL linear solver, which this build does not ship (it would load a library)",
    "ma77_": "an option of an HSL linear solver, which this build does not ship (it would load a library)",
    "ma86_": "an option of an HSL linear solver, which this build does not ship (it would load a library)",
    "ma97_": "an option of an HSL linear solver, which this build does not ship (it would load a library)",
    "pardiso_": "an option of Pardiso, which crashes this build (it would load a library)",
    "wsmp_": "an option of WSMP, which this build does not ship (it would load a library)",
}

#: Values refused with a reason of their own, by option.
REFUSED_VALUES = {
    "linear_solver": {**{s: "an HSL solver, which this build does not ship (IPOPT would load a library for it)"
                         for s in ("ma27", "ma57", "ma77", "ma86", "ma97")},
                      "pardiso": "crashes this build (IPOPT would load a library for it)",
                      "pardisomkl": "not in this build (IPOPT would load a library for it)",
                      "wsmp": "not in this build (IPOPT would load a library for it)",
                      "custom": "needs a linear solver object from C++"},
    "nlp_scaling_method": {"equilibration-based": "needs HSL's MC19, which this build does not ship",
                           "user-scaling": "needs scaling callbacks snakeplan does not provide"},
    "linear_system_scaling": {"mc19": "needs HSL's MC19, which this build does not ship"},
}


def _shown(name: str) -> str:
    """Return an option name as it appears in a message: bare if plain, else quoted (one line)."""
    plain = name.replace("_", "").replace("-", "").isalnum() and name.isascii() and len(name) <= 60
    return name if plain else shown(name, 60)


def _refusal(name: str) -> str | None:
    if name in REFUSED:
        return REFUSED[name]
    return next((why for p, why in REFUSED.items() if p.endswith("_") and name.startswith(p)), None)


def check_ipopt_options(options, source="") -> dict:
    """Return a validated copy of the IPOPT options of a problem (its ``[solver] ipopt`` table).

    The names are checked first, so that a refused option (``hsllib``) is reported even when
    a bad value comes before it: every name must be a string, not refused (:data:`REFUSED`)
    and allowed (:data:`OPTIONS`). Then every value is checked by its option
    (:meth:`Option.check`, values of :data:`REFUSED_VALUES` with their own reason), and the
    pairs of :data:`ORDERED` must be in order (an unset one at IPOPT's default).

    Parameters
    ----------
    options : mapping or None
        Option name -> value.
    source : str
        The file (or ``--set``) the options came from, for messages.

    Returns
    -------
    dict
        The options, each value as IPOPT takes it: floats for real options, ints for integer
        options, ``"yes"``/``"no"`` for flags given as booleans.

    Raises
    ------
    InputError
        ``SOURCE: key solver.ipopt.NAME: REASON`` for a refused or unknown option (with the
        closest allowed name and the list of allowed ones), a wrong type or a value out of range,
        or a pair of :data:`ORDERED` out of order; ``SOURCE: key solver.ipopt: REASON`` when
        ``options`` is not a mapping or a name is not a string.
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise input_error(source, "solver.ipopt", f"must be a table of IPOPT options, got {shown(options)}")
    # names first: a refused option (hsllib) is reported even when a bad value comes before it
    for name in options:
        if not isinstance(name, str):
            raise input_error(source, "solver.ipopt", f"option names must be strings, got {shown(name)}")
        key = f"solver.ipopt.{_shown(name)}"
        why = _refusal(name)
        if why is not None:
            raise input_error(source, key, f"refused: {why}; {_HATCH}")
        if name not in OPTIONS:
            raise input_error(source, key, f"not an IPOPT option snakeplan allows{did_you_mean(name, OPTIONS)}; "
                                           f"allowed: {', '.join(sorted(OPTIONS))}")
    out = {}
    for name, value in options.items():
        key, option = f"solver.ipopt.{name}", OPTIONS[name]
        if isinstance(value, str) and value in REFUSED_VALUES.get(name, {}):
            raise input_error(source, key, f"refused value {shown(value)}: {REFUSED_VALUES[name][value]}; allowed: "
                                           f"{', '.join(option.choices)}")
        out[name] = option.check(value, source, key)
    for low, low_default, high, high_default in ORDERED:
        if (low in out or high in out) and out.get(low, low_default) > out.get(high, high_default):
            raise input_error(source, f"solver.ipopt.{low if low in out else high}",
                              f"{low} ({out.get(low, low_default):g}) must be <= {high} ({out.get(high, high_default):g})")
    return out


def markdown_table() -> str:
    """Return the allowed options as a Markdown table.

    ``problems/README.md`` includes it verbatim; a test keeps the two equal. One row per
    option of :data:`OPTIONS`, in its order: the name, :meth:`Option.describe` and
    :attr:`Option.doc`.

    Returns
    -------
    str
        The table, ending with a newline.
    """
    lines = ["| option | value | meaning |", "| --- | --- | --- |"]
    for name, option in OPTIONS.items():
        lines.append(f"| `{name}` | {option.describe()} | {option.doc} |")
    return "\n".join(lines) + "\n"
