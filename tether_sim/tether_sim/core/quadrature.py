"""Differential quadrature on the unstretched coordinate s0 in [0, 1].

The paper (section III, after Satofuka) expresses the space derivative at each
of N nodes as a combination of the values at L adjacent nodes, with weights
from the Lagrange polynomial through those nodes.  The weights are computed
with Fornberg's algorithm (Math. Comp. 51, 1988), which is stable for any node
set.  L = N gives the global (spectral) collocation matrix.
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


def derivative_matrix(nodes: FloatArray, stencil: int) -> FloatArray:
    """First-derivative DQ matrix D (N x N): (D f)_i ~ f'(s0_i) from L adjacent nodes."""
    count = nodes.size
    _check_stencil(stencil, count)
    d = np.zeros((count, count))
    for i in range(count):
        j0 = stencil_start(i, count, stencil)
        d[i, j0 : j0 + stencil] = fornberg_weights(nodes[i], nodes[j0 : j0 + stencil], 1)[1]
    return d


def cumulative_integration_matrix(nodes: FloatArray, stencil: int) -> FloatArray:
    """Matrix C with (C f)_i ~ integral of f from 0 to s0_i.

    Each interval [s0_j, s0_j+1] integrates the Lagrange polynomial through the
    L nodes nearest that interval (Gauss-Legendre, exact for its degree), so the
    integral is consistent with the derivative stencils.
    """
    count = nodes.size
    _check_stencil(stencil, count)
    gauss_x, gauss_w = np.polynomial.legendre.leggauss((stencil + 2) // 2 + 1)
    intervals = np.zeros((count - 1, count))
    for j in range(count - 1):
        a, b = nodes[j], nodes[j + 1]
        j0 = min(max(j - (stencil - 2) // 2, 0), count - stencil)
        local = nodes[j0 : j0 + stencil]
        for xg, wg in zip(gauss_x, gauss_w, strict=True):
            z = 0.5 * (a + b) + 0.5 * (b - a) * xg
            intervals[j, j0 : j0 + stencil] += 0.5 * (b - a) * wg * fornberg_weights(z, local, 0)[0]
    c = np.zeros((count, count))
    c[1:] = np.cumsum(intervals, axis=0)
    return c


def quadrature_weights(nodes: FloatArray, stencil: int) -> FloatArray:
    """Weights w with sum_i w_i f(s0_i) ~ integral of f over [0, 1] (last row of C)."""
    return cumulative_integration_matrix(nodes, stencil)[-1].copy()


def _check_stencil(stencil: int, count: int) -> None:
    if not 2 <= stencil <= count:
        raise ValueError(f"stencil: L must lie in [2, N={count}], got {stencil}")
