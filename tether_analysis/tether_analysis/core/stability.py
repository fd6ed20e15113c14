"""Linear stability of the equilibrium, eqs. (23)-(24): the eigenvalues of xi' = A xi.

A is the exact Jacobian of the same discretized right-hand side that the
simulation integrates (`TetherModel.jacobian`, complex step), evaluated at the
equilibrium of that model, so what the analysis predicts is what the
simulation does.  In the 3-D model the equilibrium lies in the orbit plane and the symmetry
z -> -z decouples A into an in-plane block (x, y, u, v: the planar model's Jacobian) and an
out-of-plane block (z, w), whose eigenproblems are solved apart.  Eigenvalues n + i phi are
dimensionless (units of omega)
in the core and in 1/s, rad/s in every user-facing field.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
from numpy.typing import NDArray

from tether_sim.core import Equilibrium, TetherModel, solve_equilibrium
from tether_sim.core.equilibrium import FactoredJacobian, solve_started_from
from tether_sim.core.model import SPARSE_FRACTION

from .modes import ModeKind, Plane, classify_mode

Verdict = Literal["stable", "unstable", "unresolved"]
#: The verdicts, by code (their index: StabilityReport's VERDICT_* constants and the stores' `verdict`).
VERDICTS: tuple[Verdict, ...] = ("stable", "unstable", "unresolved")
#: A mode grows when n > NEUTRAL_RATE (units of omega; at 200 km an e-folding time of 43 000 years), an
#: absolute threshold, whatever N: 200 times the round-off of the first modes' real parts of the undamped,
#: drag-free spectrum, exactly imaginary in theory (measured <= 5e-12 at N = 120, both readings, global and
#: local stencils), and far below any growth that matters in a mission.
NEUTRAL_RATE = 1e-9
#: Dimensionless tolerance of the sign tests on the imaginary axis (ordering the modes; not the verdict).
AXIS_TOLERANCE = 1e-10
#: A mode is resolved when the same discretization with RESOLUTION_RATIO times the nodes (the previous
#: grid of --nodes auto) has an eigenvalue within RESOLUTION_TOLERANCE |lambda| of it, whose real part is
#: within REAL_PART_TOLERANCE |n| + NEUTRAL_RATE of its own, and every lower-frequency mode has such a
#: counterpart.  The top of a collocation spectrum is not resolved (with the paper's damping model, c s-dot,
#: its highest modes even grow: a discretization artefact whose rate rises with N; Kelvin-Voigt damping makes
#: them overdamped instead).  A real part that moves by less than 5 % of itself between the grids has its
#: sign settled; with a local stencil of order 2 the error left at N is about as large as that move.
RESOLUTION_RATIO = 0.75
RESOLUTION_TOLERANCE = 1e-2
REAL_PART_TOLERANCE = 5e-2
#: --nodes auto: N = AUTO_START_NODES, then each grid 4/3 the last (compared with the last), until the
#: verdict is resolved or the next grid would exceed AUTO_MAX_NODES (16, 21, 28, 37, 49, 65, 87, 116).
AUTO_START_NODES = 16
AUTO_MAX_NODES = 120
#: For up to this many requested modes the dense pass computes eigenvalues only, and the modes'
#: eigenvectors by inverse iteration (one complex LU of half the size each); for more, the full
#: eigendecomposition costs less.  The LU is sparse for local stencils, hence the larger count.
INVERSE_ITERATION_MODES = 10
INVERSE_ITERATION_MODES_SPARSE = 64
#: Inverse iteration stops when |A v - lambda v| <= EIGENVECTOR_RESIDUAL |A|_1 (v unit), the accuracy of
#: LAPACK's own eigenvectors; it gives up after INVERSE_ITERATIONS solves (the full eigendecomposition
#: then gives the vector).
EIGENVECTOR_RESIDUAL = 1e-13
INVERSE_ITERATIONS = 3
#: The in-plane and out-of-plane blocks count as decoupled when every coupling entry is below this
#: fraction of the Jacobian's largest (at an in-plane equilibrium they are exactly zero).
DECOUPLING_TOLERANCE = 1e-13

Method = Literal["dense", "shift-invert"]


@dataclass(frozen=True)
class Neighbour:
    """A configuration's model and equilibrium state, as a start for a nearby one (analyse's neighbour),
    with the factored Jacobians its Newton ended with on the analysed grid and the resolution check's
    coarse one (None where it had none): the nearby configuration's chord steps start from them."""

    model: TetherModel
    state: NDArray[np.float64]
    jacobian: FactoredJacobian | None = None
    coarse_jacobian: FactoredJacobian | None = None


@dataclass(frozen=True)
class Mode:
    """One eigenvalue (with imag >= 0) of the linearized system and its eigenvector."""

    eigenvalue: complex  # dimensionless, units of omega
    vector: NDArray[np.complex128]  # unit 2-norm, largest component real (LAPACK's normalization)
    kind: ModeKind
    orbit_rate_rad_s: float
    resolved: bool = True  # the comparison grid has it, its real part to REAL_PART_TOLERANCE
    plane: Plane = "in"  # "out": along the orbit normal (the 3-D model's z, w block)

    @property
    def real_1_s(self) -> float:
        """n, the growth rate in 1/s."""
        return float(self.eigenvalue.real * self.orbit_rate_rad_s)

    @property
    def imag_rad_s(self) -> float:
        """phi, the angular frequency in rad/s."""
        return float(self.eigenvalue.imag * self.orbit_rate_rad_s)

    def as_dict(self) -> dict[str, float | str | bool]:
        """The mode in the keys of the `tether eigen --json` contract."""
        return {
            "real": self.real_1_s, "imag": self.imag_rad_s, "kind": self.kind, "plane": self.plane,
            "resolved": self.resolved,
        }  # fmt: skip


@dataclass(frozen=True)
class StabilityResult:
    """Modes sorted by frequency, the verdict (`decide`) with its reason, and the equilibrium they belong to."""

    modes: tuple[Mode, ...]
    verdict: Verdict
    reason: str  # what decided the verdict
    nodes: int  # N of the grid analysed
    max_real_1_s: float  # over the resolved modes (over all when none is)
    max_real_unresolved_1_s: float  # over the rest of the computed spectrum (-inf if none)
    equilibrium: Equilibrium
    method: Method
    coarse_equilibrium: Equilibrium | None = None  # the resolution check's grid's (dense, where it has one)
    #: Every computed eigenvalue of each block (dimensionless): the next grid's comparison under --nodes auto.
    spectra: dict[Plane, NDArray[np.complex128]] = field(default_factory=dict)

    @property
    def stable(self) -> bool:
        """True only when the verdict is stable."""
        return self.verdict == "stable"

    def first(self, kind: ModeKind, plane: Plane = "in") -> Mode:
        """The lowest-frequency mode of a kind in a plane."""
        for mode in self.modes:
            if mode.kind == kind and mode.plane == plane:
                return mode
        raise LookupError(f"no {kind} mode in the {plane} plane among the {len(self.modes)} computed")


def analyse(
    model: TetherModel,
    modes: int | None = None,
    method: Method = "dense",
    shifts: Sequence[float] = (0.0,),
    equilibrium: Equilibrium | None = None,
    neighbour: Neighbour | None = None,
    plane: Plane | None = None,
    comparison: tuple[TetherModel, StabilityResult] | None = None,
) -> StabilityResult:
    """Equilibrium, linearization and eigenanalysis of one model, and its verdict (`decide`).

    method "dense": the full spectrum (LAPACK); the verdict covers every eigenvalue, each mode's
    resolution judged against the grid with RESOLUTION_RATIO times the nodes (or `comparison`: a coarser
    grid's model and analysis, which --nodes auto passes on).  Eigenvectors are computed for the returned
    modes only (inverse iteration at their eigenvalues) when there are few of them.
    method "shift-invert": the `modes` eigenvalues nearest each dimensionless frequency in
    `shifts` (ARPACK on (A - i sigma)^-1); the verdict covers those only, taken as resolved.
    neighbour: the model and equilibrium state of a nearby configuration (the last point of a sweep);
    Newton starts from it, interpolated, on the first grid it solves (the straight guess if that fails),
    and from its factored Jacobians on each grid.  The equilibria are the same to Newton's tolerance
    whatever the start.
    plane: return the modes of this plane only ("in" or "out"; the verdict covers every block).
    """
    if method not in ("dense", "shift-invert"):
        raise ValueError(f"method: unknown '{method}' (dense or shift-invert)")

    def first_solve(grid: TetherModel, jacobian: FactoredJacobian | None) -> Equilibrium:
        if neighbour is None:
            return solve_equilibrium(grid)
        return solve_started_from(grid, neighbour.model, neighbour.state, jacobian)

    fine_jacobian = None if neighbour is None else neighbour.jacobian
    coarse_jacobian = None if neighbour is None else neighbour.coarse_jacobian
    coarse: dict[Plane, NDArray[np.complex128]] | None = None
    if method != "dense":
        coarse_model, coarse_eq = None, None
    elif comparison is not None:
        coarse_model, coarse_eq = comparison[0], comparison[1].equilibrium
        coarse = comparison[1].spectra
    else:
        coarse_model = coarse_grid(model)
        coarse_eq = None if coarse_model is None else first_solve(coarse_model, coarse_jacobian)
    coarse_state = None if coarse_eq is None else coarse_eq.state
    if equilibrium is not None:
        eq = equilibrium
    elif coarse_model is not None:
        eq = solve_started_from(model, coarse_model, coarse_state, fine_jacobian)
    else:
        eq = first_solve(model, fine_jacobian)
    jac = model.jacobian(eq.state)
    blocks = plane_blocks(model, jac)
    if coarse is None and coarse_model is not None:
        coarse = _coarse_spectra(coarse_model, coarse_state)
    found = []  # per block: (plane, indices, block matrix, values, vectors or None, resolved, counterpart n)
    for block_plane, index in blocks:
        block = jac if index is None else jac[np.ix_(index, index)]
        vectors: NDArray[np.complex128] | None = None
        if method == "dense":
            few = INVERSE_ITERATION_MODES_SPARSE if _sparse(block) else INVERSE_ITERATION_MODES
            if modes is not None and modes <= few:
                values = scipy.linalg.eigvals(block)
            else:
                values, vectors = scipy.linalg.eig(block)
            resolved, counterpart = resolution(values, None if coarse is None else coarse[block_plane])
        else:
            values, vectors = _shift_invert(block, modes or 5, shifts)
            resolved, counterpart = resolution(values, None)
        found.append((block_plane, index, block, values, vectors, resolved, counterpart))
    values = np.concatenate([f[3] for f in found])
    resolved = np.concatenate([f[5] for f in found])
    source = np.concatenate([np.full(f[3].size, k) for k, f in enumerate(found)])  # the block of each value
    offset = np.concatenate([np.arange(f[3].size) for f in found])  # its index within the block
    w = model.parameters.orbit_rate_rad_s
    max_real = float(np.max(values.real[resolved] if np.any(resolved) else values.real))
    max_unresolved = float(np.max(values.real[~resolved])) if np.any(~resolved) else -np.inf
    verdict, reason = decide(values, resolved, np.concatenate([f[6] for f in found]), w)
    scale = float(np.max(np.abs(values)))
    upper = np.flatnonzero(values.imag >= -AXIS_TOLERANCE * scale)
    # oscillatory modes by frequency, then the non-oscillatory ones (overdamped by Kelvin-Voigt damping) by |n|
    real_axis = values.imag[upper] <= AXIS_TOLERANCE * scale
    rank = np.where(real_axis, np.abs(values.real[upper]), values.imag[upper])
    order = upper[np.lexsort((values.real[upper], rank, real_axis))]
    if plane is not None:
        order = order[[found[source[i]][0] == plane for i in order]]
    if modes is not None:
        order = order[:modes]
    selected = np.empty((model.state_size, order.size), dtype=complex)
    for k, (_, index, block, block_values, vectors, _, _) in enumerate(found):
        mine = np.flatnonzero(source[order] == k)
        if mine.size == 0:
            continue
        local = offset[order[mine]]
        part = vectors[:, local] if vectors is not None else _eigenvectors(block, block_values[local])
        if index is None:
            selected[:, mine] = part
        else:
            selected[:, mine] = 0.0
            selected[index[:, None], mine[None, :]] = part
    unit = [_lapack_normalized(v) for v in selected.T]
    result_modes = tuple(
        Mode(
            eigenvalue=complex(values[i]),
            vector=v,
            kind=classify_mode(model, eq, v),
            orbit_rate_rad_s=w,
            resolved=bool(resolved[i]),
            plane=found[source[i]][0],
        )
        for i, v in zip(order, unit, strict=True)
    )
    spectra = {f[0]: f[3] for f in found}
    return StabilityResult(
        result_modes, verdict, reason, model.discretization.nodes, max_real * w, max_unresolved * w, eq, method,
        coarse_eq, spectra,
    )  # fmt: skip


def analyse_auto(
    model: TetherModel,
    modes: int | None = None,
    plane: Plane | None = None,
    start_nodes: int = AUTO_START_NODES,
    max_nodes: int = AUTO_MAX_NODES,
) -> StabilityResult:
    """--nodes auto: `analyse` of the model on N = start_nodes, then on grids of 4/3 the nodes (each compared
    with the last), until the verdict is stable or unstable; the last analysis, unresolved, when the next grid
    would exceed max_nodes (its reason says so).  The model's own N is not used; its stencil (capped at N) is."""
    if not 4 <= start_nodes <= max_nodes:
        raise ValueError(f"nodes auto: needs 4 <= start ({start_nodes}) <= most ({max_nodes})")
    grid = model.discretization

    def on(nodes: int) -> TetherModel:
        stencil = None if grid.stencil is None else min(grid.stencil, nodes)
        return replace(model, discretization=replace(grid, nodes=nodes, stencil=stencil))

    nodes = start_nodes
    current = on(nodes)
    result = analyse(current, modes=modes, plane=plane)
    while result.verdict == "unresolved" and not model.options.massless_tether:
        finer = next_nodes(nodes)
        if finer > max_nodes:
            reason = f"{result.reason}, up to N = {nodes} (--nodes auto stops below {max_nodes})"
            return replace(result, reason=reason)
        previous, nodes = current, finer
        current = on(nodes)
        result = analyse(current, modes=modes, plane=plane, comparison=(previous, result))
    return result


def next_nodes(nodes: int) -> int:
    """The smallest N' > N whose comparison grid (coarse_nodes) has at least N nodes: the grid after N
    under --nodes auto and converged maps, which reuse the analysis at N."""
    candidate = nodes + 1
    while coarse_nodes(candidate) < nodes:
        candidate += 1
    return candidate


def decide(
    values: NDArray[np.complex128], resolved: NDArray[np.bool_], counterpart: NDArray[np.float64], orbit_rate: float
) -> tuple[Verdict, str]:
    """The verdict of a spectrum (dimensionless eigenvalues, each one's resolution and its counterpart's real
    part on the comparison grid, NaN where it has none) and its reason: "unstable" when a resolved mode grows
    (n > NEUTRAL_RATE); "unresolved" when a mode grows that is not resolved, or one that does not grow has a
    growing counterpart (its sign not settled); "stable" otherwise: never stable beside a growing mode."""
    growing = values.real > NEUTRAL_RATE
    if np.any(growing & resolved):
        k = int(np.argmax(np.where(growing & resolved, values.real, -np.inf)))
        return "unstable", f"a resolved mode grows at n = {values[k].real * orbit_rate:+.4g} 1/s"
    if np.any(growing):
        k = int(np.argmax(np.where(growing, values.real, -np.inf)))
        return "unresolved", (
            f"a mode at {abs(values[k].imag) * orbit_rate:.4g} rad/s grows at n = {values[k].real * orbit_rate:+.4g} "
            "1/s but is not resolved"
        )
    unsettled = ~growing & (np.nan_to_num(counterpart, nan=-np.inf) > NEUTRAL_RATE)
    if np.any(unsettled):
        k = int(np.argmax(np.where(unsettled, counterpart, -np.inf)))
        here, there = values[k].real * orbit_rate, counterpart[k] * orbit_rate
        return "unresolved", (
            f"the mode at {abs(values[k].imag) * orbit_rate:.4g} rad/s decays here (n = {here:+.4g} 1/s) but grows "
            f"on the coarser grid ({there:+.4g} 1/s)"
        )
    return "stable", f"no mode grows faster than {NEUTRAL_RATE:g} omega ({NEUTRAL_RATE * orbit_rate:.3g} 1/s)"


def plane_blocks(model: TetherModel, jac: NDArray[np.float64]) -> list[tuple[Plane, NDArray[np.int64] | None]]:
    """The blocks whose eigenproblems are solved apart: [("in", None)] for the planar model (the whole
    Jacobian); for the 3-D model at an in-plane equilibrium the in-plane (x, y, u, v) and out-of-plane
    (z, w) index sets.  A Jacobian whose blocks are coupled (an equilibrium off the orbit plane) is
    refused rather than mislabelled."""
    layout = model.layout
    if not layout.has("z"):
        return [("in", None)]
    inside, outside = layout.in_plane, layout.out_of_plane
    magnitude = np.abs(jac)
    coupling = max(float(np.max(magnitude[inside][:, outside])), float(np.max(magnitude[outside][:, inside])))
    if coupling > DECOUPLING_TOLERANCE * float(np.max(magnitude)):
        raise ValueError(
            f"linearization: the in-plane and out-of-plane motions are coupled ({coupling:.3g}): the "
            "equilibrium is not in the orbit plane"
        )
    return [("in", inside), ("out", outside)]


def coarse_grid(model: TetherModel) -> TetherModel | None:
    """The model on the grid with RESOLUTION_RATIO times the nodes, which the resolution check compares
    with (None: every mode counts as resolved, for the massless tether or a grid too small to coarsen)."""
    d = model.discretization
    nodes = coarse_nodes(d.nodes)
    if model.options.massless_tether or nodes >= d.nodes:
        return None
    stencil = None if d.stencil is None else min(d.stencil, nodes)
    return replace(model, discretization=replace(d, nodes=nodes, stencil=stencil))


def coarse_nodes(nodes: int) -> int:
    """The nodes of the grid a resolution check compares N nodes with: RESOLUTION_RATIO N, at least 4."""
    return max(4, round(RESOLUTION_RATIO * nodes))


def _coarse_spectra(coarse: TetherModel, state: NDArray[np.float64]) -> dict[Plane, NDArray[np.complex128]]:
    """The eigenvalues of each block of the coarse grid's linearization at its equilibrium `state`."""
    jac = coarse.jacobian(state)
    return {
        plane: np.linalg.eigvals(jac if index is None else jac[np.ix_(index, index)])
        for plane, index in plane_blocks(coarse, jac)
    }


def resolution(
    values: NDArray[np.complex128], reference: NDArray[np.complex128] | None
) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Which eigenvalues are resolved against `reference` (the same block's eigenvalues on the comparison
    grid; None: all, each its own counterpart), and the real part of each one's counterpart there (NaN:
    none within RESOLUTION_TOLERANCE |lambda|)."""
    if reference is None:
        return np.ones(values.size, dtype=bool), values.real.copy()
    distance = np.abs(values[:, None] - reference[None, :])
    nearest = np.argmin(distance, axis=1)
    matched = distance[np.arange(values.size), nearest] <= RESOLUTION_TOLERANCE * np.abs(values)
    counterpart = np.where(matched, reference[nearest].real, np.nan)
    # a collocation resolves a band of low |lambda| (the frequency, for all but overdamped modes):
    # nothing above the first unmatched mode counts
    cutoff = np.min(np.abs(values[~matched])) if np.any(~matched) else np.inf
    settled = np.abs(values.real - counterpart) <= REAL_PART_TOLERANCE * np.abs(values.real) + NEUTRAL_RATE
    return matched & (np.abs(values) < cutoff) & settled, counterpart


def _eigenvectors(jac: NDArray[np.float64], values: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """Right eigenvectors of `jac` (columns) at its computed eigenvalues `values`, by inverse iteration.

    The state is (positions, velocities) with d positions/dt = velocities, so jac = [[0, I], [K, C]] and
    an eigenvector is (p, lambda p) with (K + lambda C - lambda^2 I) p = 0: each vector costs one LU of
    half the size (sparse for local stencils).  One that does not converge comes from the full
    eigendecomposition instead.
    """
    n = jac.shape[0]
    m = n // 2
    first_order = n % 2 == 0 and not np.any(jac[:m, :m]) and np.array_equal(jac[:m, m:], np.eye(m))
    sparse = _sparse(jac)
    stiffness, damping = (jac[m:, :m], jac[m:, m:]) if first_order else (jac, None)
    if sparse:
        stiffness = scipy.sparse.csc_matrix(stiffness)
        damping = None if damping is None else scipy.sparse.csc_matrix(damping)
    size = stiffness.shape[0]
    identity = scipy.sparse.identity(size, format="csc") if sparse else np.eye(size)
    bound = EIGENVECTOR_RESIDUAL * float(np.max(np.sum(np.abs(jac), axis=0)))  # on |jac v - lambda v|, v unit
    rng = np.random.default_rng(0)  # a fixed start per mode: the same vectors on every call
    out = np.empty((n, values.size), dtype=complex)
    missing = []
    for j, lam in enumerate(values):
        start = rng.standard_normal(size) + 1j * rng.standard_normal(size)
        if damping is not None:  # |jac v - lambda v| = |(K + lambda C - lambda^2 I) p| for v = (p, lambda p)
            pencil = stiffness + lam * damping - lam * lam * identity
            p = _inverse_iteration(pencil, start, bound * np.hypot(1.0, abs(lam)))
            vector = None if p is None else np.concatenate((p, lam * p))
        else:
            vector = _inverse_iteration(stiffness - lam * identity, start, bound)
        if vector is None:
            missing.append(j)
        else:
            out[:, j] = vector
    if missing:
        all_values, all_vectors = scipy.linalg.eig(jac)
        for j in missing:
            out[:, j] = all_vectors[:, np.argmin(np.abs(all_values - values[j]))]
    return out


def _inverse_iteration(
    shifted: NDArray[np.complex128] | scipy.sparse.spmatrix, start: NDArray[np.complex128], bound: float
) -> NDArray[np.complex128] | None:
    """A unit v with |shifted v| <= bound, or None if INVERSE_ITERATIONS solves do not find one."""
    solve = _singular_solver(shifted)
    vector = start / np.linalg.norm(start)
    for _ in range(INVERSE_ITERATIONS):
        solved = solve(vector)
        growth = float(np.linalg.norm(solved))
        if not 0.0 < growth < np.inf:
            return None
        vector = solved / growth
        if 1.0 / growth <= bound:  # |shifted vector| = |previous vector| / growth
            return vector
    return None


def _singular_solver(
    shifted: NDArray[np.complex128] | scipy.sparse.spmatrix,
) -> Callable[[NDArray[np.complex128]], NDArray[np.complex128]]:
    """b -> shifted^-1 b for a matrix singular to working precision.

    Dense LU pivots below eps |shifted|_1 are raised to it, as LAPACK's inverse iteration (xLAEIN)
    does, so that an exactly singular factor still solves; a sparse factor that is exactly singular
    is redone dense.
    """
    if scipy.sparse.issparse(shifted):
        try:
            return scipy.sparse.linalg.splu(scipy.sparse.csc_matrix(shifted)).solve
        except RuntimeError:  # "Factor is exactly singular"
            shifted = shifted.toarray()
    lu, piv, info = scipy.linalg.lapack.zgetrf(shifted)
    if info < 0:
        raise ValueError(f"zgetrf: illegal value in argument {-info}")
    floor = np.finfo(float).eps * float(np.max(np.sum(np.abs(shifted), axis=0)))
    diagonal = np.diag_indices(lu.shape[0])
    lu[diagonal] = np.where(np.abs(lu[diagonal]) < floor, floor, lu[diagonal])
    return lambda b: scipy.linalg.lapack.zgetrs(lu, piv, b)[0]


def _shift_invert(
    jac: NDArray[np.float64], count: int, shifts: Sequence[float]
) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    n = jac.shape[0]
    k = min(2 * count, n - 2)  # each oscillatory mode is a conjugate pair
    found_values, found_vectors = [], []
    operator = scipy.sparse.csc_matrix(jac) if _sparse(jac) else jac
    for shift in shifts:
        values, vectors = scipy.sparse.linalg.eigs(operator, k=k, sigma=1j * shift)
        found_values.append(values)
        found_vectors.append(vectors)
    values = np.concatenate(found_values)
    vectors = np.concatenate(found_vectors, axis=1)
    keep = _unique(values)
    return values[keep], vectors[:, keep]


def _sparse(jac: NDArray[np.float64]) -> bool:
    return bool(np.count_nonzero(jac) < SPARSE_FRACTION * jac.size)


def _unique(values: NDArray[np.complex128]) -> list[int]:
    keep: list[int] = []
    for i, value in enumerate(values):
        if all(abs(value - values[j]) > 1e-9 * max(1.0, abs(value)) for j in keep):
            keep.append(i)
    return keep


def _lapack_normalized(vector: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """Unit Euclidean norm with the largest-modulus component real and positive."""
    v = np.asarray(vector, dtype=complex)
    v = v / np.linalg.norm(v)
    big = v[np.argmax(np.abs(v))]
    return v * (abs(big) / big)


def stability_summary(result: StabilityResult) -> dict[str, object]:
    """The `tether eigen --json` object."""
    eq = result.equilibrium.summary()
    return {
        "verdict": result.verdict,
        "stable": result.stable,
        "reason": result.reason,
        "nodes": result.nodes,
        "modes": [m.as_dict() for m in result.modes],
        "equilibrium": {k: eq[k] for k in ("x_l_m", "y_l_m", "tension_shuttle_N", "tension_subsatellite_N")},
        "max_real_1_s": result.max_real_1_s,
        "max_real_unresolved_1_s": result.max_real_unresolved_1_s,
    }
