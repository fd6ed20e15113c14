"""Steady state of the discretized model, eqs. (19)-(22).

The equilibrium is the root of the same right-hand side the simulation
integrates, with u = v = 0 (so the damping term vanishes): the accelerations
at the N - 1 moving nodes as functions of their positions.  The residual is
the largest dimensionless acceleration (units omega^2 l0).  Newton's method
with the exact Jacobian (kept over chord steps while they converge fast) and a
backtracking line search, from a straight vertical tether; if that fails,
continuation in the drag coefficients.

The 3-D model's equilibrium is the in-plane one with z = w = 0: nothing pushes the tether out of
the orbit plane (the air co-rotates in it), and restricted to z = w = 0 the 3-D right-hand side is
the planar one.  It is solved on the planar model of the same options and embedded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .model import Discretization, TetherModel, grid_operators
from .quadrature import interpolation_matrix

RESIDUAL_TOLERANCE = 1e-10
#: The residual of positions stored in double precision cannot fall below about
#: eps ||J|| ||x|| (J: the acceleration-position Jacobian, whose norm grows like Pi_S N^2 for
#: local stencils and Pi_S N^4 for the global one).  Newton stops at the larger of the tolerance
#: and this many times that floor.
FLOOR_FACTOR = 10.0
#: ... but never above this (dimensionless acceleration; the balance it resolves is of order 1).
FLOOR_CAP = 1e-4
#: Newton keeps its factored Jacobian while each step takes the residual below this fraction of the last
#: (from the straight guess at N = 12 to 60: 42 % fewer Jacobians for 80 % more right-hand sides, each some
#: hundred times cheaper, and at most 22 steps; along a stability map's mass axis, each point started from
#: the one before and its Jacobians, 0.7 Jacobians a point where there were 2.3).
REUSE_CONTRACTION = 0.3


class EquilibriumError(RuntimeError):
    """Newton's method did not reach the residual tolerance."""


class FactoredJacobian(NamedTuple):
    """The LU factors (LAPACK getrf) of the acceleration-position Jacobian at an iterate, with the
    Jacobian's infinity norm: what Newton's chord steps solve with, and a nearby configuration's Newton
    can start from (solve_equilibrium's `jacobian`)."""

    lu: NDArray[np.float64]
    pivots: NDArray[np.int32]
    norm: float


@dataclass(frozen=True)
class Equilibrium:
    """An equilibrium state and what a user reads off it (dimensionless and SI)."""

    state: NDArray[np.float64]
    residual: float  # largest acceleration, units omega^2 l0
    residual_floor: float  # its round-off level, see FLOOR_FACTOR
    iterations: int
    x: NDArray[np.float64]  # all N nodes, units of l0
    y: NDArray[np.float64]
    tension: NDArray[np.float64]  # units of m omega^2 l0^2
    stretched_length: float  # l / l0
    length_m: float
    tension_scale_n: float
    #: the factored Jacobian Newton took its last step with (an iterate near the root)
    newton_jacobian: FactoredJacobian | None = field(default=None, compare=False, repr=False)

    @property
    def tip_x(self) -> float:
        return float(self.x[-1])

    @property
    def tip_y(self) -> float:
        return float(self.y[-1])

    @property
    def angle_rad(self) -> float:
        """Angle of the Shuttle-subsatellite chord from the local vertical, positive behind (towards +y)."""
        return math.atan2(self.tip_y, self.tip_x)

    @property
    def tension_shuttle_n(self) -> float:
        return float(self.tension[0] * self.tension_scale_n)

    @property
    def tension_subsatellite_n(self) -> float:
        return float(self.tension[-1] * self.tension_scale_n)

    def summary(self) -> dict[str, float]:
        """The equilibrium in the keys of the `tether equilibrium --json` contract."""
        return {
            "x_l_m": self.tip_x * self.length_m,
            "y_l_m": self.tip_y * self.length_m,
            "x_l": self.tip_x,
            "y_l": self.tip_y,
            "angle_deg": math.degrees(self.angle_rad),
            "tension_shuttle_N": self.tension_shuttle_n,
            "tension_subsatellite_N": self.tension_subsatellite_n,
            "tension_shuttle": float(self.tension[0]),
            "tension_subsatellite": float(self.tension[-1]),
            "stretched_length_m": self.stretched_length * self.length_m,
            "residual": self.residual,
            "residual_floor": self.residual_floor,
            "newton_iterations": float(self.iterations),
        }


def straight_guess(model: TetherModel) -> NDArray[np.float64]:
    """Vertical tether with the uniform strain of the inextensible tension 3(1/Pi_M + 1/2)."""
    pi = model.products
    strain = 3.0 * (1.0 / pi.Pi_M + 0.5) / pi.Pi_S
    n = model.moving_nodes
    state = np.zeros(model.state_size)
    s0 = model.s0[-n:] if n > 1 else model.s0[-1:]
    state[:n] = s0 * (1.0 + strain)
    return state


def interpolated_guess(model: TetherModel, source: TetherModel, state: NDArray[np.float64]) -> NDArray[np.float64]:
    """A start for Newton on `model`: the positions of `source`'s state (another grid of the same tether,
    its equilibrium say) at `model`'s nodes, by `source`'s own interpolant (Lagrange polynomials over its
    L adjacent nodes), at rest."""
    coordinates = np.stack(source.node_coordinates(state)[: model.layout.dimensions], axis=1)
    values = _grid_interpolation(source.discretization, model.discretization, model.moving_nodes) @ coordinates
    guess = np.zeros(model.state_size)
    for k, name in enumerate(model.layout.positions):
        guess[model.layout.block(name)] = values[:, k]
    return guess


@lru_cache(maxsize=32)
def _grid_interpolation(source: Discretization, target: Discretization, moving: int) -> NDArray[np.float64]:
    """The interpolation matrix from every node of `source` to the last `moving` nodes of `target`
    (read-only, built once per pair of grids)."""
    nodes = grid_operators(source.nodes, source.stencil_size, source.distribution)[0]
    targets = grid_operators(target.nodes, target.stencil_size, target.distribution)[0][-moving:]
    matrix = interpolation_matrix(nodes, targets, source.stencil_size)
    matrix.setflags(write=False)
    return matrix


def solve_started_from(
    model: TetherModel, source: TetherModel, state: NDArray[np.float64], jacobian: FactoredJacobian | None = None
) -> Equilibrium:
    """solve_equilibrium of `model` started from another model's equilibrium `state` (a coarser grid's,
    or a nearby configuration's), interpolated onto its nodes (interpolated_guess), and from `jacobian`
    if given (a nearby configuration's on this grid); from the straight guess if Newton fails from
    there.  Either start gives the root to Newton's tolerance; from a close one it takes fewer
    iterations."""
    try:
        return solve_equilibrium(model, interpolated_guess(model, source, state), jacobian=jacobian)
    except EquilibriumError:
        return solve_equilibrium(model)


def solve_equilibrium(
    model: TetherModel,
    guess: NDArray[np.float64] | None = None,
    tolerance: float = RESIDUAL_TOLERANCE,
    max_iterations: int = 50,
    jacobian: FactoredJacobian | None = None,
) -> Equilibrium:
    """Newton on the accelerations at rest; continuation in the drag if a direct solve fails.

    The iterates take the linear tension law for either sign (a slack ramp would stall Newton in
    compressed iterates); the solution must be taut, where the ramp is the identity and the two
    laws give the same accelerations.  jacobian: the first chord steps' (a nearby configuration's
    newton_jacobian on the same grid; ignored on another); Newton refreshes it as it would its own.
    """
    if not model.options.planar:
        return _in_plane(model, guess, tolerance, max_iterations, jacobian)
    start = straight_guess(model) if guess is None else np.asarray(guess, dtype=float)
    linear = replace(model, allow_slack=False) if model.allow_slack else model
    if jacobian is not None and jacobian.lu.shape[0] != 2 * model.moving_nodes:
        jacobian = None
    try:
        state, residual, iterations, floor, factored = _newton(linear, start, tolerance, max_iterations, jacobian)
    except EquilibriumError:
        state, residual, iterations, floor, factored = _drag_continuation(linear, start, tolerance, max_iterations)
    taut = linear.tension(state)
    if model.allow_slack and np.min(taut) < model.slack_width:
        node = int(np.argmin(taut)) + 1
        raise EquilibriumError(f"equilibrium: the tether is slack at rest (node {node} of {taut.size})")
    x, y, _ = model.node_coordinates(state)
    return Equilibrium(
        state=state,
        residual=residual,
        residual_floor=floor,
        iterations=iterations,
        x=x,
        y=y,
        tension=model.tension(state),
        stretched_length=model.stretched_length(state),
        length_m=model.parameters.length_m,
        tension_scale_n=model.parameters.tension_scale_n,
        newton_jacobian=factored,
    )


def planar_twin(model: TetherModel) -> TetherModel:
    """The planar model of the same parameters, grid, options and backend."""
    return replace(model, options=replace(model.options, planar=True))


def _in_plane(
    model: TetherModel,
    guess: NDArray[np.float64] | None,
    tolerance: float,
    max_iterations: int,
    jacobian: FactoredJacobian | None,
) -> Equilibrium:
    """The 3-D model's equilibrium: the planar one with z = w = 0 (its guess's in-plane part, if given).

    Its residual is the 3-D model's largest acceleration at the embedded state (the in-plane ones
    agree with the planar model's to round-off, the out-of-plane ones vanish)."""
    planar = planar_twin(model)
    start = None if guess is None else np.asarray(guess, dtype=float)[model.layout.in_plane]
    inner = solve_equilibrium(planar, start, tolerance, max_iterations, jacobian)
    state = np.zeros(model.state_size)
    state[model.layout.in_plane] = inner.state
    accelerations = model.rhs(0.0, state)[model.layout.velocity_slice]
    return replace(inner, state=state, residual=max(inner.residual, float(np.max(np.abs(accelerations)))))


def _newton(
    model: TetherModel,
    start: NDArray[np.float64],
    tolerance: float,
    max_iterations: int,
    factored: FactoredJacobian | None = None,
) -> tuple[NDArray[np.float64], float, int, float, FactoredJacobian]:
    """Newton with a backtracking line search, to the residual tolerance or, after a first step, to within
    FLOOR_FACTOR of the round-off floor where no step can do much better (a Newton step, a chord step
    that no longer divides the residual by 1 / REUSE_CONTRACTION, a line search that finds no lower
    residual).

    A factored Jacobian is kept while each step divides the residual by at least 1 / REUSE_CONTRACTION
    (a chord step costs one right-hand side and two triangular solves, the Jacobian some hundred); it is
    refreshed after a step that falls short of that and before a step that fails the line search is
    retried.  Newton gives up where a step with a fresh Jacobian fails it.  factored: a nearby
    configuration's Jacobian to start with, kept if its first step converges that fast (else that step
    is dropped and Newton starts over with its own); the one of the last step is returned with the root."""
    from scipy.linalg.lapack import dgetrf, dgetrs  # here: the command line starts without scipy

    n2 = 2 * model.moving_nodes
    state = start.copy()
    state[n2:] = 0.0

    def residual_of(s: NDArray[np.float64]) -> NDArray[np.float64]:
        return model.rhs(0.0, s)[n2:]

    def floor_at(s: NDArray[np.float64]) -> float:
        return residual_floor(factored.norm, s[:n2])

    def excused(s: NDArray[np.float64]) -> float:
        # the floor only excuses round-off: it grows with a diverging iterate, so it is capped
        return min(FLOOR_FACTOR * floor_at(s), FLOOR_CAP)

    r = residual_of(state)
    norm = float(np.max(np.abs(r)))
    iteration = 0  # factored: the Jacobian at an earlier iterate (or a neighbour's); None: form it at this one
    borrowed = factored is not None  # a neighbour's, not yet taken a step with
    while iteration < max_iterations and math.isfinite(norm):
        fresh = factored is None
        if fresh:
            jac = model.jacobian(state, positions_only=True)[n2:]
            lu, pivots, info = dgetrf(jac)
            if info != 0 or not np.all(np.isfinite(lu)):
                break  # singular
            factored = FactoredJacobian(lu, pivots, float(np.max(np.sum(np.abs(jac), axis=1))))
        step = dgetrs(factored.lu, factored.pivots, -r)[0]
        lam = 1.0
        while lam > 1e-4:
            trial = state.copy()
            trial[:n2] += lam * step
            r_trial = residual_of(trial)
            trial_norm = float(np.max(np.abs(r_trial)))
            if math.isfinite(trial_norm) and trial_norm < (1.0 - 1e-4 * lam) * norm:
                break
            lam *= 0.5
        else:  # no step lowers the residual
            if iteration and norm <= excused(state):
                return state, norm, iteration, floor_at(state), factored
            if fresh:
                break
            factored = None  # a stale Jacobian: this iterate again with a fresh one
            continue
        contracted = trial_norm <= REUSE_CONTRACTION * norm
        if borrowed and not fresh and not contracted:  # a neighbour's that does not fit: start over without it
            factored, borrowed = None, False
            continue
        borrowed = False
        iteration += 1
        state, r, norm = trial, r_trial, trial_norm
        if norm <= tolerance or ((fresh or not contracted) and norm <= excused(state)):
            return state, norm, iteration, floor_at(state), factored
        if not contracted:
            factored = None
    raise EquilibriumError(f"equilibrium: Newton stopped at residual {norm:.3e} (tolerance {tolerance:.1e})")


def residual_floor(jacobian_norm: float, positions: NDArray[np.float64]) -> float:
    """eps ||J||_inf max(1, ||x||_inf): the round-off level of the residual at these positions, from the
    infinity norm of the acceleration-position Jacobian."""
    return float(np.finfo(float).eps * jacobian_norm * max(1.0, float(np.max(np.abs(positions)))))


def _drag_continuation(
    model: TetherModel, start: NDArray[np.float64], tolerance: float, max_iterations: int
) -> tuple[NDArray[np.float64], float, int, float, FactoredJacobian]:
    p = model.parameters
    state, total = start, 0
    for scale in (0.0, 0.25, 0.5, 0.75, 1.0):
        scaled = replace(
            model,
            parameters=p.with_changes(
                tether_drag_coefficient=scale * p.tether_drag_coefficient,
                subsatellite_drag_coefficient=scale * p.subsatellite_drag_coefficient,
            ),
        )
        state, residual, iterations, floor, factored = _newton(scaled, state, tolerance, max_iterations)
        total += iterations
    return state, residual, total, floor, factored
