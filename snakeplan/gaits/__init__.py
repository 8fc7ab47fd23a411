"""Gaits: closed curves r(t) in the base space over one period, with rdot and rddot.

Three forms share one interface (:class:`Gait`):

* :class:`ExpressionGait` -- closed-form expressions in the paper's notation, parsed safely;
* :class:`FourierGait` -- a truncated Fourier series;
* :class:`SplineGait` -- the periodic cubic spline through samples.

Each gait is a CasADi expression of time, so the simulator's integrator and the optimizer
read the same curve, and each is checked to close (r and rdot) when it is made. The paper's
Table 1 closed-form gaits are in :data:`TABLE1`, exactly as printed.

One module each, every one importing only from those before it in this list:

- :mod:`~snakeplan.gaits.base`: :class:`Gait`, the interface (r, rdot, rddot, sampling, the
  closure check) and :data:`CLOSURE_TOL`;
- :mod:`~snakeplan.gaits.expression`: :class:`ExpressionGait`;
- :mod:`~snakeplan.gaits.fourier`: :class:`FourierGait` (and its FFT fit of another gait);
- :mod:`~snakeplan.gaits.cubic`: :class:`PiecewiseCubicGait`, :class:`SplineGait`,
  :class:`HermiteGait` (the optimizer's base curve) and :func:`hermite_coefficients`;
- :mod:`~snakeplan.gaits.builtin`: the paper's Table 1 gaits, :data:`TABLE1`, :func:`table1`,
  and the built-in gaits by name, :func:`names` and :func:`get`.
"""

from .base import CLOSURE_TOL, Gait
from .builtin import TABLE1, get, names, table1
from .cubic import HermiteGait, PiecewiseCubicGait, SplineGait, hermite_coefficients
from .expression import ExpressionGait
from .fourier import FourierGait

__all__ = ["CLOSURE_TOL", "TABLE1", "ExpressionGait", "FourierGait", "Gait", "HermiteGait", "PiecewiseCubicGait",
           "SplineGait", "get", "hermite_coefficients", "names", "table1"]
