"""A mechanical system on SE(2) x M: reduced Lagrangian blocks, reduced constraints, kind.

:class:`MixedSystem` is the general case of the paper's classification (mixed systems
"supersede" the others): it holds the blocks of eq. (1) and eq. (2) as CasADi expressions
of the base variables, decides the system's kind from the constraints, and reduces once,
on demand, to :class:`~snakeplan.mechanics.reduction.ReducedDynamics`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from functools import cached_property

import casadi as ca
import numpy as np

from ..errors import InputError

#: Seed for the generic points at which ranks are measured (reproducible kinds).
_RANK_SEED = 20061

#: Relative singular-value threshold below which a constraint row is dependent.
RANK_RTOL = 1e-9


class MixedSystem:
    """A robot whose fiber is SE(2) and whose base is ``m``-dimensional.

    It holds the blocks of eq. (1) (the locked inertia I, IA, m~) and eq. (2) (omega_xi,
    omega_r) as CasADi expressions of the base r, decides its kind from the generic rank of
    omega_xi, and reduces once, on demand (:attr:`reduced`).

    Parameters
    ----------
    name : str
        Registry name, e.g. ``"variable_inertia_snakeboard"``.
    base_names : sequence of str
        Names of the base variables (length m).
    blocks : callable or mapping
        Either a callable ``r -> dict`` or a dict of CasADi SX expressions in ``r`` with keys
        ``I`` (3, 3), ``IA`` (3, m), ``m_tilde`` (m, m), ``omega_xi`` (k, 3), ``omega_r`` (k, m).
    r : casadi.SX, optional
        The base symbol the expressions in ``blocks`` use (required when ``blocks`` is a dict).
    params : mapping, optional
        The physical parameters the system was built with (recorded in results).
    robot : PlanarRobot, optional
        The planar description, when the system came from the builder; gives the full model
        and the drawing geometry.
    base_bounds : sequence of (float, float), optional
        The box in which to look for singular configurations (rad); default (-pi, pi) each.
    description : str
        One line for listings.

    Attributes
    ----------
    name, description : str
        As given.
    base_names : tuple of str
        Names of the base variables.
    params : dict of str to float
        The physical parameters.
    robot : PlanarRobot or None
        The planar description, if any.
    r : (m, 1) casadi.SX
        The base symbol of the blocks (a new symbol when ``blocks`` is a callable).
    blocks : dict of str to casadi.SX
        ``I``, ``IA``, ``m_tilde``, ``omega_xi``, ``omega_r``, shapes as above.
    base_bounds : tuple of (float, float)
        The base box (rad).

    Raises
    ------
    InputError
        When there is no base variable, ``blocks`` is a dict without ``r``, a block has the
        wrong shape, or there are more than 3 constraint rows.
    """

    def __init__(
        self,
        name: str,
        base_names: Sequence[str],
        blocks: Callable | Mapping,
        r: ca.SX | None = None,
        *,
        params: Mapping[str, float] | None = None,
        robot=None,
        base_bounds=None,
        description: str = "",
    ):
        self.name = name
        self.base_names = tuple(base_names)
        self.params = dict(params or {})
        self.robot = robot
        self.description = description
        m = len(self.base_names)
        if m < 1:
            raise InputError("a system needs at least one base variable")
        if callable(blocks):
            r = ca.SX.sym("r", m)
            blocks = blocks(r)
        elif r is None:
            raise InputError("blocks given as expressions need the base symbol r")
        self.r = r
        self.blocks = {key: ca.SX(blocks[key]) for key in ("I", "IA", "m_tilde", "omega_xi", "omega_r")}
        self._check_shapes(m)
        self.base_bounds = tuple(base_bounds or [(-np.pi, np.pi)] * m)
        self._blocks_fn = ca.Function(
            "blocks", [self.r], [self.blocks[k] for k in ("I", "IA", "m_tilde", "omega_xi", "omega_r")],
            ["r"], ["I", "IA", "m_tilde", "omega_xi", "omega_r"],
        )

    def _check_shapes(self, m):
        b = self.blocks
        k = b["omega_xi"].shape[0]
        expected = {"I": (3, 3), "IA": (3, m), "m_tilde": (m, m), "omega_xi": (k, 3), "omega_r": (k, m)}
        for key, shape in expected.items():
            if b[key].shape != shape:
                raise InputError(f"block {key} must have shape {shape}, got {b[key].shape}")
        if k > 3:
            raise InputError(f"at most 3 independent constraints act on SE(2), got {k} rows")

    # -- structure ------------------------------------------------------------------------
    @property
    def m(self) -> int:
        """Dimension of the base space.

        One base coordinate per name in :attr:`base_names`.

        Returns
        -------
        int
            The number of base variables m.
        """
        return len(self.base_names)

    def blocks_at(self, r) -> dict:
        """Return the numeric blocks at a base point ``r``; values are numpy arrays.

        The blocks of eq. (1) and eq. (2), evaluated by one call of a CasADi Function of r.

        Parameters
        ----------
        r : (m,) array_like
            The base point (rad or m).

        Returns
        -------
        dict of str to ndarray
            ``I`` (3, 3), ``IA`` (3, m), ``m_tilde`` (m, m), ``omega_xi`` (k, 3),
            ``omega_r`` (k, m).
        """
        out = self._blocks_fn(r=np.asarray(r, dtype=float))
        return {k: np.array(v.full()) for k, v in out.items()}

    def generic_points(self, count: int = 7) -> np.ndarray:
        """Return seeded pseudo-random base points in the middle of the base box, shape (count, m).

        The points are uniform in the middle 60% of each interval of :attr:`base_bounds`, from a
        fixed seed, so that ranks measured at them (and the kind) are reproducible.

        Parameters
        ----------
        count : int
            Number of points.

        Returns
        -------
        (count, m) ndarray
            The base points (rad or m).
        """
        rng = np.random.default_rng(_RANK_SEED)
        lo = np.array([b[0] for b in self.base_bounds])
        hi = np.array([b[1] for b in self.base_bounds])
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        return mid + 0.6 * half * rng.uniform(-1.0, 1.0, size=(count, self.m))

    @cached_property
    def k(self) -> int:
        """Number of independent non-holonomic constraints (generic rank of omega_xi).

        The largest rank of omega_xi over :meth:`generic_points`, singular values counted above
        :data:`RANK_RTOL` times the largest one.

        Returns
        -------
        int
            The generic rank k, 0 to 3.

        Raises
        ------
        InputError
            When the constraint rows have a lower rank than their number at generic
            configurations (dependent rows).
        """
        rows = self.blocks["omega_xi"].shape[0]
        if rows == 0:
            return 0
        ranks = []
        for r in self.generic_points():
            w = self.blocks_at(r)["omega_xi"]
            s = np.linalg.svd(w, compute_uv=False)
            ranks.append(int(np.sum(s > RANK_RTOL * max(s[0], 1e-300))))
        k = max(ranks)
        if k < rows:
            raise InputError(
                f"system {self.name!r}: the {rows} constraint rows have rank {k} at generic "
                "configurations; remove the dependent rows"
            )
        return k

    @property
    def n_momenta(self) -> int:
        """Number of generalized momentum variables, l - k (l = 3 for SE(2)).

        The number n_p of components of p and rho in :attr:`reduced`.

        Returns
        -------
        int
            3 - k.
        """
        return 3 - self.k

    @property
    def kind(self) -> str:
        """The paper's classification: purely mechanical, principally kinematic or mixed.

        Mixed systems "supersede" the others: every kind is reduced the same way.

        Returns
        -------
        str
            ``"purely mechanical"`` (k = 0), ``"principally kinematic"`` (k = 3) or
            ``"mixed (l - k = N)"`` with N = :attr:`n_momenta`.

        Raises
        ------
        InputError
            As :attr:`k`.
        """
        if self.k == 0:
            return "purely mechanical"
        if self.k == 3:
            return "principally kinematic"
        return f"mixed (l - k = {self.n_momenta})"

    @cached_property
    def reduced(self):
        """The reduced equations (derived once, symbolically).

        Derived on first access and kept.

        Returns
        -------
        ReducedDynamics
            The reduced equations of motion of this system.
        """
        from .reduction import ReducedDynamics

        return ReducedDynamics(self)

    def reduce(self):
        """Return :attr:`reduced`, for the ``system.reduce()`` reading of the design.

        The reduction runs once; every call returns the same object.

        Returns
        -------
        ReducedDynamics
            The reduced equations of motion of this system.
        """
        return self.reduced

    @cached_property
    def full_model(self):
        """The unreduced model in coordinates, or None when the system has no planar robot.

        Derived on first access and kept.

        Returns
        -------
        FullModel or None
            The Lagrange-d'Alembert model in q = (x, y, theta, r), the independent reference of
            the reduction.
        """
        return None if self.robot is None else self.robot.full_model()

    @property
    def has_full_model(self) -> bool:
        """Whether the system has the unreduced model (it came from a planar robot).

        True exactly when :attr:`full_model` is not None; cheap, it builds nothing.

        Returns
        -------
        bool
            Whether :attr:`robot` is set.
        """
        return self.robot is not None

    def __repr__(self) -> str:
        """Return the name, parameters, kind and base names on one line."""
        params = ", ".join(f"{k}={v:g}" for k, v in self.params.items())
        return f"<MixedSystem {self.name}({params}): {self.kind}, base {self.base_names}>"
