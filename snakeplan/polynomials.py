"""The Lagrange basis on collocation nodes: values, derivatives and integrals.

The transcription collocates the fiber states as Lagrange polynomials on the nodes
tau_0 = 0 < tau_1 < ... < tau_d of each interval (scaled to [0, 1]); a solution evaluates
them between the nodes with the same basis. One home for the basis keeps the two exactly
alike. (The verification has its own, deliberately: it shares nothing with the optimizer.)
"""

from __future__ import annotations

import numpy as np


def lagrange(nodes) -> list[np.poly1d]:
    """Return the Lagrange basis polynomials on ``nodes``: l_i(nodes[j]) = 1 if i == j else 0.

    Each l_i is the product of (s - tau_j) / (tau_i - tau_j) over j != i, multiplied out
    into coefficients.

    Parameters
    ----------
    nodes : (n,) array_like
        Distinct nodes (dimensionless, in [0, 1] for collocation).

    Returns
    -------
    list of numpy.poly1d
        The n polynomials, each of degree n - 1; differentiate with ``numpy.polyder`` and
        integrate with ``numpy.polyint``.
    """
    nodes = np.asarray(nodes, dtype=float)
    basis = []
    for i in range(nodes.size):
        p = np.poly1d([1.0])
        for j in range(nodes.size):
            if j != i:
                p *= np.poly1d([1.0, -nodes[j]]) / (nodes[i] - nodes[j])
        basis.append(p)
    return basis


def lagrange_values(nodes, s) -> np.ndarray:
    """Evaluate the Lagrange basis on ``nodes`` at the points ``s``.

    The products are taken directly, without polynomial coefficients (see :func:`lagrange`
    for the polynomials themselves).

    Parameters
    ----------
    nodes : (n,) array_like
        Distinct nodes.
    s : (k,) array_like
        Evaluation points (dimensionless).

    Returns
    -------
    (k, n) ndarray
        ``out[a, i] = l_i(s[a])``, as products of (s - tau_j) / (tau_i - tau_j) (each row
        sums to 1 up to round-off, whatever the degree).
    """
    nodes = np.asarray(nodes, dtype=float)
    s = np.asarray(s, dtype=float).ravel()
    out = np.ones((s.size, nodes.size))
    for i in range(nodes.size):
        for j in range(nodes.size):
            if j != i:
                out[:, i] *= (s - nodes[j]) / (nodes[i] - nodes[j])
    return out
