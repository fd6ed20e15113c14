"""Linear stability of the equilibrium, eqs. (23)-(24): the eigenvalues of xi' = A xi.

A is the exact Jacobian of the same discretized right-hand side that the
simulation integrates (`TetherModel.jacobian`, complex step), evaluated at the
equilibrium of that model, so what the analysis predicts is what the
simulation does.  Eigenvalues n + i phi are dimensionless (units of omega)
in the core and in 1/s, rad/s in every user-facing field.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import scipy.linalg
import scipy.sparse.linalg
from numpy.typing import NDArray

from tether_sim.core import Equilibrium, TetherModel, solve_equilibrium
from tether_sim.core.model import SPARSE_FRACTION

from .modes import ModeKind, classify_mode

#: A mode counts as growing when n > STABILITY_TOLERANCE * max |lambda|: round-off in the
#: eigenvalues of a matrix with that norm (the undamped, drag-free spectrum is imaginary to ~1e-16).
STABILITY_TOLERANCE = 1e-10
#: A mode is resolved when the same discretization with RESOLUTION_RATIO times the nodes has an
#: eigenvalue within RESOLUTION_TOLERANCE |lambda| of it, and so has every lower-frequency mode.
#: The top of a collocation spectrum is not (with the paper's damping model, c s-dot, its highest
#: modes even grow: a discretization artefact whose rate rises with N), so the verdict is given on
#: the resolved modes (on all of them when none is resolved: a grid far too coarse for the case).
RESOLUTION_RATIO = 0.75
RESOLUTION_TOLERANCE = 1e-2

Method = Literal["dense", "shift-invert"]


@dataclass(frozen=True)
class Mode:
    """One eigenvalue (with imag >= 0) of the linearized system and its eigenvector."""

    eigenvalue: complex  # dimensionless, units of omega
    vector: NDArray[np.complex128]  # unit 2-norm, largest component real (LAPACK's normalization)
    kind: ModeKind
    orbit_rate_rad_s: float
    resolved: bool = True

    @property
    def real_1_s(self) -> float:
        """n, the growth rate in 1/s."""
        return float(self.eigenvalue.real * self.orbit_rate_rad_s)

    @property
    def imag_rad_s(self) -> float:
        """phi, the angular frequency in rad/s."""
        return float(self.eigenvalue.imag * self.orbit_rate_rad_s)

    def as_dict(self) -> dict[str, float | str]:
        """The mode in the keys of the `tether eigen --json` contract."""
        return {"real": self.real_1_s, "imag": self.imag_rad_s, "kind": self.kind}


@dataclass(frozen=True)
class StabilityResult:
    """Modes sorted by frequency, the verdict, and the equilibrium they belong to."""

    modes: tuple[Mode, ...]
    stable: bool  # every resolved mode decays or is neutral
    max_real_1_s: float  # over the resolved modes
    max_real_unresolved_1_s: float  # over the rest of the computed spectrum (-inf if none)
    equilibrium: Equilibrium
    method: Method

    def first(self, kind: ModeKind) -> Mode:
        """The lowest-frequency mode of a kind."""
        for mode in self.modes:
            if mode.kind == kind:
                return mode
        raise LookupError(f"no {kind} mode among the {len(self.modes)} computed")


def analyse(
    model: TetherModel,
    modes: int | None = None,
    method: Method = "dense",
    shifts: Sequence[float] = (0.0,),
    equilibrium: Equilibrium | None = None,
) -> StabilityResult:
    """Equilibrium, linearization and eigenanalysis of one model.

    method "dense": the full spectrum (scipy.linalg.eig); the verdict covers every eigenvalue.
    method "shift-invert": the `modes` eigenvalues nearest each dimensionless frequency in
    `shifts` (ARPACK on (A - i sigma)^-1); the verdict covers those only.
    """
    eq = solve_equilibrium(model) if equilibrium is None else equilibrium
    jac = model.jacobian(eq.state)
    if method == "dense":
        values, vectors = scipy.linalg.eig(jac)
        resolved = _resolved(model, values)
    elif method == "shift-invert":
        values, vectors = _shift_invert(jac, modes or 5, shifts)
        resolved = np.ones(values.size, dtype=bool)  # the modes nearest the shifts: the low, resolved ones
    else:
        raise ValueError(f"method: unknown '{method}' (dense or shift-invert)")
    scale = float(np.max(np.abs(values)))
    w = model.parameters.orbit_rate_rad_s
    max_real = float(np.max(values.real[resolved] if np.any(resolved) else values.real))
    max_unresolved = float(np.max(values.real[~resolved])) if np.any(~resolved) else -np.inf
    stable = max_real <= STABILITY_TOLERANCE * scale
    upper = np.flatnonzero(values.imag >= -STABILITY_TOLERANCE * scale)
    order = upper[np.lexsort((values.real[upper], values.imag[upper]))]
    if modes is not None:
        order = order[:modes]
    result_modes = tuple(
        Mode(
            eigenvalue=complex(values[i]),
            vector=_lapack_normalized(vectors[:, i]),
            kind=classify_mode(model, eq, vectors[:, i]),
            orbit_rate_rad_s=w,
            resolved=bool(resolved[i]),
        )
        for i in order
    )
    return StabilityResult(result_modes, bool(stable), max_real * w, max_unresolved * w, eq, method)


def _resolved(model: TetherModel, values: NDArray[np.complex128]) -> NDArray[np.bool_]:
    """Eigenvalues that persist, within RESOLUTION_TOLERANCE, on a grid with fewer nodes."""
    d = model.discretization
    coarse_nodes = max(4, round(RESOLUTION_RATIO * d.nodes))
    if model.options.massless_tether or coarse_nodes >= d.nodes:
        return np.ones(values.size, dtype=bool)
    stencil = None if d.stencil is None else min(d.stencil, coarse_nodes)
    coarse = replace(model, discretization=replace(d, nodes=coarse_nodes, stencil=stencil))
    reference = np.linalg.eigvals(coarse.jacobian(solve_equilibrium(coarse).state))
    distance = np.min(np.abs(values[:, None] - reference[None, :]), axis=1)
    matched = distance <= RESOLUTION_TOLERANCE * np.abs(values)
    # a collocation resolves a band of low frequencies: nothing above the first unmatched mode counts
    cutoff = np.min(np.abs(values.imag[~matched])) if np.any(~matched) else np.inf
    return matched & (np.abs(values.imag) < cutoff)


def _shift_invert(
    jac: NDArray[np.float64], count: int, shifts: Sequence[float]
) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    n = jac.shape[0]
    k = min(2 * count, n - 2)  # each oscillatory mode is a conjugate pair
    found_values, found_vectors = [], []
    operator = scipy.sparse.csc_matrix(jac) if np.count_nonzero(jac) < SPARSE_FRACTION * jac.size else jac
    for shift in shifts:
        values, vectors = scipy.sparse.linalg.eigs(operator, k=k, sigma=1j * shift)
        found_values.append(values)
        found_vectors.append(vectors)
    values = np.concatenate(found_values)
    vectors = np.concatenate(found_vectors, axis=1)
    keep = _unique(values)
    return values[keep], vectors[:, keep]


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
        "stable": result.stable,
        "modes": [m.as_dict() for m in result.modes],
        "equilibrium": {k: eq[k] for k in ("x_l_m", "y_l_m", "tension_shuttle_N", "tension_subsatellite_N")},
        "max_real_1_s": result.max_real_1_s,
        "max_real_unresolved_1_s": result.max_real_unresolved_1_s,
    }
