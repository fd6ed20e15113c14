"""Differential quadrature on the unstretched coordinate s0 in [0, 1].

The paper (section III, after Satofuka) expresses the space derivative at each
of N nodes as a combination of the values at L adjacent nodes, with weights
from the Lagrange polynomial through those nodes.  L = N gives the global
(spectral) collocation matrix.

The operators are built, all rows at once, from the barycentric weights of each
stencil (Berrut and Trefethen, SIAM Rev. 46, 2004), whose products are kept as
mantissa and exponent so that no N or spacing overflows them.  Fornberg's
recursion (Math. Comp. 51, 1988), fornberg_weights, gives the same weights one
point at a time.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

NodeDistribution = Literal["uniform", "chebyshev"]

FloatArray = NDArray[np.float64]


def fornberg_weights(z: float, nodes: FloatArray, max_order: int) -> FloatArray:
    """Weights c[k, j] such that f^(k)(z) ~ sum_j c[k, j] f(nodes[j]).

    Exact for every polynomial of degree < len(nodes); k = 0 gives the
    Lagrange interpolation weights at z.
    """
    nodes = np.asarray(nodes, dtype=float)
    n = nodes.size
    c = np.zeros((max_order + 1, n))
    c1 = 1.0
    c4 = nodes[0] - z
    c[0, 0] = 1.0
    for i in range(1, n):
        mn = min(i, max_order)
        c2 = 1.0
        c5 = c4
        c4 = nodes[i] - z
        for j in range(i):
            c3 = nodes[i] - nodes[j]
            c2 *= c3
            if j == i - 1:
                for k in range(mn, 0, -1):
                    c[k, i] = c1 * (k * c[k - 1, i - 1] - c5 * c[k, i - 1]) / c2
                c[0, i] = -c1 * c5 * c[0, i - 1] / c2
            for k in range(mn, 0, -1):
                c[k, j] = (c4 * c[k, j] - k * c[k - 1, j]) / c3
            c[0, j] = c4 * c[0, j] / c3
        c1 = c2
    return c


def node_positions(count: int, distribution: NodeDistribution = "uniform") -> FloatArray:
    """N nodes on [0, 1]: equally spaced, or Chebyshev-Gauss-Lobatto (clustered at both ends)."""
    if count < 3:
        raise ValueError(f"nodes: need at least 3 nodes, got {count}")
    k = np.arange(count)
    if distribution == "uniform":
        return k / (count - 1)
    if distribution == "chebyshev":
        s0 = 0.5 * (1.0 - np.cos(np.pi * k / (count - 1)))
        s0[0], s0[-1] = 0.0, 1.0
        return s0
    raise ValueError(f"node distribution: unknown '{distribution}' (uniform or chebyshev)")


def stencil_start(node: int, count: int, stencil: int) -> int:
    """First index of the L adjacent nodes used at `node`: centred, shifted inside at the ends."""
    return min(max(node - (stencil - 1) // 2, 0), count - stencil)


def barycentric_weights(nodes: FloatArray) -> FloatArray:
    """Barycentric weights w_j = 1 / prod_{k != j} (x_j - x_k), times a power of two that puts max |w_j| in (1, 2].

    The products are accumulated as mantissas and exponents, so no node count or spacing overflows them.
    """
    return _stencil_weights(_checked_nodes(nodes)[None, :])[0][0]


def derivative_matrix(nodes: FloatArray, stencil: int) -> FloatArray:
    """First-derivative DQ matrix D (N x N): (D f)_i ~ f'(s0_i) from L adjacent nodes.

    Barycentric form over the stencil of row i: D_ij = (w_j / w_i) / (s0_i - s0_j), and
    D_ii = -sum_{j != i} D_ij, which makes D exact on constants.
    """
    nodes = _checked_nodes(nodes)
    count = nodes.size
    _check_stencil(stencil, count)
    rows = np.arange(count)
    starts = np.clip(rows - (stencil - 1) // 2, 0, count - stencil)
    columns = starts[:, None] + np.arange(stencil)
    distinct, which = np.unique(starts, return_inverse=True)  # rows sharing a stencil share its weights
    weights = _stencil_weights(nodes[distinct[:, None] + np.arange(stencil)])[0][which]
    own = rows - starts  # position of node i in its stencil
    spacing = nodes[:, None] - nodes[columns]
    spacing[rows, own] = 1.0
    block = weights / (weights[rows, own, None] * spacing)
    block[rows, own] = 0.0
    block[rows, own] = -block.sum(axis=1)
    d = np.zeros((count, count))
    d[rows[:, None], columns] = block
    return d


def forward_derivative_matrix(nodes: FloatArray, width: int) -> FloatArray:
    """First-derivative matrix from each node and the width - 1 nodes after it (the last rows from the last
    `width` nodes): upwind for a field carried toward the first node, whose values it never uses beyond
    row 0; exact for polynomials of degree < width (Fornberg weights)."""
    nodes = _checked_nodes(nodes)
    count = nodes.size
    _check_stencil(width, count)
    d = np.zeros((count, count))
    for i in range(count):
        start = min(i, count - width)
        d[i, start : start + width] = fornberg_weights(nodes[i], nodes[start : start + width], 1)[1]
    return d


def interpolation_matrix(nodes: FloatArray, targets: FloatArray, stencil: int) -> FloatArray:
    """P (T x N): (P f)_t is the Lagrange polynomial through the L adjacent nodes around targets[t] at it.

    The L nodes are centred on the interval that holds the target (shifted inside at the ends), and the
    polynomial is taken in barycentric form, sum_j (w_j / (t - s0_j)) f_j / sum_j w_j / (t - s0_j); a
    target on a node takes that node's value.
    """
    nodes = _checked_nodes(nodes)
    count = nodes.size
    _check_stencil(stencil, count)
    targets = np.asarray(targets, dtype=float)
    interval = np.clip(np.searchsorted(nodes, targets, side="right") - 1, 0, count - 2)
    starts = np.clip(interval - (stencil - 2) // 2, 0, count - stencil)
    columns = starts[:, None] + np.arange(stencil)
    distinct, which = np.unique(starts, return_inverse=True)
    weights = _stencil_weights(nodes[distinct[:, None] + np.arange(stencil)])[0][which]
    distance = targets[:, None] - nodes[columns]
    on_node = distance == 0.0
    distance[on_node] = 1.0
    terms = weights / distance
    block = terms / terms.sum(axis=1, keepdims=True)
    hit = np.any(on_node, axis=1)
    block[hit] = on_node[hit]
    p = np.zeros((targets.size, count))
    p[np.arange(targets.size)[:, None], columns] = block
    return p


def cumulative_integration_matrix(nodes: FloatArray, stencil: int) -> FloatArray:
    """Matrix C with (C f)_i ~ integral of f from 0 to s0_i.

    Each interval [s0_j, s0_j+1] integrates the Lagrange polynomial through the
    L nodes nearest that interval (Gauss-Legendre, exact for its degree), so the
    integral is consistent with the derivative stencils.  The basis is evaluated in
    the product form l_k(z) = prod_m (z - x_m) w_k / (z - x_k), accurate to a few
    units in the last place however ill-conditioned the stencil.
    """
    nodes = _checked_nodes(nodes)
    count = nodes.size
    _check_stencil(stencil, count)
    gauss_x, gauss_w = np.polynomial.legendre.leggauss((stencil + 2) // 2 + 1)
    starts = np.clip(np.arange(count - 1) - (stencil - 2) // 2, 0, count - stencil)
    columns = starts[:, None] + np.arange(stencil)
    distinct, which = np.unique(starts, return_inverse=True)  # intervals sharing a stencil share its weights
    weights, shift = _stencil_weights(nodes[distinct[:, None] + np.arange(stencil)])
    scale = _capacity_exponent(nodes[distinct + stencil - 1] - nodes[distinct])[which, None]
    local = np.ldexp(nodes[columns], scale)  # each stencil scaled by a power of two: exact
    intervals = np.zeros((count - 1, count))
    batch = max(1, _BATCH_ELEMENTS // (gauss_x.size * stencil))
    buffer = np.empty((min(batch, count - 1), gauss_x.size, stencil))
    for first in range(0, count - 1, batch):
        j = np.arange(first, min(first + batch, count - 1))
        half = 0.5 * (nodes[j + 1] - nodes[j])
        points = np.ldexp(0.5 * (nodes[j + 1] + nodes[j])[:, None] + half[:, None] * gauss_x, scale[j])
        offsets = np.subtract(points[:, :, None], local[j, None, :], out=buffer[: j.size])  # z_g - x_k, scaled
        mantissa, exponent = _scaled_products(offsets)
        node_polynomial = np.ldexp(mantissa, exponent - shift[which[j], None])  # prod_m (z_g - x_m) / 2^shift
        np.reciprocal(offsets, out=offsets)
        rule = (half[:, None] * gauss_w * node_polynomial)[:, None, :]
        intervals[j[:, None], columns[j]] = weights[which[j]] * (rule @ offsets)[:, 0, :]
    c = np.zeros((count, count))
    c[1:] = np.cumsum(intervals, axis=0)
    return c


def quadrature_weights(nodes: FloatArray, stencil: int) -> FloatArray:
    """Weights w with sum_i w_i f(s0_i) ~ integral of f over [0, 1] (last row of C)."""
    return cumulative_integration_matrix(nodes, stencil)[-1].copy()


#: Elements per batch of the vectorized builds: bounds their temporaries to tens of MB.
_BATCH_ELEMENTS = 1 << 21
#: Factors multiplied in plain floating point before their product is renormalized.
_FACTOR_RUN = 32
#: A run of at most 32 factors no larger than 8 (stencils scaled to a span below 8) whose product
#: exceeds 2^-1022 8^31 = 2^-929 never had a partial product below 2^-1022, the smallest normal number.
_RUN_FLOOR = 2.0**-900


def _checked_nodes(nodes: FloatArray) -> FloatArray:
    nodes = np.asarray(nodes, dtype=float)
    if nodes.ndim != 1 or nodes.size == 0 or not np.all(np.isfinite(nodes)) or np.any(np.diff(nodes) <= 0.0):
        raise ValueError("nodes: need a non-empty 1-D array of finite, strictly increasing positions")
    return nodes


def _check_stencil(stencil: int, count: int) -> None:
    if not 2 <= stencil <= count:
        raise ValueError(f"stencil: L must lie in [2, N={count}], got {stencil}")


def _capacity_exponent(span: FloatArray) -> NDArray[np.int32]:
    """s with span 2^s in [4, 8): scaled so, the differences within a stencil have a geometric mean near 1."""
    return 3 - np.frexp(span)[1]


def _renormalized_products(factors: FloatArray) -> tuple[FloatArray, NDArray[np.int32]]:
    """Products over the last axis as mantissa m in [1/2, 1) and exponent e, product = m 2^e; any magnitudes."""
    mantissa = np.ones(factors.shape[:-1])
    exponent = np.zeros(factors.shape[:-1], dtype=np.int32)
    for first in range(0, factors.shape[-1], 512):  # mantissas in [1/2, 1): 512 of them stay above 2^-512
        part_m, part_e = np.frexp(factors[..., first : first + 512])
        mantissa, carry = np.frexp(mantissa * np.prod(part_m, axis=-1))
        exponent += part_e.sum(axis=-1, dtype=np.int32) + carry
    return mantissa, exponent


def _scaled_products(factors: FloatArray) -> tuple[FloatArray, NDArray[np.int32]]:
    """Products over the last axis of factors no larger than 8 in magnitude, as (m, e) with product = m 2^e.

    Runs of factors are multiplied directly and the runs' products renormalized; should a run come
    near underflow, every factor is renormalized instead.
    """
    size = factors.shape[-1]
    whole = size - size % _FACTOR_RUN
    runs = [np.prod(factors[..., :whole].reshape(*factors.shape[:-1], -1, _FACTOR_RUN), axis=-1)]
    if whole < size:
        runs.append(np.prod(factors[..., whole:], axis=-1, keepdims=True))
    runs = np.concatenate(runs, axis=-1)
    if runs.size and np.min(np.abs(runs)) < _RUN_FLOOR:
        return _renormalized_products(factors)
    return _renormalized_products(runs)


def _stencil_weights(stencils: FloatArray) -> tuple[FloatArray, NDArray[np.int32]]:
    """Barycentric weights of each row of a (K, L) array of stencils, each scaled as in barycentric_weights.

    Returns them with the exponent of the scaling: row k of the weights is 2^shift_k times the true ones
    of that stencil scaled to a span in [4, 8) (see _capacity_exponent).
    """
    count, size = stencils.shape
    scaled = np.ldexp(stencils, _capacity_exponent(stencils[:, -1] - stencils[:, 0])[:, None])
    weights = np.empty_like(stencils)
    shift = np.empty(count, dtype=np.int32)
    diagonal = np.arange(size)
    batch = max(1, _BATCH_ELEMENTS // (size * size))
    for first in range(0, count, batch):
        x = scaled[first : first + batch]
        factors = x[:, :, None] - x[:, None, :]
        factors[:, diagonal, diagonal] = 1.0
        mantissa, exponent = _scaled_products(factors)
        shift[first : first + batch] = exponent.min(axis=1)
        weights[first : first + batch] = np.ldexp(1.0 / mantissa, shift[first : first + batch, None] - exponent)
    return weights, shift
