"""The Lagrange basis shared by the transcription and the solution (snakeplan.polynomials)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from snakeplan.polynomials import lagrange, lagrange_values

#: Round-off of a degree <= 6 basis on nodes at least 0.05 apart, evaluated in [0, 1].
BASIS_TOL = 1e-9


@st.composite
def nodes(draw):
    n = draw(st.integers(2, 7))
    pts = np.sort(draw(st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n, unique=True)))
    if np.min(np.diff(pts)) < 0.05:  # (a closer pair makes the basis ill-conditioned, not wrong)
        pts = np.linspace(0.0, 1.0, n)
    return pts


@settings(max_examples=60, deadline=None)
@given(nodes(), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=20),
       st.lists(st.floats(-3.0, 3.0), min_size=7, max_size=7))
def test_the_basis_interpolates_and_reproduces_polynomials(tau, s, coeffs):
    s = np.asarray(s)
    values = lagrange_values(tau, s)
    assert values.shape == (s.size, tau.size)
    # l_i(tau_j) = delta_ij, and the rows sum to one (it reproduces constants)
    assert np.allclose(lagrange_values(tau, tau), np.eye(tau.size), atol=BASIS_TOL)
    assert np.allclose(values.sum(axis=1), 1.0, atol=BASIS_TOL)
    # any polynomial of degree < n is its own interpolant
    q = np.poly1d(coeffs[:tau.size])
    assert np.allclose(values @ q(tau), q(s), atol=BASIS_TOL * max(1.0, np.abs(coeffs).sum()))
    # the product form and the polynomials agree
    assert np.allclose(np.array([p(s) for p in lagrange(tau)]).T, values, atol=BASIS_TOL)


def test_the_basis_integrates_to_the_quadrature_weights():
    """On the Gauss-Legendre nodes of [0, 1] the integrals of the basis are the Gauss weights."""
    x, w = np.polynomial.legendre.leggauss(4)
    tau = (x + 1) / 2
    weights = [np.polyint(p)(1.0) - np.polyint(p)(0.0) for p in lagrange(tau)]
    assert np.allclose(weights, w / 2, atol=1e-14)
