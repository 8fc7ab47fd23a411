"""The built-in robots, each described once as planar bodies and wheels.

Geometry follows DESIGN §3; the builder derives everything else.
"""

from __future__ import annotations

import math

import casadi as ca

from ..mechanics.planar import Body, Link, PlanarRobot, Wheel
from ..mechanics.system import MixedSystem

ALPHA = ("alpha1", "alpha2")


def _outer_links(R: float, L: float, arm: float):
    """Body-frame points of the two outer links at distance ``arm`` along them (m)."""
    p1 = lambda r: ca.vertcat(L + arm * ca.cos(r[0]), arm * ca.sin(r[0]))  # noqa: E731
    p2 = lambda r: ca.vertcat(-L - arm * ca.cos(r[1]), -arm * ca.sin(r[1]))  # noqa: E731
    return p1, p2


def _three_link_links(R: float, L: float):
    tip1, tip2 = _outer_links(R, L, R)
    return (
        Link((-L, 0.0), (L, 0.0)),
        Link((L, 0.0), tip1),
        Link((-L, 0.0), tip2),
    )


def _vis_robot(m: float, R: float, L: float, centre_wheel: bool) -> PlanarRobot:
    tip1, tip2 = _outer_links(R, L, R)
    bodies = (
        Body("link 1", m, m * R**2, tip1, lambda r: r[0]),
        Body("link 2", m, m * R**2, tip2, lambda r: r[1] + math.pi),
    )
    wheels = [
        Wheel("wheels 1", tip1, lambda r: r[0]),
        Wheel("wheels 2", tip2, lambda r: r[1] + math.pi),
    ]
    if centre_wheel:
        wheels.insert(0, Wheel("centre wheels", (0.0, 0.0), 0.0))
    return PlanarRobot(ALPHA, bodies, tuple(wheels), {"m": m, "R": R, "L": L}, _three_link_links(R, L))


def variable_inertia_snakeboard(m: float, R: float, L: float) -> MixedSystem:
    """Build the variable inertia snakeboard: point masses and wheels at the outer links' ends.

    Outer links carry point masses m (inertia m R^2) and wheels at their distal ends; the
    centre link of half-length L is massless. Base (alpha1, alpha2), the outer links' angles.

    Parameters
    ----------
    m : float
        Point mass at each outer link's distal end (kg).
    R : float
        Length of each outer link (m).
    L : float
        Half-length of the centre link (m).

    Returns
    -------
    MixedSystem
        The system (mixed, l - k = 1), with its planar robot.
    """
    robot = _vis_robot(m, R, L, centre_wheel=False)
    return MixedSystem(
        "variable_inertia_snakeboard", ALPHA, robot.reduced_blocks, params={"m": m, "R": R, "L": L},
        robot=robot, description="variable inertia snakeboard",
    )


def wheeled_three_link_snake(m: float, R: float, L: float) -> MixedSystem:
    """Build the variable inertia snakeboard with a third wheel pair on the centre link.

    The third wheel pair rolls along the centre link at its middle, so three constraints act
    on SE(2) (principally kinematic, k = 3).

    Parameters
    ----------
    m : float
        Point mass at each outer link's distal end (kg).
    R : float
        Length of each outer link (m).
    L : float
        Half-length of the centre link (m).

    Returns
    -------
    MixedSystem
        The system, with its planar robot.
    """
    robot = _vis_robot(m, R, L, centre_wheel=True)
    return MixedSystem(
        "wheeled_three_link_snake", ALPHA, robot.reduced_blocks, params={"m": m, "R": R, "L": L},
        robot=robot, description="three-link wheeled snake",
    )


def snakeboard(m: float, J: float, J_r: float, J_w: float, l: float) -> MixedSystem:
    """Build Ostrowski's snakeboard: a board with a rotor and two steered axles.

    Board (m, J) with a rotor (J_r) at its centre and two axles (J_w each) at +-l; the front
    axle is steered by phi, the back one by -phi. Base (psi, phi): the rotor angle and the
    steering angle.

    Parameters
    ----------
    m : float
        Board mass (kg).
    J : float
        Board inertia about its centre (kg m^2).
    J_r : float
        Rotor inertia (kg m^2).
    J_w : float
        Inertia of each wheel axle about its pivot (kg m^2).
    l : float
        Half-length of the board, centre to each axle (m).

    Returns
    -------
    MixedSystem
        The system (mixed, l - k = 1), with its planar robot; base box (-pi, pi) for both.
    """
    names = ("psi", "phi")
    bodies = (
        Body("board", m, J, (0.0, 0.0), 0.0),
        Body("rotor", 0.0, J_r, (0.0, 0.0), lambda r: r[0]),
        Body("front axle", 0.0, J_w, (l, 0.0), lambda r: r[1]),
        Body("back axle", 0.0, J_w, (-l, 0.0), lambda r: -r[1]),
    )
    wheels = (
        Wheel("front wheels", (l, 0.0), lambda r: r[1]),
        Wheel("back wheels", (-l, 0.0), lambda r: -r[1]),
    )
    w = 0.35 * l  # half-width of an axle, for drawing only
    links = (
        Link((-l, 0.0), (l, 0.0)),
        Link(lambda r: ca.vertcat(l - w * ca.sin(r[1]), w * ca.cos(r[1])),
             lambda r: ca.vertcat(l + w * ca.sin(r[1]), -w * ca.cos(r[1]))),
        Link(lambda r: ca.vertcat(-l + w * ca.sin(r[1]), w * ca.cos(r[1])),
             lambda r: ca.vertcat(-l - w * ca.sin(r[1]), -w * ca.cos(r[1]))),
    )
    params = {"m": m, "J": J, "J_r": J_r, "J_w": J_w, "l": l}
    robot = PlanarRobot(names, bodies, wheels, params, links)
    return MixedSystem(
        "snakeboard", names, robot.reduced_blocks, params=params, robot=robot,
        base_bounds=[(-math.pi, math.pi), (-math.pi, math.pi)], description="original snakeboard",
    )


def free_three_link(m: float, R: float, L: float) -> MixedSystem:
    """Build three uniform rods (mass m each) joined by two revolute joints, floating freely.

    No wheels (purely mechanical, k = 0); the rods' inertias are those of uniform rods about
    their middles, m (2 L)^2 / 12 for the centre rod and m R^2 / 12 for the outer ones.

    Parameters
    ----------
    m : float
        Mass of each rod (kg).
    R : float
        Length of each outer rod (m).
    L : float
        Half-length of the centre rod (m).

    Returns
    -------
    MixedSystem
        The system, with its planar robot.
    """
    mid1, mid2 = _outer_links(R, L, R / 2)
    bodies = (
        Body("centre rod", m, m * (2 * L) ** 2 / 12, (0.0, 0.0), 0.0),
        Body("rod 1", m, m * R**2 / 12, mid1, lambda r: r[0]),
        Body("rod 2", m, m * R**2 / 12, mid2, lambda r: r[1] + math.pi),
    )
    params = {"m": m, "R": R, "L": L}
    robot = PlanarRobot(ALPHA, bodies, (), params, _three_link_links(R, L))
    return MixedSystem(
        "free_three_link", ALPHA, robot.reduced_blocks, params=params, robot=robot,
        description="free-floating three-link chain",
    )
