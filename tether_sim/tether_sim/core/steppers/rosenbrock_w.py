"""A linearly implicit Rosenbrock-W method of order 3(2) with error control, for stiff runs.

ROS34PW2 of Rang & Angermann (BIT Numer. Math. 45, 2005, "New Rosenbrock W-methods of order 3 for
partial differential algebraic equations of index 1"): four stages, stiffly accurate and
L-stable, order 3 with an embedded solution of order 2, both W-methods, i.e. they keep their order with
any matrix A in place of the Jacobian.  In the transformed form of Hairer & Wanner (Solving ODEs II,
IV.7, eq. 7.25) with W = I - h gamma A, each stage solves

    W u_i = h gamma f(y + sum_j a_ij u_j) + gamma sum_j c_ij u_j,        y_new = y + sum_j m_j u_j,

so one step costs four right-hand sides and four solves with one matrix.  Because order does not depend
on A, the stepper keeps W (its LU) over many steps: a W formed at step h_W serves a step h as
A = (h_W / h) J, so W is factored again only when h leaves [h_W / STEP_BAND, h_W STEP_BAND], and J itself
is refreshed after JACOBIAN_AGE accepted steps or after a rejected step (unless it was formed at that step's
start).  J is formed by forward
differences over the model's column colouring (`TetherModel.jacobian_pattern`), one evaluation a colour:
a W-method needs no exact Jacobian, and the compiled kernel makes the refresh cost a few dozen
evaluations.

W is factored in the order of `ordering`: the model's coordinates interleaved node by node, so that a
local stencil makes W banded (planar N = 40, L = 3: 11 sub- and 7 super-diagonals), and a banded LU with
partial pivoting (LINPACK's layout, in a dense array) factors it; global stencils give a full band, the
same code.  The reel's two states (lambda, lambda-dot) couple to every node through the transport and
sit last as a border: the tether block B is factored, the border eliminated through its 2 x 2 Schur
complement, so W is exact (nothing is dropped).  Error norm, tolerances and the step-size rule are those
of `dormand_prince` (the root-mean-square of the embedded difference over atol + rtol max(|y|, |y_new|),
safety 0.9, factor in [0.2, 5], no growth after a rejection, Lund's stabilization) with the exponents of the
embedded order 2.
With the model's compiled right-hand side the steps, the Jacobian refreshes and the factorizations run
in one compiled loop; the numpy loop (the same code over numpy's right-hand side and scipy's dense LU)
is the reference the tests hold it equal to.

Accuracy contract (tests/tether_sim/core/steppers/test_rosenbrock_w.py, bench/run.py), against a reference at
rtol 1e-11 (dopri5 or DOP853): on the deployment 1 -> 20 km in one orbit (exponential, N = 40, L = 3 uniform,
planar, full aerodynamics, l0 = 1 km) at rtol 1e-4, atol 1e-7 the tip and the length within 5e-4 l0 (measured
over rtol 7e-5 to 1.4e-4: tip 1.1e-5 to 8.3e-5 l0, length 2.2e-5 to 4.8e-5 l0, in 660-850 steps); at rtol 1e-5,
1.3e-5 and 9.2e-7 l0.  The error is not smooth in rtol, nor in round-off: the step sequence changes (a change of
the solve's summation order alone moved the tip error at rtol 1e-4 from 1.5e-4 to 4.4e-5 l0), hence the margin.
A tenth of the same deployment at N = 12, planar and 3-D, within 1e-6 l0 at rtol 1e-6 (1.5e-8 and 1.9e-8
measured) and 1e-8 l0 at rtol 1e-8 (4.4e-11); one orbit of the 80 km fixed-length case (N = 12, L = 3 uniform,
full aerodynamics, tip kick 0.1 m/s) within 1e-6 l0 at rtol 1e-6 (3.5e-10) and 1e-8 l0 at rtol 1e-8 (8.9e-12).
On global stencils W is dense (the same LU with a full band): one orbit of the default grid (N = 20 Chebyshev,
3-D, 80 km, 0.1 m/s kick) at rtol 1e-6, atol 1e-9 took 2.9e4 steps and 3.7 s, tip 3.2e-10 l0 from dopri5 at
rtol 1e-11 (radau at the same tolerances: 1.5e4 steps, 9.7 s, 2.6e-12 l0).
"""

from __future__ import annotations

import types

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..kernels import COMPILE_ERRORS, CompiledRhs, compile_failed, jit, tether_rhs
from .base import IntegrationError, RhsFunction, Stepper, checked_tolerances, starting_step

#: ROS34PW2 (Rang & Angermann 2005): gamma, alpha_ij, gamma_ij (i > j), b and the embedded b-hat.
GAMMA = 4.3586652150845900e-01
ALPHA = np.array([
    [0.0, 0.0, 0.0, 0.0],
    [8.7173304301691801e-01, 0.0, 0.0, 0.0],
    [8.4457060015369423e-01, -1.1299064236484185e-01, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
])  # fmt: skip
GAMMAS = np.array([
    [GAMMA, 0.0, 0.0, 0.0],
    [-8.7173304301691801e-01, GAMMA, 0.0, 0.0],
    [-9.0338057013044082e-01, 5.4180672388095326e-02, GAMMA, 0.0],
    [2.4212380706095346e-01, -1.2232505839045147e00, 5.4526025533510214e-01, GAMMA],
])  # fmt: skip
B = np.array([2.4212380706095346e-01, -1.2232505839045147e00, 1.5452602553351020e00, 4.3586652150845900e-01])
B_EMBEDDED = np.array([3.7810903145819369e-01, -9.6042292212423178e-02, 0.5, 2.1793326075422950e-01])
STAGES = 4
#: The transformed coefficients (Hairer & Wanner IV.7): a = alpha Gamma^-1, c = 1/gamma - Gamma^-1 (strictly
#: lower), m = b Gamma^-1 and the error weights (b - b-hat) Gamma^-1.
_GAMMA_INVERSE = np.linalg.inv(GAMMAS)
TA = ALPHA @ _GAMMA_INVERSE
TC = np.tril(np.diag(np.full(STAGES, 1.0 / GAMMA)) - _GAMMA_INVERSE, -1)
TM = B @ _GAMMA_INVERSE
TE = (B - B_EMBEDDED) @ _GAMMA_INVERSE
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 5.0
#: The step-size control's exponents: Lund's stabilization as in `dormand_prince`, SAFETY err^-(1/3 - 0.75 BETA)
#: err_old^BETA for the embedded order 2.  On the N = 40 deployment at rtol 1e-4 it cut the rejected steps from
#: 229 of 851 attempts (BETA = 0) and 207 of 863 (0.04) to 138 of 883 (0.08), at equal cost.
BETA = 0.08
ERROR_EXPONENT = -(1.0 / 3.0 - 0.75 * BETA)
REJECTION_EXPONENT = -1.0 / 3.0
#: err_old before the first step.
INITIAL_ERROR = 1e-4
#: W is factored again when the step leaves [h_W / STEP_BAND, h_W * STEP_BAND] of the step it was formed at.
#: J is formed again after JACOBIAN_AGE accepted steps (and after a rejected one).  The further A is from J, the
#: larger the error (W-methods keep the order, not the error constant): on the N = 40 deployment at rtol 1e-5
#: (BETA = 0), a fresh J every step took 1412 steps (235 rejected), JACOBIAN_AGE 10 with STEP_BAND 1.2 1647
#: (473), 20 with 1.5 1785 (541), and J kept over rejections, 50 with 1.5, 3056 (1168); 5 with 1.2 saved 1 % of
#: the steps and cost more Jacobians.
STEP_BAND = 1.2
JACOBIAN_AGE = 10
#: Relative increment of the forward differences (the square root of the float resolution), on max(|y_j|, 1).
DIFFERENCE_STEP = 1.4901161193847656e-08
MIN_STEP_ULPS = 10.0
#: The loop's status codes: running, step size below the float resolution, non-finite state, W singular.
RUNNING, STEP_COLLAPSED, NOT_FINITE, SINGULAR = 0, 1, 2, 3


def _band_factor(a, piv, first, last, kl, ku):
    """LU with partial pivoting of the block a[first:last, first:last] (in place), whose non-zeros lie within
    kl sub- and ku super-diagonals, LINPACK's layout: the multipliers of column k stay in place, U takes
    kl + ku super-diagonals; piv[k] the row swapped with row k.  False on a zero pivot."""
    for k in range(first, last):
        below = min(last - 1, k + kl)
        right = min(last - 1, k + kl + ku)
        p = k
        for i in range(k + 1, below + 1):
            if abs(a[i, k]) > abs(a[p, k]):
                p = i
        piv[k] = p
        if p != k:
            for j in range(k, right + 1):
                a[k, j], a[p, j] = a[p, j], a[k, j]
        pivot = a[k, k]
        if pivot == 0.0:
            return False
        for i in range(k + 1, below + 1):
            m = a[i, k] / pivot
            a[i, k] = m
            if m != 0.0:
                for j in range(k + 1, right + 1):
                    a[i, j] -= m * a[k, j]
    return True


def _band_solve(a, piv, first, last, kl, ku, b):
    """Solve with the factors of `_band_factor` of a[first:last, first:last], b[first:last] in place."""
    for k in range(first, last):
        p = piv[k]
        if p != k:
            b[k], b[p] = b[p], b[k]
        bk = b[k]
        if bk != 0.0:
            for i in range(k + 1, min(last - 1, k + kl) + 1):
                b[i] -= a[i, k] * bk
    for k in range(last - 1, first - 1, -1):
        total = b[k]
        for j in range(k + 1, min(last - 1, k + kl + ku) + 1):
            total -= a[k, j] * b[j]
        b[k] = total / a[k, k]


def _factor_bordered(jac, h_gamma, lu, piv, packed, size, kl, ku):
    """W = I - h gamma J (J in the factoring order) factored for `_solve_bordered`: the tether block's banded
    LU in lu[:size, :size], packed row by row for the solves (packed[k, :kl] the multipliers of column k,
    packed[k, kl] 1 / U_kk, packed[k, kl + 1 : 2 kl + ku + 1] the rest of U's row k, then Z = B^-1 E, the
    border columns eliminated), the border rows F in lu[size:, :size] and the LU of the Schur complement
    G - F Z in lu[size:, size:] (its pivots after size in piv).  False when W is singular."""
    n = jac.shape[0]
    width = 2 * kl + ku + 1
    for i in range(size):
        for j in range(max(0, i - kl), min(size, i + kl + ku + 1)):
            lu[i, j] = -h_gamma * jac[i, j]
        lu[i, i] += 1.0
    if not _band_factor(lu, piv, 0, size, kl, ku):
        return False
    for k in range(size):
        for i in range(kl):
            packed[k, i] = lu[k + 1 + i, k] if k + 1 + i < size else 0.0
        packed[k, kl] = 1.0 / lu[k, k]
        for j in range(kl + ku):
            packed[k, kl + 1 + j] = lu[k, k + 1 + j] if k + 1 + j < size else 0.0
    if n == size:
        return True
    column = np.empty(n)
    for c in range(size, n):
        for i in range(size):
            column[i] = -h_gamma * jac[i, c]
        _packed_solve(packed, piv, size, kl, ku, column)
        for i in range(size):
            packed[i, width + c - size] = column[i]
    for r in range(size, n):
        for j in range(size):
            lu[r, j] = -h_gamma * jac[r, j]
        for c in range(size, n):
            total = (1.0 if r == c else 0.0) - h_gamma * jac[r, c]
            for j in range(size):
                total -= lu[r, j] * packed[j, width + c - size]
            lu[r, c] = total
    return _band_factor(lu, piv, size, n, n - size - 1, n - size - 1)


def _packed_solve(packed, piv, size, kl, ku, b):
    """Solve with the tether block's packed factors, b[:size] in place (U's rows summed in two halves, two
    independent chains of additions: a fifth faster measured)."""
    for k in range(size):
        p = piv[k]
        if p != k:
            b[k], b[p] = b[p], b[k]
        bk = b[k]
        row = packed[k]
        for i in range(min(kl, size - 1 - k)):
            b[k + 1 + i] -= row[i] * bk
    for k in range(size - 1, -1, -1):
        row = packed[k]
        stop = min(kl + ku, size - 1 - k)
        even = 0.0
        odd = 0.0
        for j in range(0, stop - 1, 2):
            even += row[kl + 1 + j] * b[k + 1 + j]
            odd += row[kl + 2 + j] * b[k + 2 + j]
        if stop % 2:
            even += row[kl + stop] * b[k + stop]
        b[k] = (b[k] - even - odd) * row[kl]


def _solve_bordered(lu, piv, packed, size, kl, ku, b):
    """x with W x = b from the factors of `_factor_bordered` (b, in the factoring order, is overwritten)."""
    n = b.size
    _packed_solve(packed, piv, size, kl, ku, b)
    if n == size:
        return b
    width = 2 * kl + ku + 1
    for r in range(size, n):
        total = b[r]
        for j in range(size):
            total -= lu[r, j] * b[j]
        b[r] = total
    _band_solve(lu, piv, size, n, n - size - 1, n - size - 1, b)
    for i in range(size):
        total = b[i]
        for c in range(size, n):
            total -= packed[i, width + c - size] * b[c]
        b[i] = total
    return b


def _factor_dense(jac, h_gamma, lu, piv, packed, size, kl, ku):
    """The reference's factorization: W = I - h gamma J by scipy's dense LU (packed, size, kl, ku unused)."""
    w = np.eye(jac.shape[0]) - h_gamma * jac
    factors, pivots = scipy.linalg.lu_factor(w, check_finite=False)
    lu[:] = factors
    piv[:] = pivots
    return bool(np.all(np.diag(factors) != 0.0))


def _solve_dense(lu, piv, packed, size, kl, ku, b):
    return scipy.linalg.lu_solve((lu, piv), b, check_finite=False)


def _rhs_numpy(fun, y):
    return fun(y)


def _jacobian_any(data, y, f, jac, colouring):
    """Forward differences of the right-hand side (global `_rhs`) over the column colouring into jac (in the
    factoring order): one evaluation a colour.  colouring: (columns, column starts per colour, entry rows,
    entry columns, entry starts per colour, factoring position of every state index)."""
    columns, column_start, rows, cols, entry_start, position = colouring
    delta = np.empty(y.size)
    for colour in range(column_start.size - 1):
        shifted = y.copy()
        for k in range(column_start[colour], column_start[colour + 1]):
            j = columns[k]
            shifted[j] = y[j] + DIFFERENCE_STEP * max(abs(y[j]), 1.0)
            delta[j] = shifted[j] - y[j]
        g = _rhs(data, shifted)
        for e in range(entry_start[colour], entry_start[colour + 1]):
            i, j = rows[e], cols[e]
            jac[position[i], position[j]] = (g[i] - f[i]) / delta[j]
    return column_start.size - 1


def _attempt_any(data, y, f, h, lu, piv, packed, ordering, size, kl, ku, rtol, atol):
    """One step of length h from (y, f = f(y)) with the factored W (global `_rhs`, `_solve`): (y_new, error norm)."""
    n = y.size
    u = np.zeros((STAGES, n))
    stage = np.empty(n)
    for i in range(STAGES):
        if i == 0:
            g = f
        else:
            stage[:] = y
            for j in range(i):
                stage += TA[i, j] * u[j]
            g = _rhs(data, stage)
        r = h * GAMMA * g
        for j in range(i):
            r += GAMMA * TC[i, j] * u[j]
        x = _solve(lu, piv, packed, size, kl, ku, r[ordering])
        for k in range(n):
            u[i, ordering[k]] = x[k]
    y_new = y.copy()
    squares = 0.0
    for k in range(n):
        total = 0.0
        error = 0.0
        for j in range(STAGES):
            total += TM[j] * u[j, k]
            error += TE[j] * u[j, k]
        y_new[k] += total
        squares += (error / (atol + rtol * max(abs(y[k]), abs(y_new[k])))) ** 2
    return y_new, np.sqrt(squares / n)


def _steps_any(data, y, f, t, t_limit, control, counts, jac, lu, piv, packed, ordering, size, kl, ku, colouring,
               rtol, atol, max_steps):  # fmt: skip
    """Accepted steps toward t_limit (the last lands on it), at most max_steps, over the globals `_rhs`,
    `_jacobian`, `_factor`, `_attempt` (this code over other globals for numpy, as `dormand_prince._steps`).
    control = [h, h_W (0: W not factored), accepted steps since J was formed (-1: J not formed), the last
    accepted error norm], counts
    = [accepted, rejected, evaluations, Jacobians, factorizations], both updated in place.  Returns
    (y, f, t, status), status one of RUNNING, STEP_COLLAPSED, NOT_FINITE, SINGULAR."""
    accepted = 0
    h = control[0]
    while accepted < max_steps and t < t_limit:
        after_rejection = False
        while True:
            if h < MIN_STEP_ULPS * (np.nextafter(t, np.inf) - t):
                control[0] = h
                return y, f, t, STEP_COLLAPSED
            lands = h >= t_limit - t
            step = t_limit - t if lands else h
            if control[2] < 0 or control[2] >= JACOBIAN_AGE:
                counts[2] += _jacobian(data, y, f, jac, colouring)
                counts[3] += 1
                control[2] = 0
                control[1] = 0.0
            if not (control[1] / STEP_BAND <= step <= control[1] * STEP_BAND):
                counts[4] += 1
                control[1] = step
                if not _factor(jac, step * GAMMA, lu, piv, packed, size, kl, ku):
                    control[0] = step
                    return y, f, t, SINGULAR
            y_new, error = _attempt(data, y, f, step, lu, piv, packed, ordering, size, kl, ku, rtol, atol)
            counts[2] += STAGES - 1
            if not np.all(np.isfinite(y_new)):
                control[0] = step
                return y_new, f, t + step, NOT_FINITE
            if error <= 1.0:
                error = max(error, INITIAL_ERROR)
                factor = min(MAX_FACTOR, max(MIN_FACTOR, SAFETY * error**ERROR_EXPONENT * control[3] ** BETA))
                control[3] = error
                h = step * (min(1.0, factor) if after_rejection else factor)
                t = t_limit if lands else t + step
                y = y_new
                f = _rhs(data, y)
                counts[2] += 1
                control[2] += 1
                accepted += 1
                counts[0] += 1
                break
            # a non-finite error with a finite state (overflow in the norm) shrinks like a large one
            h = step * (max(MIN_FACTOR, SAFETY * error**REJECTION_EXPONENT) if np.isfinite(error) else MIN_FACTOR)
            if control[2] > 0:
                control[2] = JACOBIAN_AGE  # a stale J may be the cause: formed again at y
            after_rejection = True
            counts[1] += 1
    control[0] = h
    return y, f, t, RUNNING


def _numpy_twin(function, name):
    """function's code over the numpy right-hand side and scipy's dense LU (the reference path)."""
    names = {"_rhs": _rhs_numpy, "_solve": _solve_dense, "_factor": _factor_dense}
    namespace = {**globals(), **names}
    return types.FunctionType(function.__code__, namespace, name)


_jacobian_numpy = _numpy_twin(_jacobian_any, "_jacobian_numpy")
_attempt_numpy = _numpy_twin(_attempt_any, "_attempt_numpy")
_steps_numpy = types.FunctionType(
    _steps_any.__code__,
    {**globals(), "_rhs": _rhs_numpy, "_jacobian": _jacobian_numpy, "_factor": _factor_dense,
     "_attempt": _attempt_numpy},
    "_steps_numpy",
)  # fmt: skip
#: The compiled twins, over the compiled tether right-hand side (None without numba).
_rhs = tether_rhs
_band_factor = jit(_band_factor) or _band_factor
_band_solve = jit(_band_solve) or _band_solve
_factor = jit(_factor_bordered) or _factor_bordered
_packed_solve = jit(_packed_solve) or _packed_solve
_solve = jit(_solve_bordered) or _solve_bordered
_jacobian = jit(_jacobian_any) if tether_rhs is not None else None
_attempt = jit(_attempt_any) if tether_rhs is not None else None
_steps_compiled = jit(_steps_any) if tether_rhs is not None else None


def factoring_order(layout_nodes: int, blocks: int, size: int) -> NDArray[np.int64]:
    """State indices in the factoring order: the `blocks` coordinates of each of the layout's nodes together
    (node by node), then the states after the layout's (the reel's)."""
    nodes = np.arange(layout_nodes)
    interleaved = (np.arange(blocks)[None, :] * layout_nodes + nodes[:, None]).ravel()
    return np.concatenate((interleaved, np.arange(blocks * layout_nodes, size))).astype(np.int64)


class RosenbrockW(Stepper):
    """ROS34PW2 with error control and a W matrix kept over many steps (see the module)."""

    name = "rosw3"

    def __init__(
        self,
        fun: RhsFunction,
        t0: float,
        y0: NDArray[np.float64],
        rtol: float = 1e-8,
        atol: float = 1e-10,
        kernel: CompiledRhs | None = None,
        pattern: tuple[NDArray, NDArray, NDArray, int] | None = None,
        ordering: NDArray[np.int64] | None = None,
        border: int = 0,
    ) -> None:
        """pattern: (rows, cols, colour, colours) of the Jacobian's non-zeros (`TetherModel.jacobian_pattern`;
        None: dense); ordering: the factoring order of the state (None: as it is), its last `border` entries
        eliminated through their Schur complement."""
        super().__init__(fun, t0, y0)
        self.rtol, self.atol = checked_tolerances(rtol, atol)
        self.kernel = kernel if kernel is not None and kernel.function is tether_rhs else None
        n = self.y.size
        self.ordering = np.arange(n, dtype=np.int64) if ordering is None else np.asarray(ordering, dtype=np.int64)
        if sorted(self.ordering.tolist()) != list(range(n)) or not 0 <= border < n:
            raise ValueError("ordering: must be a permutation of the state's indices, border within it")
        self._size = n - border
        self._colouring, self._kl, self._ku = self._prepare(pattern)
        self._jac = np.zeros((n, n))
        self._lu = np.zeros((n, n))
        self._piv = np.zeros(n, dtype=np.int64)
        self._packed = np.zeros((n, 2 * self._kl + self._ku + 1 + border))
        self._counts = np.zeros(5, dtype=np.int64)
        self._f = self.fun(self.t, self.y)
        first = starting_step(self.fun, self.t, self.y, self._f, 2, self.rtol, self.atol)  # the embedded order 2
        self._control = np.array([first, 0.0, -1.0, INITIAL_ERROR])

    def _prepare(self, pattern: tuple | None) -> tuple[tuple, int, int]:
        """The colouring's arrays for `_jacobian_any` and the tether block's band in the factoring order."""
        n = self.y.size
        if pattern is None:
            rows, cols = (a.ravel() for a in np.indices((n, n)))
            colour, count = np.arange(n), n
        else:
            rows, cols, colour, count = pattern
            rows, cols, colour = (np.asarray(a, dtype=np.int64) for a in (rows, cols, colour))
        position = np.empty(n, dtype=np.int64)
        position[self.ordering] = np.arange(n)
        by_colour = np.argsort(colour, kind="stable")
        column_start = np.searchsorted(colour[by_colour], np.arange(count + 1)).astype(np.int64)
        entries = np.argsort(colour[cols], kind="stable")
        entry_start = np.searchsorted(colour[cols][entries], np.arange(count + 1)).astype(np.int64)
        rows, cols = rows[entries].astype(np.int64), cols[entries].astype(np.int64)
        colouring = (by_colour.astype(np.int64), column_start, rows, cols, entry_start, position)
        inside = (position[rows] < self._size) & (position[cols] < self._size)
        offsets = position[rows[inside]] - position[cols[inside]]
        kl = int(max(0, offsets.max(initial=0)))
        ku = int(max(0, -offsets.min(initial=0)))
        return colouring, kl, ku

    @property
    def step_size(self) -> float:
        return float(self._control[0])

    @property
    def rejected(self) -> int:
        return int(self._counts[1])

    @property
    def njev(self) -> int:
        """Jacobians formed (by forward differences over the colouring)."""
        return int(self._counts[3])

    @property
    def nlu(self) -> int:
        """Factorizations of W."""
        return int(self._counts[4])

    def _step_impl(self, t_limit: float) -> None:
        self._run(t_limit, 1)

    def step_toward(self, t_limit: float, max_steps: int) -> int:
        if self.status != "running":
            raise IntegrationError(f"{self.name}: cannot step a {self.status} integration ({self.message})")
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # a blow-up is reported below
            steps = self._run(t_limit, max_steps)
        self._check(steps)
        return steps

    def _run(self, t_limit: float, max_steps: int) -> int:
        accepted_before = int(self._counts[0])
        evaluations_before = int(self._counts[2])
        args = (self.y, self._f, self.t, t_limit, self._control, self._counts, self._jac, self._lu, self._piv,
                self._packed, self.ordering, self._size, self._kl, self._ku, self._colouring, self.rtol, self.atol,
                max_steps)  # fmt: skip
        result = None
        if self.kernel is not None:
            try:
                result = _steps_compiled(self.kernel.data, *args)
            except COMPILE_ERRORS as error:
                compile_failed("the Rosenbrock-W loop", error)
                self.kernel = None
        if result is None:
            result = _steps_numpy(self._counted_fun, *args)
        else:
            self.nfev += int(self._counts[2]) - evaluations_before
        self.y, self._f, self.t, status = result
        accepted = int(self._counts[0]) - accepted_before
        if status in (STEP_COLLAPSED, SINGULAR):
            self.nsteps += accepted
            self.status = "failed"
            reason = ("step size {:.3g} below the float resolution" if status == STEP_COLLAPSED
                      else "W = I - h gamma J singular at step {:.3g}").format(self.step_size)  # fmt: skip
            self.message = f"{reason} at {self.time_text(self.t)}"
            raise IntegrationError(f"{self.name}: {self.message}")
        return accepted + (status == NOT_FINITE)  # a non-finite step is counted for _check to report

    def _counted_fun(self, y: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.fun(self.t, y)
