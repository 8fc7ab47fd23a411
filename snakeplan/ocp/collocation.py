"""The numbers of the collocation scheme: its nodes, and the coefficients collocation uses.

Lagrange polynomials of degree d on an interval's local time tau in [0, 1], on the nodes
tau_0 = 0 and d Radau or Legendre points (:func:`casadi.collocation_points`):
:func:`collocation_coefficients` gives their derivatives at the nodes, their values at
tau = 1 and their integrals over [0, 1], with which
:class:`~snakeplan.ocp.transcription.Transcription` collocates the fiber states;
:func:`_integration_matrices` the integrals of the Lagrange polynomials on the collocation
points alone, up to each point, which give a quadrature state's (the phases') collocated
values. Numbers only (numpy arrays), built once per transcription.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..polynomials import lagrange


def collocation_coefficients(d: int, scheme: str):
    """Return the coefficients of Lagrange collocation of degree d.

    C[i, j] is the derivative at tau_j of the i-th Lagrange basis polynomial, D[i] its value
    at tau = 1, B[i] its integral over [0, 1] (tau_0 = 0 is the interval start).

    Parameters
    ----------
    d : int
        The polynomial degree: d collocation points per interval.
    scheme : {"radau", "legendre"}
        The collocation points (:func:`casadi.collocation_points`).

    Returns
    -------
    tau : (d + 1,) ndarray
        The interval's nodes in [0, 1], tau_0 = 0.
    C : (d + 1, d + 1) ndarray
        The basis polynomials' derivatives at the nodes.
    D : (d + 1,) ndarray
        The basis polynomials' values at tau = 1.
    B : (d + 1,) ndarray
        The basis polynomials' integrals over [0, 1].
    """
    tau = np.append(0.0, ca.collocation_points(d, scheme))
    basis = lagrange(tau)
    C = np.array([[np.polyder(p)(t) for t in tau] for p in basis])
    D = np.array([p(1.0) for p in basis])
    B = np.array([np.polyint(p)(1.0) for p in basis])
    return tau, C, D, B


def _integration_matrices(points):
    """Return the integration matrices of the Lagrange polynomials on the collocation points.

    For collocation points tau_1..tau_d: A[j, l] = integral_0^tau_j of the l-th Lagrange
    polynomial on those points, B[l] = integral_0^1 -- a quadrature state's collocated values.
    """
    integrals = [np.polyint(p) for p in lagrange(points)]
    A = np.array([[P(t) for P in integrals] for t in points])
    B = np.array([P(1.0) for P in integrals])
    return A, B
