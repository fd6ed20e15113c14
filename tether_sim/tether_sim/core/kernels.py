"""Compiled right-hand side of the discretized model (numba), the numpy path's fast twin.

`TetherModel.rhs` in numpy is the reference: it is vectorized over batches of (complex) states
for the exact Jacobian, and every model variant has it.  For a single real state its cost is
fixed by numpy's per-call overhead (about 40 array operations of 40 elements each), which
bounds an explicit integration to a few thousand steps per second.  The kernel here evaluates
the same eqs. (14)-(17) for one real state in one compiled loop over the nodes, with the DQ
matrices in compressed sparse rows (L entries a row for local stencils), and the Runge-Kutta
loops of `steppers.runge_kutta4` and `steppers.dormand_prince` advance it without returning to
Python.

It covers the planar and the 3-D model in both readings with tether drag, subsatellite drag, both
damping models and the slack ramp over a tabulated atmosphere, and the tether reeled at the Shuttle
(`TetherModel._rhs_reeled`: the transport terms on eta = s0 / l(t) and every reel law of `REEL_CODES`,
its parameters passed as numbers); other configurations (the massless tether, a reel law without a
code here, another `Atmosphere`) use numpy.  The tests hold the two paths equal to round-off.
Without numba installed, `AVAILABLE` is False and everything runs on numpy; a numba that cannot
compile a kernel warns, and numpy runs.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .atmosphere import TabulatedAtmosphere
from .reel import PROFILE_GAIN, ScaledReel

if TYPE_CHECKING:
    from .model import TetherModel

try:
    import numba
    from numba.core.errors import NumbaError
except ImportError:  # pragma: no cover - exercised where numba is absent
    numba = None
    NumbaError = None

#: True when the compiled kernels can be used.
AVAILABLE = numba is not None
#: What a numba that cannot compile a kernel raises (another version than the tested one, say):
#: the caller then goes on with numpy.
COMPILE_ERRORS: tuple[type[BaseException], ...] = (NumbaError,) if NumbaError is not None else ()


def compile_failed(what: str, error: BaseException) -> None:
    """Warn that a compiled path failed to compile and numpy takes over."""
    warnings.warn(f"{what}: numba could not compile it ({type(error).__name__}); numpy is used", RuntimeWarning,
                  stacklevel=3)  # fmt: skip


READING_CODES = {"paper": 0, "consistent": 1}
DAMPING_CODES = {"paper": 0, "kelvin_voigt": 1}
#: The reel laws the kernel evaluates (`_reel_acceleration`), by `ReelLaw.kind`; -1: a fixed length.
#: A law without a code here is evaluated by numpy.
REEL_CODES = {"rate": 0, "exponential": 1, "to": 2, "tension": 3, "follow": 4, "hold": 5}
NO_REEL = -1
#: The `ScaledReel` fields the kernel reads, in the order of its parameter array, then PROFILE_GAIN and the
#: rate follower's response time.
REEL_PARAMETERS = ("rate", "exponential", "target", "acceleration", "tension", "gain", "damping", "tension_min",
                   "tension_max", "inertia")  # fmt: skip


def jit(function: Any) -> Any:
    """numba.njit with an on-disk cache (compiled once per installation), or None without numba.

    error_model "numpy": a division by zero gives inf or nan, as in the numpy reference, instead of raising
    (the non-finite result is then reported as any other: no equilibrium, a failed step)."""
    if numba is None:
        return None
    return numba.njit(cache=True, nogil=True, error_model="numpy")(function)


@dataclass(frozen=True)
class CompiledRhs:
    """A compiled right-hand side: `function(data, state) -> d state / dt` for one real state."""

    function: Any
    data: tuple


def _csr(matrix: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """(indptr, indices, values) of the non-zeros of a dense matrix."""
    rows, cols = np.nonzero(matrix)
    indptr = np.zeros(matrix.shape[0] + 1, dtype=np.int64)
    np.add.at(indptr, rows + 1, 1)
    return np.cumsum(indptr), cols.astype(np.int64), np.ascontiguousarray(matrix[rows, cols], dtype=np.float64)


def reel_data(reel: ScaledReel | None) -> tuple[int, NDArray[np.float64]]:
    """(code, parameters) of a reel law for the kernel: REEL_CODES[kind] and the REEL_PARAMETERS' values with
    PROFILE_GAIN and the follower's response last; (NO_REEL, zeros) at a fixed length.  The same types either
    way: one compiled kernel."""
    if reel is None:
        return NO_REEL, np.zeros(len(REEL_PARAMETERS) + 2)
    values = [*(float(getattr(reel, name)) for name in REEL_PARAMETERS), PROFILE_GAIN, float(reel.response)]
    return REEL_CODES[reel.kind], np.array(values)


@lru_cache(maxsize=32)
def _grid_data(nodes: int, stencil: int, distribution: str) -> tuple[tuple[NDArray[Any], ...], ...]:
    """The kernel's arrays of one grid (built once per process): the CSR parts of D on the moving nodes (node 1
    is fixed), of D at the interior nodes, of D^T (the weak form) and of the interval integrals (C f)_k, the
    running sum of a banded matrix; s0 of the moving nodes and the quadrature weights; and d/d eta at the
    moving nodes' Shuttle column, and the CSR parts and Shuttle column of the outflow operator (the reel's
    transport term while paying out and while retrieving)."""
    from .model import grid_operators, outflow_operator

    s0, derivative, cumulative = grid_operators(nodes, stencil, distribution)  # type: ignore[arg-type]
    outflow = outflow_operator(nodes, stencil, distribution)  # type: ignore[arg-type]
    intervals = np.diff(np.asarray(cumulative), axis=0)
    operators = (
        *_csr(derivative[:, 1:]),
        *_csr(derivative[1:-1]),
        *_csr(derivative[:, 1:].T.copy()),
        *_csr(intervals),
        np.ascontiguousarray(s0[1:]),
        np.ascontiguousarray(cumulative[-1]),
    )
    shuttle, outflow_shuttle = np.ascontiguousarray(derivative[1:, 0]), np.ascontiguousarray(outflow[1:, 0])
    return operators, (shuttle, *_csr(outflow[:, 1:]), outflow_shuttle)


def compile_rhs(model: TetherModel) -> CompiledRhs | None:
    """The compiled twin of model.rhs, or None where the kernel does not cover the model."""
    if (not AVAILABLE or model.options.massless_tether or type(model.atmosphere) is not TabulatedAtmosphere
            or (model.reel is not None and model.reel.kind not in REEL_CODES)):  # fmt: skip
        return None
    pi, p, atmosphere = model.products, model.parameters, model.atmosphere
    d = model.discretization
    scalars = np.array([
        pi.Pi_S, pi.Pi_M, pi.Pi_omega, pi.Pi_l, model.tether_drag_coefficient, model.tip_drag_coefficient,
        model.damping_coefficient,
        p.altitude_m, p.length_m, p.sea_level_density_kg_m3, model.slack_width,
    ])  # fmt: skip
    operators, transport = _grid_data(d.nodes, d.stencil_size, d.distribution)
    data = (
        READING_CODES[model.options.reading],
        0 if model.options.planar else 1,
        DAMPING_CODES[model.options.damping_model],
        scalars,
        *operators,
        np.ascontiguousarray(model.node_masses),
        atmosphere.altitude_m,
        atmosphere.log_density,
        atmosphere.segment_slope,
        *reel_data(model.scaled_reel),
        *transport,
    )
    try:  # compiles on first use (then loads from the cache): a numba that cannot compile it is left out
        state = np.zeros(model.state_size)
        state[model.layout.block("x")] = model.s0[1:]
        if model.reel is not None:
            state[-2] = 1.0  # lambda = 1
        tether_rhs(data, state)
    except COMPILE_ERRORS as error:
        compile_failed("the right-hand side", error)
        return None
    return CompiledRhs(tether_rhs, data)


def _segment(h, j, table_altitude):
    """The table segment of altitude h, table[j] <= h < table[j + 1] clipped to [0, size - 2] (as
    TabulatedAtmosphere._segment), walked from segment j: the nodes come in order of altitude, so
    from one node to the next the walk is a step or none."""
    last = table_altitude.size - 2
    while j > 0 and h < table_altitude[j]:
        j -= 1
    while j < last and h >= table_altitude[j + 1]:
        j += 1
    return j


def _density(h, j, sea_level, table_altitude, table_log_rho, table_slope):
    """rho~ at altitude h (m) in segment j, eq. (16c), log-linear in the table."""
    return np.exp(table_log_rho[j] + table_slope[j] * (h - table_altitude[j])) / sea_level


def _reel_acceleration(code, parameters, length, rate, shuttle_tension):
    """lambda'' of the reel law `code` (REEL_CODES) at (lambda, lambda-dot, tau~_1): ScaledReel.acceleration_of,
    branch for branch, on the numbers of `reel_data`."""
    limit = parameters[0]
    if code == 0:  # constant rate
        return 0.0 * rate
    if code == 4 or code == 5:  # rate follower (hold: toward 0), |lambda''| <= a, time constant tau
        a = parameters[3]
        return a * np.tanh((limit - rate) / (a * parameters[11]))
    if code == 1:  # exponential, l-dot / l = k
        push = parameters[1] * rate
    elif code == 2:  # to a target length: a smooth profile, rate and acceleration bounded
        v, a = limit, parameters[3]
        command = v * np.tanh((parameters[2] - length) * a / (v * v))
        return a * np.tanh(parameters[10] * (command - rate) / v)
    else:  # tension control, T_c = T_N + K_l (lambda - lambda_c) + K_d lambda-dot within [T_min, T_max]
        command = parameters[4] + parameters[5] * (length - parameters[2]) + parameters[6] * rate
        if command < parameters[7]:
            command = parameters[7]
        if command > parameters[8]:
            command = parameters[8]
        push = (shuttle_tension - command) / parameters[9]
    if limit != 0.0 and ((rate >= limit and push > 0.0) or (rate <= -limit and push < 0.0)):
        return 0.0 * push  # ScaledReel._held: held at the rate limit
    return push


def _tether_rhs_impl(data, state):
    """d xi / dt of eqs. (14)-(17) for one real state: TetherModel._rhs_collocation (reading 0)
    or TetherModel._rhs_weak (reading 1), term for term, in loops over the nodes; spatial 1: the 3-D
    model (layout x, y, z, u, v, w), 0: the planar one (x, y, u, v).  A reel (reel_code >= 0, the paper's
    reading): TetherModel._rhs_reeled, the state's last two entries (lambda, lambda-dot), d/ds0 = (1/lambda)
    d/d eta and the transport terms.  The state is only read."""
    (reading, spatial, damping_model, scalars, df_p, df_i, df_v, di_p, di_i, di_v, dt_p, dt_i, dt_v, ci_p, ci_i, ci_v,
     s0_free, weights, masses, table_altitude, table_log_rho, table_slope, reel_code, reel_parameters,
     exit_column, do_p, do_i, do_v, outflow_exit) = data  # fmt: skip
    pi_s, pi_m, pi_omega, pi_l = scalars[0], scalars[1], scalars[2], scalars[3]
    tether_drag, tip_drag, damping = scalars[4], scalars[5], scalars[6]
    altitude, length, slack_width = scalars[7], scalars[8], scalars[10]
    n = s0_free.size
    count = n + 1
    dims = 3 if spatial else 2
    z0 = 2 * n  # offsets of the blocks in the state (layout.StateLayout)
    u0, v0, w0 = dims * n, (dims + 1) * n, (dims + 2) * n
    size = 2 * dims * n  # the tether's entries; a reel's two follow them
    reeled = reel_code >= 0
    reel_length = state[size] if reeled else 1.0  # lambda
    reel_rate = state[size + 1] if reeled else 0.0  # lambda-dot

    # Tension field at all N nodes (TetherModel._tension_field): dr/ds0, 1 + eps, tau (slack ramp last).
    work = np.zeros((10, count))  # one allocation for the node fields below
    xs, ys, zs, inverse_stretch, tension, rate = work[0], work[1], work[2], work[3], work[4], work[5]
    fx, fy, fz = work[6], work[7], work[8]
    for r in range(count):
        dx = 0.0
        dy = 0.0
        dz = 0.0
        du = 0.0
        dv = 0.0
        dw = 0.0
        for k in range(df_p[r], df_p[r + 1]):
            j = df_i[k]
            w = df_v[k]
            dx += w * (state[j] - reel_length * s0_free[j])  # off the vertical lambda eta (s0 at a fixed length)
            dy += w * state[n + j]
            if spatial:
                dz += w * state[z0 + j]
            if damping != 0.0:
                du += w * state[u0 + j]
                dv += w * state[v0 + j]
                if spatial:
                    dw += w * state[w0 + j]
        if reeled:  # d/ds0 = (1/lambda) d/d eta
            dx /= reel_length
            dy /= reel_length
            dz /= reel_length
        xr = 1.0 + dx
        square = xr * xr + dy * dy
        transverse = dy * dy
        if spatial:
            square += dz * dz
            transverse += dz * dz
        sr = np.sqrt(square)
        xs[r] = xr
        ys[r] = dy
        zs[r] = dz
        inverse_stretch[r] = 1.0 / sr
        tension[r] = pi_s * ((dx * (2.0 + dx) + transverse) / (sr + 1.0))
        if damping != 0.0:
            dot = xr * du + dy * dv
            if spatial:
                dot += dz * dw
            rate[r] = dot / sr  # eps-dot
            if damping_model == 1:  # Kelvin-Voigt: tau += Pi_d eps-dot
                tension[r] += damping * rate[r]
    if damping != 0.0 and damping_model == 0:  # paper: tau += Pi_d C eps-dot (s-dot), C the running sum
        running = 0.0
        for r in range(1, count):
            for k in range(ci_p[r - 1], ci_p[r]):
                running += ci_v[k] * rate[ci_i[k]]
            tension[r] += damping * running
    if slack_width != 0.0:  # model.slack_ramp
        for r in range(count):
            t = tension[r]
            if t <= -slack_width:
                tension[r] = 0.0
            elif t < slack_width:
                tension[r] = (t + slack_width) * (t + slack_width) / (4.0 * slack_width)

    out = np.empty(size + 2 if reeled else size)
    out[: dims * n] = state[u0:size]  # d(x, y[, z])/dt = (u, v[, w])
    outer = 1.0 / reel_length if reeled else 1.0  # the outer d/ds0 of eqs. (14)-(15) on eta
    if reading == 0:  # tau dr/ds at every node
        for r in range(count):
            q = tension[r] * inverse_stretch[r]
            fx[r] = q * xs[r]
            fy[r] = q * ys[r]
            fz[r] = q * zs[r]
    else:  # W tau dr/ds for the weak form
        for r in range(count):
            q = weights[r] * tension[r] * inverse_stretch[r]
            fx[r] = q * xs[r]
            fy[r] = q * ys[r]
            fz[r] = q * zs[r]
    need_density = tether_drag != 0.0 or tip_drag != 0.0
    segment = _segment(altitude, 0, table_altitude)  # the Shuttle's, where the walk starts
    for i in range(n):
        x, u, v = state[i], state[u0 + i], state[v0 + i]
        z = state[z0 + i] if spatial else 0.0
        w = state[w0 + i] if spatial else 0.0
        ax = 2.0 * v + 3.0 * x  # gravity gradient and Coriolis
        ay = -2.0 * u
        az = -z
        wind = v - pi_omega * (pi_l - x)  # eq. (9); the air has no out-of-plane velocity
        horizontal = wind * wind + w * w
        rho_speed = 0.0  # rho~ V~
        if need_density and (tether_drag != 0.0 or i == n - 1):
            h = altitude - x * length
            segment = _segment(h, segment, table_altitude)
            rho = _density(h, segment, scalars[9], table_altitude, table_log_rho, table_slope)
            rho_speed = rho * np.sqrt(horizontal + u * u)
        drag_y = -rho_speed * wind  # TetherModel._tether_drag over Pi_A sin(theta)
        drag_z = -rho_speed * w
        # sin(theta) |dr/ds0| = |dr/ds0 x W| / |W| (in the plane: dx/ds0)
        if tether_drag != 0.0 and spatial and i < n - 1 + reading:
            cross = ys[i + 1] * w - zs[i + 1] * wind
            normal = np.sqrt((cross * cross + xs[i + 1] * xs[i + 1] * horizontal) / horizontal)
        else:
            normal = xs[i + 1]
        if reading == 0:  # collocation: eqs. (14)-(15) at nodes 2..N-1, (17) at node N
            if i < n - 1:
                gx = 0.0
                gy = 0.0
                gz = 0.0
                for k in range(di_p[i], di_p[i + 1]):
                    gx += di_v[k] * fx[di_i[k]]
                    gy += di_v[k] * fy[di_i[k]]
                    if spatial:
                        gz += di_v[k] * fz[di_i[k]]
                if reeled:
                    gx *= outer
                    gy *= outer
                    gz *= outer
                ax += gx * inverse_stretch[i + 1]
                ay += gy * inverse_stretch[i + 1]
                az += gz * inverse_stretch[i + 1]
                if tether_drag != 0.0:
                    ay += tether_drag * (normal * inverse_stretch[i + 1]) * drag_y
                    az += tether_drag * (normal * inverse_stretch[i + 1]) * drag_z
            else:
                tip_x, tip_y, tip_z = 0.0, 0.0, 0.0
                if tip_drag != 0.0:  # eq. (17): -Pi_A Pi_C rho~_l V~_l (u~_l, v~_l - Pi_omega (Pi_l - x~_l), w~_l)
                    tip_x = -tip_drag * rho_speed * u
                    tip_y = -tip_drag * rho_speed * wind
                    tip_z = -tip_drag * rho_speed * w
                ax += pi_m * (tip_x - fx[n])
                ay += pi_m * (tip_y - fy[n])
                az += pi_m * (tip_z - fz[n])
        else:  # weak form: force -(D^T W tau dr/ds) on masses w_i (+ 1/Pi_M at the tip)
            gx = 0.0
            gy = 0.0
            gz = 0.0
            for k in range(dt_p[i], dt_p[i + 1]):
                gx -= dt_v[k] * fx[dt_i[k]]
                gy -= dt_v[k] * fy[dt_i[k]]
                if spatial:
                    gz -= dt_v[k] * fz[dt_i[k]]
            if tether_drag != 0.0:  # drag per unit current length x (1 + eps)
                gy += weights[i + 1] * (tether_drag * normal * drag_y)
                gz += weights[i + 1] * (tether_drag * normal * drag_z)
            if i == n - 1 and tip_drag != 0.0:
                gx -= tip_drag * rho_speed * u
                gy -= tip_drag * rho_speed * wind
                gz -= tip_drag * rho_speed * w
            ax += gx / masses[i]
            ay += gy / masses[i]
            az += gz / masses[i]
        if reeled:  # transport on the grid at d eta/dt = (1 - eta) l-dot / l; material leaves the reel at l-dot dr/ds0
            convect = (1.0 - s0_free[i]) * (reel_rate / reel_length)
            px = 0.0
            py = 0.0
            pz = 0.0
            pu = 0.0
            pv = 0.0
            pw = 0.0
            # d/d eta at node i + 2 over the moving nodes: the collocation's paying out, the outflow operator's
            # (upwind, TetherModel._rhs_reeled) retrieving
            retrieving = reel_rate < 0.0
            tp, ti, tv = (do_p, do_i, do_v) if retrieving else (df_p, df_i, df_v)
            for k in range(tp[i + 1], tp[i + 2]):
                j = ti[k]
                c = tv[k]
                px += c * state[j]
                py += c * state[n + j]
                pu += c * state[u0 + j]
                pv += c * state[v0 + j]
                if spatial:
                    pz += c * state[z0 + j]
                    pw += c * state[w0 + j]
            exit_rate = (outflow_exit[i] if retrieving else exit_column[i]) * reel_rate
            out[i] -= convect * px
            out[n + i] -= convect * py
            ax -= convect * (pu + exit_rate * xs[0])
            ay -= convect * (pv + exit_rate * ys[0])
            if spatial:
                out[z0 + i] -= convect * pz
                az -= convect * (pw + exit_rate * zs[0])
        out[u0 + i] = ax
        out[v0 + i] = ay
        if spatial:
            out[w0 + i] = az
    if reeled:
        out[size] = reel_rate
        out[size + 1] = _reel_acceleration(reel_code, reel_parameters, reel_length, reel_rate, tension[0])
    return out


if AVAILABLE:
    _segment = jit(_segment)
    _density = jit(_density)
    _reel_acceleration = jit(_reel_acceleration)
#: The compiled right-hand side, tether_rhs(data, state) (None without numba).
tether_rhs = jit(_tether_rhs_impl)
