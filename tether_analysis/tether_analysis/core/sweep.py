"""Parameter sweeps of the stability analysis (Figs. 4-6): what one point computes, and the (length,
mass) map of the paper's figures that tether_analysis.sweeps.maps computes.

The per-point functions (stability_point, converged_point, montecarlo_run) take one RunConfig and
return a flat record of numbers, a failure included: a point without an equilibrium, or a run the
integrator refuses, comes back with its status and reason, never as an exception.  The engine that
runs many of them (tether_analysis.sweeps) calls nothing else.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tether_sim.config import ConfigError, RunConfig
from tether_sim.core import (
    EquilibriumError,
    IntegrationError,
    TetherModel,
    TetherParameters,
    make_stepper,
    record,
    solve_equilibrium,
)
from tether_sim.core.steppers.selection import AUTO, auto_options, choose_integrator

from .modes import ModeKind
from .stability import NEUTRAL_RATE, VERDICTS, Neighbour, StabilityResult, analyse, coarse_nodes, next_nodes

#: Most worker processes a sweep takes: beyond, the number is a mistake, not a machine.
MAX_JOBS = 1024


def available_cores() -> int:
    """Cores this process may run on (its affinity, where the platform tells)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0)) or 1
    return os.cpu_count() or 1


def worker_count(jobs: int | None, points: int) -> int:
    """Processes for `points` tasks: min(jobs, points, cores), jobs defaulting to the cores; ValueError
    for a jobs that is not an integer in [1, MAX_JOBS]."""
    cores = available_cores()
    if jobs is None:
        jobs = cores
    if isinstance(jobs, bool) or not isinstance(jobs, int) or not 1 <= jobs <= MAX_JOBS:
        raise ValueError(f"jobs: must be an integer in [1, {MAX_JOBS}], got {jobs!r}")
    return max(1, min(jobs, points, cores))


@dataclass(frozen=True)
class StabilityMap:
    """First-mode eigenvalue and verdict on a (length, mass) grid; NaN where no equilibrium was found."""

    lengths_m: NDArray[np.float64]
    masses_kg: NDArray[np.float64]
    first_real_1_s: NDArray[np.float64]  # shape (len(lengths), len(masses))
    first_imag_rad_s: NDArray[np.float64]
    max_real_1_s: NDArray[np.float64]  # over the resolved spectrum
    verdict: NDArray[np.int32]  # the index in stability.VERDICTS; -1 where no equilibrium was found
    parameters: TetherParameters

    @property
    def inverse_pi_l(self) -> NDArray[np.float64]:
        """Pi_l^-1 = l0 / R_B for each length (Figs. 4, 5)."""
        return self.lengths_m / self.parameters.orbit_radius_m

    @property
    def pi_m_pi_l(self) -> NDArray[np.float64]:
        """Pi_M Pi_l = m R_B / M for each mass (Figs. 4, 5)."""
        return self.parameters.linear_density_kg_m * self.parameters.orbit_radius_m / self.masses_kg


#: What became of a point: its status code is the index here (the stores keep the code and the reason).
STATUSES = ("ok", "invalid", "no_equilibrium", "not_converged", "refused")
OK, INVALID, NO_EQUILIBRIUM, NOT_CONVERGED, REFUSED = range(len(STATUSES))
#: Mode kinds by code (-1: no mode).
MODE_KINDS: tuple[ModeKind, ...] = ("pendular", "longitudinal", "transverse")
#: Converged maps: N is accepted when the verdict at N is resolved (stability.decide) and the first mode's
#: real part at N and at the grid before it agree to CONVERGENCE_TOLERANCE of it (or both lie within
#: NEUTRAL_RATE of zero).
CONVERGENCE_TOLERANCE = 1e-2
#: Fewest nodes a converged map starts from.
MIN_CONVERGED_NODES = 6
#: The per-point record of a stability point: equilibrium, verdict and the first mode, then the
#: modes' arrays (mode_real_1_s, mode_imag_rad_s, mode_kind, of length `modes`: the first in-plane modes).
STABILITY_FIELDS = (
    "first_real_1_s", "first_imag_rad_s", "max_real_1_s", "max_real_unresolved_1_s", "verdict", "stable",
    "nodes_used", "x_l_m", "y_l_m", "tension_shuttle_N", "tension_subsatellite_N",
)  # fmt: skip
#: The integer fields of the records (-1: none, a failed point); the rest are float64.
INTEGER_FIELDS = ("verdict", "stable", "nodes_used")
MODE_FIELDS = ("mode_real_1_s", "mode_imag_rad_s", "mode_kind")
#: The per-run record of a Monte Carlo run.
MONTECARLO_FIELDS = (
    "peak_pitch_deg", "equilibrium_pitch_deg", "tension_min_N", "tension_max_N", "slack_node_samples",
    "final_x_l_m", "final_y_l_m", "final_u_l_m_s", "final_v_l_m_s", "final_length_m", "steps",
)  # fmt: skip

Record = dict[str, Any]


def _failed(fields: Sequence[str], status: int, reason: str, modes: int = 0) -> Record:
    out: Record = {name: np.nan for name in fields}
    out.update(status=status, reason=reason)
    out.update({name: -1 for name in INTEGER_FIELDS if name in out})
    if modes:
        out.update(mode_real_1_s=np.full(modes, np.nan), mode_imag_rad_s=np.full(modes, np.nan),
                   mode_kind=np.full(modes, -1))  # fmt: skip
    return out


def _stability_record(result: StabilityResult, nodes: int, modes: int) -> Record:
    """The record of an analysis of the in-plane modes (the paper's; in 3-D the out-of-plane ones, which drag
    damps, count in the verdict only)."""
    eq = result.equilibrium.summary()
    in_plane = result.modes
    first = in_plane[0]
    real, imag, kind = np.full(modes, np.nan), np.full(modes, np.nan), np.full(modes, -1)
    for k, mode in enumerate(in_plane[:modes]):
        real[k], imag[k], kind[k] = mode.real_1_s, mode.imag_rad_s, MODE_KINDS.index(mode.kind)
    return {
        "first_real_1_s": first.real_1_s, "first_imag_rad_s": first.imag_rad_s,
        "max_real_1_s": result.max_real_1_s, "max_real_unresolved_1_s": result.max_real_unresolved_1_s,
        "verdict": VERDICTS.index(result.verdict), "stable": int(result.stable), "nodes_used": nodes,
        "x_l_m": eq["x_l_m"], "y_l_m": eq["y_l_m"], "tension_shuttle_N": eq["tension_shuttle_N"],
        "tension_subsatellite_N": eq["tension_subsatellite_N"], "status": OK, "reason": "",
        "mode_real_1_s": real, "mode_imag_rad_s": imag, "mode_kind": kind,
    }  # fmt: skip


def _analysed(
    config: RunConfig,
    modes: int,
    neighbour: Neighbour | None = None,
    comparison: tuple[TetherModel, StabilityResult] | None = None,
) -> tuple[TetherModel, StabilityResult] | Record:
    """The model and analysis of one configuration, or the failed record saying why there is none."""
    try:
        model = TetherModel(*config.model_key)
        return model, analyse(model, modes=modes, neighbour=neighbour, plane="in", comparison=comparison)
    except EquilibriumError as error:
        return _failed(STABILITY_FIELDS, NO_EQUILIBRIUM, f"no equilibrium: {error}", modes)
    except (np.linalg.LinAlgError, ValueError, ArithmeticError) as error:
        return _failed(STABILITY_FIELDS, NO_EQUILIBRIUM, f"no spectrum: {error}", modes)


def stability_point(
    config: RunConfig, modes: int = 1, neighbour: Neighbour | None = None
) -> tuple[Record, Neighbour | None]:
    """Equilibrium (eqs. 19-22), the first `modes` modes and the verdict (eqs. 23-24) of one point, and
    the point's model, equilibrium state and Newton's Jacobians (None for a failed point), the next
    point's neighbour: Newton's start (analyse)."""
    analysed = _analysed(config, modes, neighbour)
    if isinstance(analysed, dict):
        return analysed, None
    model, result = analysed
    eq, coarse = result.equilibrium, result.coarse_equilibrium
    neighbour = Neighbour(model, eq.state, eq.newton_jacobian, None if coarse is None else coarse.newton_jacobian)
    return _stability_record(result, config.discretization.nodes, modes), neighbour


def converged_point(config: RunConfig, start_nodes: int, max_nodes: int, modes: int = 1) -> Record:
    """stability_point at the first N of start_nodes, next_nodes(start_nodes), ... whose verdict is resolved
    and whose first-mode real part agrees with the grid before it to CONVERGENCE_TOLERANCE (each grid
    compared with the last, as --nodes auto does); status NOT_CONVERGED (the values at max_nodes kept,
    verdict unresolved or not) when no N up to max_nodes does."""
    grid = config.discretization

    def on(nodes: int) -> RunConfig:
        stencil = None if grid.stencil is None else min(grid.stencil, nodes)
        return replace(config, discretization=replace(grid, nodes=nodes, stencil=stencil))

    nodes = max(start_nodes, MIN_CONVERGED_NODES)
    previous = _analysed(on(coarse_nodes(nodes)), modes)
    if isinstance(previous, dict):
        return previous
    while True:
        analysed = _analysed(on(nodes), modes, comparison=previous)
        if isinstance(analysed, dict):
            return analysed
        fine, coarse = analysed[1], previous[1]
        a, b = fine.modes[0].eigenvalue.real, coarse.modes[0].eigenvalue.real
        agree = abs(a - b) <= CONVERGENCE_TOLERANCE * abs(a) + NEUTRAL_RATE
        if fine.verdict != "unresolved" and agree:
            return _stability_record(fine, nodes, modes)
        if nodes >= max_nodes:
            out = _stability_record(fine, nodes, modes)
            why = fine.reason if fine.verdict == "unresolved" else (
                f"first-mode real part not within {CONVERGENCE_TOLERANCE:.0%} of N = {coarse.nodes}")
            out.update(status=NOT_CONVERGED, reason=f"{why} at N = {nodes} (the most allowed)")
            return out
        previous, nodes = analysed, min(next_nodes(nodes), max_nodes)


def montecarlo_run(config: RunConfig, duration_s: float, sample_s: float, integrator: str = AUTO) -> Record:
    """One nonlinear run from the configuration's perturbed equilibrium: peak pitch (the largest
    |atan2(y_l, x_l)| sampled), smallest and largest tension over nodes and samples, the end state."""
    try:
        model = TetherModel(*config.model_key)
        eq = solve_equilibrium(model)
    except (EquilibriumError, ValueError, ArithmeticError, np.linalg.LinAlgError) as error:
        return _failed(MONTECARLO_FIELDS, NO_EQUILIBRIUM, f"no equilibrium: {error}")
    try:
        y0 = config.perturbation.apply(model, eq.state)
        name = choose_integrator(model, y0) if integrator == AUTO else integrator
        options = auto_options(name) if integrator == AUTO else {}
        stepper = make_stepper(name, model, y0, reference=eq.state, **options)
        history = record(model, stepper, duration_s, sample_s)
    except (IntegrationError, ValueError, ArithmeticError, np.linalg.LinAlgError) as error:
        return _failed(MONTECARLO_FIELDS, REFUSED, f"integration refused: {error}")
    p = model.parameters
    pitch = np.degrees(np.arctan2(history.tip_y_m, history.tip_x_m))
    tension_max = max(float(np.max(model.tension(s))) for s in history.states) * p.tension_scale_n
    final = history.final()
    return {
        "peak_pitch_deg": float(np.max(np.abs(pitch))),
        "equilibrium_pitch_deg": float(np.degrees(np.arctan2(eq.tip_y, eq.tip_x))),
        "tension_min_N": float(np.min(history.tension_min_n)), "tension_max_N": tension_max,
        "slack_node_samples": float(np.sum(history.slack_nodes)),
        "final_x_l_m": final["x_l_m"], "final_y_l_m": final["y_l_m"], "final_u_l_m_s": final["u_l_m_s"],
        "final_v_l_m_s": final["v_l_m_s"], "final_length_m": final["length_m"], "steps": float(stepper.nsteps),
        "status": OK, "reason": "",
    }  # fmt: skip


def invalid_record(kind: str, error: ConfigError, modes: int = 0) -> Record:
    """The record of a point whose configuration RunConfig refuses."""
    fields = MONTECARLO_FIELDS if kind == "montecarlo" else STABILITY_FIELDS
    return _failed(fields, INVALID, f"invalid: {error}", modes if kind != "montecarlo" else 0)
