import numpy as np
import pytest

from tether_sim.core.quadrature import (
    cumulative_integration_matrix,
    derivative_matrix,
    fornberg_weights,
    node_positions,
    quadrature_weights,
)

CASES = [(3, "uniform"), (5, "uniform"), (3, "chebyshev"), (5, "chebyshev"), (None, "chebyshev")]


def test_fornberg_matches_the_textbook_central_weights():
    c = fornberg_weights(0.0, np.array([-2.0, -1.0, 0.0, 1.0, 2.0]), 2)
    np.testing.assert_allclose(c[1], [1 / 12, -2 / 3, 0, 2 / 3, -1 / 12], atol=1e-15)
    np.testing.assert_allclose(c[2], [-1 / 12, 4 / 3, -5 / 2, 4 / 3, -1 / 12], atol=1e-14)
    np.testing.assert_allclose(c[0], [0, 0, 1, 0, 0], atol=1e-15)


@pytest.mark.parametrize(("stencil", "distribution"), CASES)
def test_exact_on_polynomials_up_to_degree_l_minus_1(stencil, distribution):
    s0 = node_positions(15, distribution)
    L = stencil or s0.size
    d = derivative_matrix(s0, L)
    c = cumulative_integration_matrix(s0, L)
    for degree in range(L):
        np.testing.assert_allclose(d @ s0**degree, degree * s0 ** max(degree - 1, 0), atol=1e-9)
        np.testing.assert_allclose(c @ s0**degree, s0 ** (degree + 1) / (degree + 1), atol=1e-12)
    # and not beyond: degree L is no longer differentiated exactly
    assert np.max(np.abs(d @ s0**L - L * s0 ** (L - 1))) > 1e-8


@pytest.mark.parametrize("stencil", [3, 5])
def test_derivative_converges_at_order_l_minus_1(stencil, report):
    errors = []
    sizes = [20, 40, 80]
    for n in sizes:
        s0 = node_positions(n, "uniform")
        errors.append(np.max(np.abs(derivative_matrix(s0, stencil) @ np.sin(3 * s0) - 3 * np.cos(3 * s0))))
    orders = np.log(np.array(errors[:-1]) / errors[1:]) / np.log(2)
    report(f"L={stencil}: max errors " + ", ".join(f"{e:.3e}" for e in errors) + f"; orders {np.round(orders, 3)}")
    assert np.all(np.abs(orders - (stencil - 1)) < 0.35)


def test_global_chebyshev_is_spectral():
    errors = []
    for n in (8, 12, 16):
        s0 = node_positions(n, "chebyshev")
        errors.append(np.max(np.abs(derivative_matrix(s0, n) @ np.exp(s0) - np.exp(s0))))
    assert errors[2] < 1e-10 < errors[0]


def test_quadrature_weights_integrate_and_are_positive_on_chebyshev():
    s0 = node_positions(21, "chebyshev")
    w = quadrature_weights(s0, 21)
    assert np.all(w > 0)
    assert w @ np.cos(s0) == pytest.approx(np.sin(1.0), rel=1e-14)


def test_rejects_bad_inputs():
    with pytest.raises(ValueError, match="at least 3"):
        node_positions(2)
    with pytest.raises(ValueError, match="unknown"):
        node_positions(5, "random")
    with pytest.raises(ValueError, match="stencil"):
        derivative_matrix(node_positions(5), 6)
