"""snakeplan: gait planning for mixed non-holonomic locomoting robots.

The public API::

    import snakeplan as sp
    board = sp.systems.variable_inertia_snakeboard(L=0.5)
    motion = sp.evaluate(board, sp.gaits.table1("kinodynamic-1"), cycles=3)
    print(motion.displacement, motion.family)

The names below are imported when first used (PEP 562), so that ``import snakeplan`` and the
command line start without loading CasADi or SciPy, and an interrupt while they load is
already the command's to handle.
"""

from __future__ import annotations

import importlib
import importlib.util

from ._version import __version__

#: Public name -> the module that defines it (a submodule itself where the module is None).
_EXPORTS = {
    "analysis": None, "gaits": None, "lie": None, "systems": None,
    "GaitNotClosedError": "errors", "InputError": "errors", "IntegrationError": "errors",
    "SingularConfigurationError": "errors", "SnakeplanError": "errors", "OptimumError": "errors",
    "ExpressionGait": "gaits", "FourierGait": "gaits", "Gait": "gaits", "HermiteGait": "gaits",
    "PiecewiseCubicGait": "gaits", "SplineGait": "gaits",
    "Body": "mechanics", "Link": "mechanics", "MixedSystem": "mechanics", "PlanarRobot": "mechanics",
    "ReducedDynamics": "mechanics", "Wheel": "mechanics",
    "Limits": "ocp", "Objective": "ocp", "Problem": "ocp", "solve": "ocp",
    "load_problem": "problems",
    "Displacement": "simulate", "FamilyTolerances": "simulate", "Motion": "simulate", "classify": "simulate",
    "evaluate": "simulate",
    "Solution": "solution",
    "verify": "verification", "VerificationReport": "verification", "VerifyTolerances": "verification",
    "plan": "planning", "Plan": "planning", "PlanProblem": "planning", "load_plan_problem": "planning",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str):
    """Import a public name (or any submodule) on first use, PEP 562."""
    if name not in _EXPORTS:
        # any submodule, loaded on first use: sp.ocp, sp.planning, ...
        if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
            value = importlib.import_module(f".{name}", __name__)
            globals()[name] = value
            return value
        raise AttributeError(f"module 'snakeplan' has no attribute {name!r}")
    module = _EXPORTS[name]
    value = (importlib.import_module(f".{name}", __name__) if module is None
             else getattr(importlib.import_module(f".{module}", __name__), name))
    globals()[name] = value  # once imported, an ordinary attribute
    return value


def __dir__():
    """Return the module's names, those not imported yet included."""
    return sorted(set(globals()) | set(_EXPORTS))
