import math

import numpy as np
import pytest

from tether_sim.core import quadrature
from tether_sim.core.quadrature import (
    barycentric_weights,
    cumulative_integration_matrix,
    derivative_matrix,
    fornberg_weights,
    node_positions,
    quadrature_weights,
    stencil_start,
)

CASES = [(3, "uniform"), (5, "uniform"), (3, "chebyshev"), (5, "chebyshev"), (None, "chebyshev")]
EPS = np.finfo(float).eps


def fornberg_operators(nodes, stencil):
    """D and C assembled point by point from fornberg_weights: the reference for the vectorized builds."""
    count = nodes.size
    d = np.zeros((count, count))
    for i in range(count):
        j0 = stencil_start(i, count, stencil)
        d[i, j0 : j0 + stencil] = fornberg_weights(nodes[i], nodes[j0 : j0 + stencil], 1)[1]
    gauss_x, gauss_w = np.polynomial.legendre.leggauss((stencil + 2) // 2 + 1)
    intervals = np.zeros((count - 1, count))
    for j in range(count - 1):
        a, b = nodes[j], nodes[j + 1]
        j0 = min(max(j - (stencil - 2) // 2, 0), count - stencil)
        for xg, wg in zip(gauss_x, gauss_w, strict=True):
            z = 0.5 * (a + b) + 0.5 * (b - a) * xg
            intervals[j, j0 : j0 + stencil] += 0.5 * (b - a) * wg * fornberg_weights(z, nodes[j0 : j0 + stencil], 0)[0]
    c = np.zeros((count, count))
    c[1:] = np.cumsum(intervals, axis=0)
    return d, c


def row_error(a, reference):
    """Largest deviation in each row relative to that row's largest entry (rows of zeros skipped)."""
    scale = np.max(np.abs(reference), axis=1)
    return np.max(np.max(np.abs(a - reference), axis=1)[scale > 0] / scale[scale > 0])


def closed_form_chebyshev_derivative(count):
    """The Chebyshev-Gauss-Lobatto differentiation matrix (Trefethen, Spectral Methods in MATLAB, cheb.m)
    on x_k = cos(pi k / n), mapped to s0 = (1 - x) / 2 (d/ds0 = -2 d/dx); differences by trigonometric identities."""
    n = count - 1
    k = np.arange(count)
    c = np.where((k == 0) | (k == n), 2.0, 1.0) * (-1.0) ** k
    i, j = np.meshgrid(k, k, indexing="ij")
    dx = 2 * np.sin((i + j) * np.pi / (2 * n)) * np.sin((j - i) * np.pi / (2 * n))  # x_i - x_j
    np.fill_diagonal(dx, 1.0)
    d = np.outer(c, 1 / c) / dx
    diagonal = np.empty(count)
    diagonal[1:-1] = -np.cos(np.pi * k[1:-1] / n) / (2 * np.sin(np.pi * k[1:-1] / n) ** 2)
    diagonal[0], diagonal[-1] = (2 * n * n + 1) / 6, -(2 * n * n + 1) / 6
    np.fill_diagonal(d, diagonal)
    return -2 * d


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


REFERENCE_GRIDS = [(3, 3), (4, 3), (7, 3), (7, 5), (12, 5), (12, 12), (25, 3), (25, 25), (40, 5), (40, 40)]


@pytest.mark.parametrize("distribution", ["uniform", "chebyshev"])
@pytest.mark.parametrize(("count", "stencil"), REFERENCE_GRIDS)
def test_vectorized_operators_equal_the_fornberg_reference(count, stencil, distribution):
    """Row by row to 1e-14 of the row's largest entry: both evaluate the same products of at most 40
    node differences, which round to a few units of 2.2e-16 each (measured: at most 3e-15)."""
    s0 = node_positions(count, distribution)
    d_ref, c_ref = fornberg_operators(s0, stencil)
    assert row_error(derivative_matrix(s0, stencil), d_ref) < 1e-14
    assert row_error(cumulative_integration_matrix(s0, stencil), c_ref) < 1e-14


@pytest.mark.parametrize(
    ("count", "stencil", "distribution"),
    [(200, 3, "uniform"), (200, 5, "chebyshev"), (25, 25, "uniform"), (100, 100, "chebyshev"), (400, 400, "chebyshev")],
)
def test_exact_on_polynomials_below_degree_l_to_round_off(count, stencil, distribution):
    """(2 s0 - 1)^k, k < L, values of size <= 1: D and C err by at most 30 eps times their infinity norm (the
    rounding of the values, amplified), the quadrature weights sum to 1 within 30 eps |w|_1, D annihilates
    constants within 30 eps |D|.  Measured: at most 0.6 and 3.5 eps times the norms."""
    s0 = node_positions(count, distribution)
    d, c = derivative_matrix(s0, stencil), cumulative_integration_matrix(s0, stencil)
    k = np.arange(stencil)
    t = (2 * s0 - 1)[:, None]
    p = t**k
    dp = 2 * k * t ** np.maximum(k - 1, 0)
    ip = (t ** (k + 1) - (-1.0) ** (k + 1)) / (2 * (k + 1))
    d_norm, c_norm = np.max(np.abs(d).sum(axis=1)), np.max(np.abs(c).sum(axis=1))
    assert np.max(np.abs(d @ p - dp)) < 30 * EPS * d_norm
    assert np.max(np.abs(c @ p - ip)) < 30 * EPS * c_norm
    assert abs(c[-1].sum() - 1.0) < 30 * EPS * np.abs(c[-1]).sum()
    assert np.max(np.abs(d.sum(axis=1))) < 30 * EPS * d_norm


@pytest.mark.parametrize("count", [5, 10, 40, 100, 400])
def test_global_chebyshev_derivative_is_the_closed_form_matrix(count):
    """Within 20 N eps of its largest entry: the closed form is for exact Chebyshev points, the grid holds
    them rounded, and that rounding moves entries by up to ~N eps (measured 7 N eps at N = 400)."""
    s0 = node_positions(count, "chebyshev")
    reference = closed_form_chebyshev_derivative(count)
    d = derivative_matrix(s0, count)
    assert np.max(np.abs(d - reference)) < 20 * count * EPS * np.max(np.abs(reference))


@pytest.mark.parametrize("count", [3, 20, 100, 400])
def test_barycentric_weights_have_their_closed_forms(count):
    """Chebyshev-Gauss-Lobatto: (-1)^j with 1/2 at the ends; uniform: (-1)^j binomial(n, j), which spans
    10^119 at N = 400 without overflow.  Both to 20 N eps, the rounding of the nodes."""
    n = count - 1
    j = np.arange(count)
    w = barycentric_weights(node_positions(count, "chebyshev"))
    assert 1.0 < np.max(np.abs(w)) <= 2.0
    expected = (-1.0) ** j * np.where((j == 0) | (j == n), 0.5, 1.0)
    np.testing.assert_allclose(w / w[1] * expected[1], expected, rtol=20 * count * EPS, atol=0)
    w = barycentric_weights(node_positions(count, "uniform"))
    expected = np.array([(-1.0) ** k * float(math.comb(n, k)) for k in j])
    np.testing.assert_allclose(w / w[0], expected, rtol=20 * count * EPS, atol=0)


def test_weights_of_a_near_degenerate_stencil_are_renormalized_exactly():
    """A cluster of 40 nodes 1e-12 apart and one far node: products of 32 cluster differences underflow
    double precision, so they are taken apart into mantissas and exponents, and the weights still have
    their closed form (-1)^k binomial(39, k) / (1 - k t) within the cluster."""
    spacing, m = 1e-12, 40
    nodes = np.append(spacing * np.arange(m), 1.0)
    factors = np.ldexp(nodes[:, None] - nodes[None, :], 3 - np.frexp(1.0)[1])[:m, :m]
    np.fill_diagonal(factors, 1.0)
    assert np.min(np.abs(np.prod(factors[:, :32], axis=1))) < quadrature._RUN_FLOOR  # the slow path is taken
    w = barycentric_weights(nodes)
    k = np.arange(m)
    expected = np.array([(-1.0) ** i * float(math.comb(m - 1, i)) for i in k]) / (1 - k * spacing)
    np.testing.assert_allclose(w[:m] / w[0], expected, rtol=1e-13, atol=0)


def test_products_are_exact_in_mantissa_and_exponent(monkeypatch):
    """Powers of 2 and 3 below 2^53 multiply exactly, so both paths, direct runs of 32 factors and the
    renormalization of every factor (forced by the second row's underflowing run), must return the exact
    mantissa and exponent."""
    three, tiny = np.full(70, 0.5), np.full(70, 2.0**-40)
    three[:33] = 6.0  # product 3^33 2^33 2^-37
    tiny[:33] = 6.0  # product 3^33 2^33 2^-1480
    m33, e33 = np.frexp(3.0**33)
    renormalized = []
    original = quadrature._renormalized_products
    monkeypatch.setattr(quadrature, "_renormalized_products", lambda f: renormalized.append(f.shape[-1]) or original(f))
    for rows, exponents, path in (([three], [e33 - 4], 3), ([three, tiny], [e33 - 4, e33 + 33 - 40 * 37], 70)):
        mantissa, exponent = quadrature._scaled_products(np.array(rows))
        np.testing.assert_array_equal(mantissa, m33)
        np.testing.assert_array_equal(exponent, exponents)
        assert renormalized.pop() == path  # 3 run products, or all 70 factors


def test_rows_use_the_stencil_of_their_node():
    s0 = node_positions(11, "chebyshev")
    d = derivative_matrix(s0, 5)
    for i in range(11):
        nonzero = np.flatnonzero(d[i])
        assert nonzero.min() >= stencil_start(i, 11, 5) and nonzero.max() < stencil_start(i, 11, 5) + 5


def test_rejects_bad_inputs():
    with pytest.raises(ValueError, match="at least 3"):
        node_positions(2)
    with pytest.raises(ValueError, match="unknown"):
        node_positions(5, "random")
    with pytest.raises(ValueError, match="stencil"):
        derivative_matrix(node_positions(5), 6)
    for nodes in ([0.0, 0.5, 0.5, 1.0], [0.0, 1.0, 0.5], [0.0, np.nan, 1.0], [[0.0, 1.0]]):
        with pytest.raises(ValueError, match="strictly increasing"):
            cumulative_integration_matrix(np.array(nodes), 2)
    with pytest.raises(ValueError, match="non-empty"):
        barycentric_weights(np.array([]))


@pytest.mark.parametrize("stencil, distribution", CASES)
def test_interpolation_is_exact_on_the_stencil_polynomials(stencil, distribution):
    """P reproduces every polynomial of degree < L from the nodes to any target, and takes a node's value
    on it: the Lagrange interpolant of the DQ stencils."""
    nodes = node_positions(9, distribution)
    size = nodes.size if stencil is None else stencil
    targets = np.concatenate((np.linspace(0.0, 1.0, 23), nodes[[0, 4, 8]]))
    p = quadrature.interpolation_matrix(nodes, targets, size)
    for degree in range(size):
        assert np.allclose(p @ nodes**degree, targets**degree, rtol=0, atol=1e-13)
    assert np.array_equal(p[-3:], np.eye(nodes.size)[[0, 4, 8]])
    assert np.all(np.count_nonzero(p, axis=1) <= size)


def test_interpolation_uses_the_stencil_around_the_target():
    """A local stencil takes its L nodes around the target's interval: the error on a smooth function
    shrinks with the spacing like h^L (L = 3: halving h divides it by about 8)."""
    errors = []
    for count in (9, 17, 33):
        nodes = node_positions(count, "uniform")
        targets = 0.5 * (nodes[:-1] + nodes[1:])
        p = quadrature.interpolation_matrix(nodes, targets, 3)
        errors.append(np.max(np.abs(p @ np.sin(3 * nodes) - np.sin(3 * targets))))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 2.7), orders
