"""The planar builder: a robot as rigid bodies and wheels, from which both models follow.

A robot is described once, in its body frame (DESIGN §3: x along the body frame's first
axis), as

* bodies: mass (kg), rotational inertia about the body's own reference point (kg m^2),
  position p_b(r) (m) and orientation phi_b(r) (rad) relative to the body frame;
* wheels: contact point c_w(r) (m) and rolling direction angle psi_w(r) (rad); a wheel
  rolls along (cos psi_w, sin psi_w) and cannot slip sideways.

From it :meth:`PlanarRobot.reduced_blocks` computes the reduced Lagrangian's blocks
I(r), IA(r), m~(r) of eq. (1) and the Pfaffian blocks omega_xi(r), omega_r(r) of eq. (2),
and :meth:`PlanarRobot.full_model` builds the unreduced Lagrange-d'Alembert model in
coordinates q = (x, y, theta, r). Each quantity may be given as a callable of the base
vector ``r`` (a CasADi SX column) or, for data files, as a string expression in the base
names and the robot's parameters.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..errors import InputError
from ..expressions import parse_expression

#: 90-degree rotation; J p is the velocity of point p under a unit rotation rate.
_J = ca.DM([[0.0, -1.0], [1.0, 0.0]])

Geometry = Callable[[ca.SX], ca.SX] | str | float | Sequence


@dataclass(frozen=True)
class Body:
    """A rigid body of the robot.

    Its mass and rotational inertia enter the reduced Lagrangian's blocks I (the locked
    inertia), IA and m~ of eq. (1); its position and orientation relative to the body frame
    may depend on the base r.

    Attributes
    ----------
    name : str
        Label, used in drawings and messages.
    mass : float
        Mass (kg), >= 0.
    inertia : float
        Rotational inertia about the body's reference point (kg m^2), >= 0.
    position : callable or pair of str/float
        p_b(r): the reference point in the body frame (m), shape (2,). A callable takes the
        base r, an (m, 1) casadi.SX, and returns a (2, 1) expression; strings are expressions
        in the base names and the robot's parameters.
    orientation : callable or str or float
        phi_b(r): the body's angle relative to the body frame (rad); default 0.
    """

    name: str
    mass: float
    inertia: float
    position: Geometry
    orientation: Geometry = 0.0


@dataclass(frozen=True)
class Wheel:
    """A wheel (or wheel pair on one axle) that rolls without side slip.

    Each wheel adds one row to the Pfaffian constraints of eq. (2): the velocity of its contact
    point across the rolling direction (cos psi_w, sin psi_w) is zero.

    Attributes
    ----------
    name : str
        Label.
    contact : callable or pair of str/float
        c_w(r): the contact point in the body frame (m), shape (2,) (given as for
        :attr:`Body.position`).
    heading : callable or str or float
        psi_w(r): angle of the rolling direction in the body frame (rad); default 0.
    """

    name: str
    contact: Geometry
    heading: Geometry = 0.0


@dataclass(frozen=True)
class Link:
    """A segment drawn between two points of the robot (for pictures only).

    Links do not enter the dynamics.

    Attributes
    ----------
    start, end : callable or pair of str/float
        The segment's end points in the body frame (m), shape (2,) each (given as for
        :attr:`Body.position`).
    """

    start: Geometry
    end: Geometry


@dataclass
class PlanarRobot:
    """A planar robot made of bodies and wheels, with base variables ``base_names``.

    The sequences are stored as tuples. :meth:`reduced_blocks` gives the blocks of the
    reduced system (:class:`~snakeplan.mechanics.system.MixedSystem`), :meth:`full_model` the
    unreduced model, :meth:`drawing` the geometry for pictures.

    Attributes
    ----------
    base_names : tuple of str
        Names of the base (joint) variables, e.g. ``("alpha1", "alpha2")``.
    bodies : tuple of Body
        The rigid bodies (at least one; total mass > 0).
    wheels : tuple of Wheel
        The wheels, one constraint row each; default none.
    params : mapping of str to float
        Parameters that string expressions may use.
    links : tuple of Link
        Segments for drawing; they do not enter the dynamics.

    Raises
    ------
    InputError
        When there is no base variable, two base names are equal, there is no body, a mass or
        an inertia is negative (or NaN), or the total mass is not positive.
    """

    base_names: tuple[str, ...]
    bodies: tuple[Body, ...]
    wheels: tuple[Wheel, ...] = ()
    params: Mapping[str, float] = field(default_factory=dict)
    links: tuple[Link, ...] = ()

    def __post_init__(self):
        """Store the sequences as tuples and check the robot (see the class's Raises)."""
        self.base_names = tuple(self.base_names)
        self.bodies = tuple(self.bodies)
        self.wheels = tuple(self.wheels)
        self.links = tuple(self.links)
        if not self.base_names:
            raise InputError("a robot needs at least one base variable")
        if len(set(self.base_names)) != len(self.base_names):
            raise InputError(f"base names must be distinct, got {self.base_names}")
        if not self.bodies:
            raise InputError("a robot needs at least one body")
        for b in self.bodies:
            if not (float(b.mass) >= 0.0 and float(b.inertia) >= 0.0):
                raise InputError(f"body {b.name!r}: mass and inertia must be >= 0")
        if sum(float(b.mass) for b in self.bodies) <= 0.0:
            raise InputError("the robot's total mass must be positive")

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

    # -- geometry as CasADi expressions -------------------------------------------------
    def _names(self, r):
        names = {n: r[i] for i, n in enumerate(self.base_names)}
        names.update({k: float(v) for k, v in self.params.items()})
        return names

    def point(self, spec, r, what="point"):
        """Evaluate a 2-vector geometry spec at the symbolic base ``r``.

        A callable is called with ``r``; a pair holds two scalar specs (see :meth:`scalar`).

        Parameters
        ----------
        spec : callable or pair of str/float
            The geometry, e.g. a body's position or a wheel's contact point.
        r : (m, 1) casadi.SX
            Symbolic base variables.
        what : str
            How messages name the quantity.

        Returns
        -------
        (2, 1) casadi.SX
            The point in the body frame (m).

        Raises
        ------
        InputError
            When the spec is neither a callable nor a pair, its value does not have 2 components,
            or one of its expressions is refused (:func:`~snakeplan.expressions.parse_expression`).
        """
        if callable(spec):
            value = spec(r)
        else:
            if isinstance(spec, str) or len(spec) != 2:
                raise InputError(f"{what} must be a callable or a pair of expressions")
            value = [self.scalar(s, r, what) for s in spec]
        value = ca.vertcat(*value) if isinstance(value, (list, tuple)) else ca.SX(value)
        if value.shape != (2, 1):
            raise InputError(f"{what} must have 2 components, got shape {value.shape}")
        return value

    def scalar(self, spec, r, what="angle"):
        """Evaluate a scalar geometry spec at the symbolic base ``r``.

        A callable is called with ``r``; a string is parsed as an expression in the base names and
        the robot's parameters; anything else is taken as a number.

        Parameters
        ----------
        spec : callable or str or float
            The geometry, e.g. a body's orientation or a wheel's heading (rad).
        r : (m, 1) casadi.SX
            Symbolic base variables.
        what : str
            How messages name the quantity.

        Returns
        -------
        casadi.SX
            The value, a scalar expression in ``r``.

        Raises
        ------
        InputError
            When a string spec is refused (:func:`~snakeplan.expressions.parse_expression`).
        """
        if callable(spec):
            value = spec(r)
        elif isinstance(spec, str):
            value = parse_expression(spec, self._names(r), what=what)
        else:
            value = float(spec)
        return ca.SX(value)

    # -- the reduced blocks ---------------------------------------------------------------
    def _body_frame_rows(self, r):
        """Return per body (body, V_b, W_b): the body-frame point and angular velocity rows.

        V_b [xi; rdot] (2 x (3+m)) is the body-frame velocity of the body's reference point and
        W_b [xi; rdot] (1 x (3+m)) its angular velocity.
        """
        rows = []
        for b in self.bodies:
            p = self.point(b.position, r, f"body {b.name!r} position")
            phi = self.scalar(b.orientation, r, f"body {b.name!r} orientation")
            # body-frame velocity of the point: xi_12 + xi3 J p + dp/dr rdot
            V = ca.horzcat(ca.SX.eye(2), _J @ p, ca.jacobian(p, r))
            W = ca.horzcat(ca.SX.zeros(1, 2), ca.SX.ones(1, 1), ca.jacobian(phi, r))
            rows.append((b, V, W))
        return rows

    def reduced_blocks(self, r):
        """Compute the blocks of the reduced Lagrangian (1) and of the reduced constraints (2).

        The body-frame mass matrix sum_b (m_b V_b^T V_b + I_b W_b^T W_b) over [xi; rdot] splits
        into I (the locked inertia), IA and m~; each wheel gives the row n_w^T V_w, where V_w maps
        [xi; rdot] to the velocity of its contact point and n_w = J (cos psi_w, sin psi_w) is
        normal to its rolling direction.

        Parameters
        ----------
        r : casadi.SX, shape (m, 1)
            Symbolic base variables.

        Returns
        -------
        dict
            ``I`` (3, 3), ``IA`` (3, m), ``m_tilde`` (m, m), ``omega_xi`` (k, 3),
            ``omega_r`` (k, m); k is the number of wheels.

        Raises
        ------
        InputError
            When a geometry spec cannot be evaluated (:meth:`point`, :meth:`scalar`).
        """
        n = 3 + self.m
        M = ca.SX.zeros(n, n)
        for b, V, W in self._body_frame_rows(r):
            M += float(b.mass) * (V.T @ V) + float(b.inertia) * (W.T @ W)
        rows = []
        for w in self.wheels:
            c = self.point(w.contact, r, f"wheel {w.name!r} contact")
            psi = self.scalar(w.heading, r, f"wheel {w.name!r} heading")
            normal = ca.vertcat(-ca.sin(psi), ca.cos(psi))  # J (cos psi, sin psi)
            V = ca.horzcat(ca.SX.eye(2), _J @ c, ca.jacobian(c, r))
            rows.append(normal.T @ V)
        omega = ca.vertcat(*rows) if rows else ca.SX.zeros(0, n)
        return {
            "I": M[:3, :3],
            "IA": M[:3, 3:],
            "m_tilde": M[3:, 3:],
            "omega_xi": omega[:, :3],
            "omega_r": omega[:, 3:],
        }

    # -- the unreduced model --------------------------------------------------------------
    def world_geometry(self, q):
        """Return the world-frame positions and angles of bodies and wheels at coordinates q.

        The body-frame geometry is rotated by theta and moved to (x, y); the input of
        :meth:`FullModel.from_robot <snakeplan.mechanics.full_model.FullModel.from_robot>`.

        Parameters
        ----------
        q : casadi.SX, shape (3 + m, 1)
            (x, y, theta, r).

        Returns
        -------
        dict
            ``bodies``: list of (mass (kg), inertia (kg m^2), position (2,) (m), angle (rad));
            ``wheels``: list of (contact (2,) (m), heading angle (rad)).

        Raises
        ------
        InputError
            When a geometry spec cannot be evaluated (:meth:`point`, :meth:`scalar`).
        """
        r = q[3:]
        th = q[2]
        Rot = ca.vertcat(ca.horzcat(ca.cos(th), -ca.sin(th)), ca.horzcat(ca.sin(th), ca.cos(th)))
        origin = q[:2]
        bodies = []
        for b in self.bodies:
            p = self.point(b.position, r, f"body {b.name!r} position")
            phi = self.scalar(b.orientation, r, f"body {b.name!r} orientation")
            bodies.append((float(b.mass), float(b.inertia), origin + Rot @ p, th + phi))
        wheels = []
        for w in self.wheels:
            c = self.point(w.contact, r, f"wheel {w.name!r} contact")
            psi = self.scalar(w.heading, r, f"wheel {w.name!r} heading")
            wheels.append((origin + Rot @ c, th + psi))
        return {"bodies": bodies, "wheels": wheels}

    def full_model(self):
        """Build the unreduced Lagrange-d'Alembert model in coordinates (see :class:`FullModel`).

        Each call derives the model anew; :attr:`MixedSystem.full_model
        <snakeplan.mechanics.system.MixedSystem.full_model>` keeps one per system.

        Returns
        -------
        FullModel
            The model in coordinates q = (x, y, theta, r), from
            :meth:`FullModel.from_robot <snakeplan.mechanics.full_model.FullModel.from_robot>`.
        """
        from .full_model import FullModel

        return FullModel.from_robot(self)

    def drawing(self, r) -> dict:
        """Compute the body-frame geometry for pictures at base configurations ``r``.

        The evaluating function is built once per robot and mapped over the configurations.

        Parameters
        ----------
        r : array_like, shape (m,) or (n, m)
            Base configurations (rad or m).

        Returns
        -------
        dict of numpy arrays (leading axis n)
            ``wheel_contacts`` (n, nw, 2) m, ``wheel_headings`` (n, nw) rad,
            ``body_positions`` (n, nb, 2) m, ``body_masses`` (nb,) kg,
            ``links`` (n, nl, 2, 2) m (start and end points).

        Raises
        ------
        InputError
            When the configurations do not have m base values.
        """
        if self.__dict__.get("_drawing_fn") is None:
            q = ca.SX.sym("r", self.m)
            outs = []
            for w in self.wheels:
                outs += [self.point(w.contact, q), self.scalar(w.heading, q)]
            for b in self.bodies:
                outs += [self.point(b.position, q)]
            for link in self.links:
                outs += [self.point(link.start, q), self.point(link.end, q)]
            self.__dict__["_drawing_fn"] = ca.Function("drawing", [q], [ca.vertcat(*outs)])
        fn = self.__dict__["_drawing_fn"]
        R = np.atleast_2d(np.asarray(r, dtype=float))
        if R.shape[1] != self.m:
            raise InputError(f"drawing needs configurations with {self.m} base values, got shape {R.shape}")
        out = np.array(fn.map(R.shape[0])(R.T).full()).T  # (n, 3 nw + 2 nb + 4 nl)
        n, nw, nb, nl = R.shape[0], len(self.wheels), len(self.bodies), len(self.links)
        wheels = out[:, :3 * nw].reshape(n, nw, 3)  # (n, not -1: a robot may have no wheels or links)
        return {
            "wheel_contacts": wheels[:, :, :2],
            "wheel_headings": wheels[:, :, 2],
            "body_positions": out[:, 3 * nw:3 * nw + 2 * nb].reshape(n, nb, 2),
            "body_masses": np.array([float(b.mass) for b in self.bodies]),
            "links": out[:, 3 * nw + 2 * nb:].reshape(n, nl, 2, 2),
        }
