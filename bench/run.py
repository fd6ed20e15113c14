"""tethersim benchmarks: figures and ratios measured side by side in one run.

    python bench/run.py            # a table
    python bench/run.py --json     # one JSON object (the keys below), the table on stderr

Simulation speed is measured on the paper's 80 km / 1000 kg case with full aerodynamics. The paper's
"N = 40, L = 5" cannot be integrated on uniform nodes (the one-sided end stencils carry a growing
spurious mode, README), so the N = 40 case uses L = 3 on uniform nodes; the project's default grid
(20 global Chebyshev nodes) is measured beside it. Accuracy is the subsatellite position after one
orbit against DOP853 at rtol 1e-12. The speed-up against solve_ivp's RK45 (rtol 1e-8) is taken at
equal accuracy: RK4 runs at the largest step whose tip error is no larger than RK45's, and both
integrate model.rhs (the compiled right-hand side where numba is installed; the ratio against the
numpy right-hand side is printed beside it). One orbit of the paper's damped case (c = 2 kg/s,
Kelvin-Voigt damping) is timed with the integrator `tether simulate --integrator auto` chooses for it.
These rows, and the stability rows, run the paper's planar model; the 3-D rows ("_3d") time the same
cases in three dimensions beside it, in the same run, and print the ratios.
The fast orbit row (`orbit_fast_s`) is one orbit of the same N = 40 case with `etd2`, the exponential
integrator about the equilibrium, with its tip error against the same reference beside it.

Every ratio of two measured wall times is taken by `paired_ratio`: the repetitions of the two sides
interleaved (A B A B ...), the ratio formed per pair, its median reported under the key and the
lower and upper quartiles of the per-pair ratios under `<key>_spread`, so that a ratio does not move
with the machine's load as the two sides' separate minima do.

The reel rows ("deploy_") time one orbit of a deployment from 1 km to 20 km (exponential, l-dot/l = ln 20 per orbit,
the paper's altitude and subsatellite, full aerodynamics, planar) at N = 40 (L = 3 uniform) on the compiled reeled
kernel with each stepper that takes reeled runs, their tip and length errors against dopri5 at rtol 1e-11 beside
them (`deploy_orbit_n40_<integrator>_tip_error_m`, `_length_error_m`), the fastest of the rows within 0.5 m of it
under `deploy_orbit_n40_s` (rows under 1 s timed three times, the shortest counting), and the numpy/kernel ratio
of the same dopri5 steps (`deploy_kernel_speedup`, over the deployment's first 1/50 orbit).  `retrieval_orbit_n40_s`
times one orbit of a 1 m/s retrieval from 20 km (the same tether, N = 40, L = 3 Chebyshev, planar, full aerodynamics)
with the integrator and tolerances `auto` chooses, its tip and length errors against dopri5 at rtol 1e-10 beside it
(`retrieval_tip_error_m`, `retrieval_length_error_m`; the row counts within 0.5 m), shortest of three.
`damped_orbit_wall_s` is one orbit of the paper's damped case with the integrator and tolerances `auto` chooses.

Sweeps run on Dask (tether_analysis.sweeps): the cost of a stability point against N in one process,
one 30 x 30 map on a LocalCluster of one worker and of two (as `tether map` starts it, engine.local_cluster),
interleaved (the speed-up, a paired ratio; the scheduler's overhead per point: wall time minus the workers'
compute time), and the 100 x 100 map at N = 24 on two workers.

The deploy section runs the same node suite (the same processes and measurement: the ROS client's
latency, and the states lost against the bag and the sim's published count) with a tether/deploy goal,
20 km out from 80 km at up to 10 m/s, accepted before the window opens and still reeling when it
closes: keys `deploy_latency_p50_ms`, `deploy_latency_p99_ms`, `deploy_messages_lost` (with the counts,
`deploy_achieved_rate_factor` and `deploy_window_reeled_m`).

    python bench/run.py --only sweeps      # one section (simulation, stability, 3d, reel, sweeps, suite, deploy)
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import pickle
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.integrate
from domain_coordinator import domain_id

from tether_analysis.core import analyse
from tether_analysis.sweeps import stability_map
from tether_sim.core import (
    Discretization,
    IntegrationError,
    ModelOptions,
    Perturbation,
    ReelLaw,
    Stepper,
    TetherModel,
    make_stepper,
    solve_equilibrium,
)
from tether_sim.core.parameters import TetherParameters
from tether_sim.core.steppers.selection import auto_options, choose_integrator

ORBIT = 2.0 * math.pi  # dimensionless time of one orbit
TARGETS = {
    "orbit_wall_s": ("<=", 0.5),
    "real_time_factor": (">=", 10_000.0),
    "speedup_vs_rk45": (">=", 5.0),
    "orbit_fast_s": ("<=", 0.005),
    "orbit_fast_tip_error_l0": ("<=", 1e-6),
    "eig_first5_n115_s": ("<=", 0.05),
    "eig_dense_n115_s": ("<=", 0.5),
    "orbit_wall_s_3d": ("<=", 0.05),
    "orbit_wall_s_3d_global": ("<=", 0.05),
    "orbit_3d_over_planar": ("<=", 2.5),
    "orbit_3d_over_planar_global": ("<=", 2.5),
    "eig_first5_n115_3d_s": ("<=", 0.05),
    "deploy_orbit_n40_s": ("<=", 0.1),
    "retrieval_orbit_n40_s": ("<=", 0.2),
    "damped_orbit_wall_s": ("<=", 0.2),
    "map30_s": ("<=", 60.0),
    "map100_n24_s": ("<=", 60.0),
    "dask_speedup_2_workers": (">=", 1.8),
    "latency_p99_ms": ("<=", 20.0),
    "foxglove_latency_p99_ms": ("<=", 20.0),
    "messages_lost": ("<=", 0.0),
    "deploy_latency_p99_ms": ("<=", 20.0),
    "deploy_messages_lost": ("<=", 0.0),
}


#: The sections of the bench, in the order they run.
SECTIONS = ("simulation", "stability", "3d", "reel", "sweeps", "suite", "deploy")
#: The paper's planar model, which the rows without "_3d" time.
PLANAR = ModelOptions(planar=True)
#: Timed runs of each simulation-speed figure; the shortest counts (the others include interference).
REPEATS = 3
#: Interleaved pairs of runs behind each ratio (paired_ratio).
PAIRS = 7
#: Pairs of the one-worker / two-worker maps (SPEEDUP_MAP x SPEEDUP_MAP points, N = 24) behind dask_speedup_2_workers.
SPEEDUP_PAIRS = 5
SPEEDUP_MAP = 30
#: The integrator of the fast orbit row (orbit_fast_s).
FAST_INTEGRATOR = "etd2"


def timed(fn: Callable[[], object], repeats: int = 1) -> tuple[float, object]:
    """The shortest wall time of `repeats` runs of fn, and its value."""
    walls = []
    for _ in range(repeats):
        start = time.perf_counter()
        value = fn()
        walls.append(time.perf_counter() - start)
    return min(walls), value


@dataclass(frozen=True)
class PairedRatio:
    """Median of the per-pair ratios numerator / denominator, their quartiles, and each side's walls."""

    median: float
    spread: tuple[float, float]
    numerator_s: tuple[float, ...]
    denominator_s: tuple[float, ...]

    def store(self, out: dict, key: str) -> None:
        """out[key] = the median, out[key + "_spread"] = [lower quartile, upper quartile]."""
        out[key] = self.median
        out[f"{key}_spread"] = list(self.spread)

    def text(self) -> str:
        low, high = self.spread
        return f"{self.median:.2f} (quartiles {low:.2f}-{high:.2f} over {len(self.numerator_s)} pairs)"


def paired_ratio(numerator: Callable[[], object], denominator: Callable[[], object], pairs: int = PAIRS) -> PairedRatio:
    """Wall-time ratio numerator / denominator from interleaved runs: A B A B ..., one ratio per pair,
    so that both sides of a pair see the same load."""
    walls: list[tuple[float, float]] = []
    for _ in range(pairs):
        a = timed(numerator)[0]
        b = timed(denominator)[0]
        walls.append((a, b))
    ratios = np.array([a / b for a, b in walls])
    q1, median, q3 = np.percentile(ratios, [25, 50, 75])
    return PairedRatio(float(median), (float(q1), float(q3)), *(tuple(side) for side in zip(*walls, strict=True)))


def perturbed(model: TetherModel) -> np.ndarray:
    return Perturbation(tip_velocity_m_s=(0.0, 0.1)).apply(model, solve_equilibrium(model).state)


def tip_m(model: TetherModel, state: np.ndarray) -> np.ndarray:
    return np.array([state[model.layout.tip(c)] for c in model.layout.positions]) * model.parameters.length_m


#: RK4 step fractions (of the default, stability-set step) tried for the equal-accuracy comparison.
STEP_FRACTIONS = (1.0, 0.7, 0.5, 0.35, 0.25, 0.18, 0.125, 0.09, 0.0625)
#: dopri5 tolerances tried for it (the baseline's first).
DOPRI5_RTOLS = (1e-8, 7e-9, 5e-9, 3e-9, 2e-9, 1e-9)


def rk4_orbit(
    model: TetherModel, y0: np.ndarray, fraction: float = 1.0, repeats: int = REPEATS
) -> tuple[float, np.ndarray, int]:
    """Wall time, final state and step count of one orbit of RK4 at fraction x the default step."""
    step = fraction * make_stepper("rk4", model, y0).step_size
    steppers = []

    def run() -> np.ndarray:
        steppers.append(make_stepper("rk4", model, y0, step_size=step))
        return steppers[-1].advance_to(ORBIT)

    wall, y = timed(run, repeats)
    return wall, y, steppers[-1].nsteps


def dopri5_orbit(model: TetherModel, y0: np.ndarray, rtol: float) -> Stepper:
    """The dopri5 stepper after one orbit at rtol (atol = rtol / 100)."""
    stepper = make_stepper("dopri5", model, y0, rtol=rtol, atol=1e-2 * rtol)
    stepper.advance_to(ORBIT)
    return stepper


def simulation_speed(out: dict, log: Callable[[str], None]) -> None:
    grid = Discretization(40, 3, "uniform")
    model = TetherModel(TetherParameters(), grid, PLANAR)  # compiled right-hand side where numba is installed
    numpy_model = TetherModel(TetherParameters(), grid, PLANAR, backend="numpy")
    compiled = model.compiled_rhs is not None
    y0 = perturbed(model)
    rk4_orbit(model, y0, 0.01)  # loads the compiled kernels (cached on disk after the first run)
    make_stepper("dopri5", model, y0).advance_to(0.01)
    ref_s, ref = timed(
        lambda: scipy.integrate.solve_ivp(model.rhs, (0, ORBIT), y0, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
    )
    out["orbit_reference_dop853_s"] = ref_s

    def error_m(state: np.ndarray) -> float:
        return float(np.max(np.abs(tip_m(model, state) - tip_m(model, ref))))

    wall, y, steps = rk4_orbit(model, y0)
    numpy_wall, numpy_y, _ = rk4_orbit(numpy_model, y0)
    step = make_stepper("rk4", model, y0).step_size
    compiled_ratio = paired_ratio(
        lambda: make_stepper("rk4", numpy_model, y0, step_size=step).advance_to(ORBIT),
        lambda: make_stepper("rk4", model, y0, step_size=step).advance_to(ORBIT),
        pairs=3,
    )
    wall, numpy_wall = min(wall, *compiled_ratio.denominator_s), min(numpy_wall, *compiled_ratio.numerator_s)
    period = model.parameters.orbit_period_s
    out.update(
        orbit_wall_s=wall, real_time_factor=period / wall, orbit_steps=steps, orbit_tip_error_m=error_m(y),
        orbit_wall_s_numpy=numpy_wall, compiled_kernel=compiled,
        compiled_vs_numpy_state_difference=float(np.max(np.abs(y - numpy_y))),
    )  # fmt: skip
    compiled_ratio.store(out, "compiled_speedup")
    log(
        f"one orbit ({period:.0f} s), N = 40, L = 3 uniform, rk4 at its default step ({steps} steps): "
        f"{wall:.3f} s (x{period / wall:.0f} real time), tip error {error_m(y):.2e} m; "
        f"numpy right-hand side {numpy_wall:.3f} s -> compiled x{compiled_ratio.text()} "
        f"(states differ by {out['compiled_vs_numpy_state_difference']:.1e}; reference DOP853 1e-12: {ref_s:.1f} s)"
    )

    def rk45(fun: Callable) -> Callable[[], object]:
        return lambda: scipy.integrate.solve_ivp(fun, (0, ORBIT), y0, method="RK45", rtol=1e-8, atol=1e-10)

    base_s, base = timed(rk45(model.rhs))
    base_error = error_m(base.y[:, -1])
    out["rk45_tip_error_m"] = base_error
    # Equal accuracy: the largest RK4 step, and the loosest dopri5 tolerance, whose tip error is no
    # worse than the baseline's; the faster of the two is the project's answer to the baseline.
    for fraction in STEP_FRACTIONS:
        rk4_wall, matched, rk4_steps = rk4_orbit(model, y0, fraction, repeats=1)
        if error_m(matched) <= base_error:
            break
    rk4_wall, matched, rk4_steps = rk4_orbit(model, y0, fraction)
    rk4_error = error_m(matched)
    for rtol in DOPRI5_RTOLS:
        dopri5_wall, stepper = timed(lambda rtol=rtol: dopri5_orbit(model, y0, rtol), REPEATS)
        if error_m(stepper.y) <= base_error:
            break
    dopri5_error = error_m(stepper.y)
    matched_step = fraction * step
    best = (
        (lambda: make_stepper("rk4", model, y0, step_size=matched_step).advance_to(ORBIT))
        if rk4_wall <= dopri5_wall
        else (lambda: dopri5_orbit(model, y0, rtol))
    )
    best_name = "rk4" if rk4_wall <= dopri5_wall else "dopri5"
    against_rk45 = paired_ratio(rk45(model.rhs), best)
    against_rk45_numpy = paired_ratio(rk45(numpy_model.rhs), best, pairs=3)
    against_rk45.store(out, "speedup_vs_rk45")
    against_rk45_numpy.store(out, "speedup_vs_rk45_numpy_rhs")
    out.update(
        rk45_orbit_wall_s=min(base_s, *against_rk45.numerator_s),
        rk45_orbit_wall_s_numpy_rhs=min(against_rk45_numpy.numerator_s),
        rk4_matched_step_fraction=fraction, rk4_matched_wall_s=rk4_wall, rk4_matched_tip_error_m=rk4_error,
        dopri5_matched_rtol=rtol, dopri5_matched_wall_s=dopri5_wall, dopri5_matched_tip_error_m=dopri5_error,
    )  # fmt: skip
    log(f"equal accuracy against solve_ivp RK45 rtol 1e-8 (tip error {base_error:.2e} m; "
        f"{out['rk45_orbit_wall_s']:.3f} s on model.rhs, {out['rk45_orbit_wall_s_numpy_rhs']:.3f} s on the numpy "
        f"right-hand side): rk4 at {fraction:g} x its step ({rk4_steps} steps) {rk4_wall:.3f} s, tip error "
        f"{rk4_error:.2e} m; dopri5 rtol {rtol:g} ({stepper.nsteps} steps, {stepper.rejected} rejected) "
        f"{dopri5_wall:.3f} s, tip error {dopri5_error:.2e} m -> speed-up of {best_name} "
        f"{against_rk45.text()} ({against_rk45_numpy.text()} against the numpy right-hand side)")  # fmt: skip
    fast_orbit(out, log, model, y0, error_m)

    default = TetherModel(TetherParameters(), Discretization(), PLANAR)
    out["orbit_wall_s_default_grid"] = rk4_orbit(default, perturbed(default))[0]
    log(f"one orbit, default grid (20 global Chebyshev nodes), rk4: {out['orbit_wall_s_default_grid']:.3f} s")
    sizes, walls = (20, 40, 80, 115), []
    for n in sizes:
        m = TetherModel(TetherParameters(), Discretization(n, 3, "uniform"), PLANAR)
        walls.append(rk4_orbit(m, perturbed(m))[0])
    exponent = float(np.polyfit(np.log(sizes), np.log(walls), 1)[0])
    out.update(orbit_wall_s_n115=walls[-1], cost_exponent_n=exponent)
    log("orbit wall time, L = 3 uniform, rk4 at its default step, N = "
        + ", ".join(f"{n}: {w:.3f} s" for n, w in zip(sizes, walls, strict=True))
        + f"; cost ~ N^{exponent:.2f} (the stable step shrinks as 1/N, the work per step grows as N)")  # fmt: skip


def fast_orbit(
    out: dict, log: Callable[[str], None], model: TetherModel, y0: np.ndarray, error_m: Callable[[np.ndarray], float]
) -> None:
    """One orbit of simulation_speed's case with etd2 (steppers.exponential): its wall time with the
    stepper built beforehand (a Monte Carlo over one model reuses the matrix functions), the building
    itself, the tip error against the DOP853 reference, and the ratio to rk4 at its default step, each
    side's stepper built beforehand."""
    name = FAST_INTEGRATOR
    equilibrium = solve_equilibrium(model).state
    build_s, stepper = timed(lambda: make_stepper(name, model, y0, reference=equilibrium), REPEATS)
    stepper.advance_to(ORBIT)
    error = error_m(stepper.y) / model.parameters.length_m
    step = make_stepper("rk4", model, y0).step_size
    rk4_build_s = timed(lambda: make_stepper("rk4", model, y0, step_size=step), REPEATS)[0]
    rk4_pool = [make_stepper("rk4", model, y0, step_size=step) for _ in range(PAIRS)]
    fast_pool = [make_stepper(name, model, y0, reference=equilibrium) for _ in range(PAIRS + REPEATS)]
    wall = timed(lambda: fast_pool.pop().advance_to(ORBIT), REPEATS)[0]
    against_rk4 = paired_ratio(lambda: rk4_pool.pop().advance_to(ORBIT), lambda: fast_pool.pop().advance_to(ORBIT))
    wall = min(wall, *against_rk4.denominator_s)
    out.update(
        orbit_fast_s=wall, orbit_fast_integrator=name, orbit_fast_tip_error_l0=error, orbit_fast_steps=stepper.nsteps,
        orbit_fast_setup_s=build_s, orbit_fast_local_error_estimate=stepper.largest_estimate,
        orbit_rk4_prebuilt_s=min(against_rk4.numerator_s), orbit_rk4_setup_s=rk4_build_s,
    )  # fmt: skip
    against_rk4.store(out, "orbit_fast_speedup_vs_rk4")
    log(f"one orbit with {name} ({stepper.nsteps} steps, stepper built beforehand): {wall * 1e3:.2f} ms, tip error "
        f"{error:.2e} l0 ({error * model.parameters.length_m:.2e} m), largest local error estimate "
        f"{stepper.largest_estimate:.1e}; building it (Jacobian, eigendecomposition) {build_s * 1e3:.1f} ms; "
        f"rk4 built beforehand {out['orbit_rk4_prebuilt_s'] * 1e3:.1f} ms (building it {rk4_build_s * 1e3:.1f} ms) "
        f"-> x{against_rk4.text()}")  # fmt: skip


def damped_orbit(out: dict, log: Callable[[str], None]) -> None:
    """One orbit of the paper's damped case (80 km / 1000 kg, c = 2 kg/s, Kelvin-Voigt damping, full
    aerodynamics, the default 20-node grid) with the integrator `tether simulate` chooses for it."""
    model = TetherModel(TetherParameters(damping_kg_s=2.0), Discretization(), PLANAR)
    y0 = perturbed(model)
    integrator = choose_integrator(model, y0)
    make_stepper(integrator, model, y0).advance_to(1e-3)  # compiled loops loaded
    walls = []
    for _ in range(REPEATS):  # the shortest of three
        stepper = make_stepper(integrator, model, y0, **auto_options(integrator))
        wall, _ = timed(lambda stepper=stepper: stepper.advance_to(ORBIT))
        walls.append(wall)
    wall = min(walls)
    out.update(damped_orbit_wall_s=wall, damped_orbit_integrator=integrator)
    log(f"damped orbit (c = 2 kg/s, Kelvin-Voigt, N = 20): {integrator} {wall:.2f} s, {stepper.nsteps} steps")


def work_precision(out: dict, log: Callable[[str], None]) -> None:
    options = ModelOptions(reading="consistent", tether_aerodynamics=False, subsatellite_aerodynamics=False,
                           planar=True)  # fmt: skip
    model = TetherModel(TetherParameters(), Discretization(12), options)
    eq = solve_equilibrium(model)
    y0 = Perturbation(tip_velocity_m_s=(0.3, 0.5)).apply(model, eq.state)
    h0, scale = model.jacobi_integral(y0), model.jacobi_integral(y0) - model.jacobi_integral(eq.state)
    rows = {}
    for name, kwargs in (("rk4", {}), ("rational_rk", {}), ("dopri5", {"rtol": 1e-8, "atol": 1e-10}),
                         ("dopri5", {"rtol": 1e-10, "atol": 1e-12}), ("dop853", {"rtol": 1e-10, "atol": 1e-12}),
                         ("radau", {"rtol": 1e-8, "atol": 1e-10}), ("bdf", {"rtol": 1e-8, "atol": 1e-10}),
                         (FAST_INTEGRATOR, {})):  # fmt: skip
        label = f"{name} {kwargs['rtol']:g}" if kwargs else name
        try:
            wall, y = timed(lambda name=name, kwargs=kwargs: make_stepper(name, model, y0, **kwargs).advance_to(ORBIT))
        except IntegrationError as error:  # the guards stop a diverging run (tether_sim.core.guards)
            rows[label] = {"refused": str(error)}
            log(f"  {label:<16} refused: {error}")
            continue
        rows[label] = {"wall_s": wall, "jacobi_drift": abs(model.jacobi_integral(y) - h0) / scale}
        log(f"  {label:<16} {wall:8.3f} s   Jacobi drift / perturbation energy {rows[label]['jacobi_drift']:.2e}")
    for fraction in (0.5, 0.25):
        wall, y, _ = rk4_orbit(model, y0, fraction)
        name = f"rk4 x{fraction:g} step"
        rows[name] = {"wall_s": wall, "jacobi_drift": abs(model.jacobi_integral(y) - h0) / scale}
        log(f"  {name:<16} {wall:8.3f} s   Jacobi drift / perturbation energy {rows[name]['jacobi_drift']:.2e}")
    out["work_precision"] = rows


def stability(out: dict, log: Callable[[str], None]) -> None:
    model = TetherModel(TetherParameters(), Discretization(115, 3, "uniform"), PLANAR)
    analyse(model, modes=5, method="shift-invert")  # warm caches (grid operators)
    first5, _ = timed(lambda: analyse(model, modes=5, method="shift-invert"), REPEATS)
    eq = solve_equilibrium(model)
    dense, _ = timed(lambda: np.linalg.eigvals(model.jacobian(eq.state)), REPEATS)
    out.update(eig_first5_n115_s=first5, eig_dense_n115_s=dense)
    log(f"N = 115 (L = 3): equilibrium + first 5 modes (shift-invert) {first5 * 1e3:.1f} ms; "
        f"Jacobian + full dense spectrum {dense * 1e3:.1f} ms")  # fmt: skip
    lengths, masses = np.linspace(10.0, 110.0, 30), np.geomspace(100, 3800, 30)
    wall, _ = timed(lambda: stability_map(lengths, masses, discretization=Discretization(16), options=PLANAR, jobs=2))
    out["map30_s"] = wall
    log(f"30 x 30 stability map (Fig. 5), N = 16 global, 2 Dask workers: {wall:.1f} s")


def _map_sweep(nodes: int, lengths: int, masses: int):
    from tether_analysis.sweeps import Axis, Design, SweepStore, Work
    from tether_sim.config import RunConfig

    base = RunConfig().with_values({"nodes": nodes, "stencil": 0}).to_mapping()
    axes = (Axis("length_km", tuple(np.linspace(10.0, 110.0, lengths))),
            Axis("mass_kg", tuple(np.geomspace(100.0, 3800.0, masses))))  # fmt: skip
    return SweepStore(Work("stability", base, ("length_km", "mass_kg")), Design("grid", axes=axes))


def sweeps(out: dict, log: Callable[[str], None]) -> None:
    """Stability maps on Dask: cost per point against N, one worker against two, the 100 x 100 map."""
    from distributed import Client

    from tether_analysis.sweeps import run_sweep
    from tether_analysis.sweeps.engine import DaskEngine, InProcess, local_cluster

    costs = {}
    run_sweep(_map_sweep(8, 2, 2), InProcess())  # BLAS on one thread, kernels loaded
    for nodes in (12, 16, 24, 32, 48):
        store = _map_sweep(nodes, 4, 3)
        report = run_sweep(store, InProcess())
        costs[nodes] = report.wall_s / store.points
    out["sweep_point_s_by_nodes"] = {str(n): c for n, c in costs.items()}
    exponent = float(np.polyfit(np.log(list(costs)), np.log(list(costs.values())), 1)[0])
    log("stability point (equilibrium, first mode, resolution check), one process: " + ", ".join(
        f"N = {n}: {c * 1e3:.1f} ms" for n, c in costs.items()) + f"; cost ~ N^{exponent:.2f}")  # fmt: skip
    clusters, engines = [], {}
    try:
        for workers in (1, 2):
            start = time.perf_counter()
            cluster = local_cluster(workers)  # as `tether map --jobs 2` starts it
            client = Client(cluster)
            clusters.append((client, cluster))
            engines[workers] = DaskEngine(client, f"{workers} workers")
            run_sweep(_map_sweep(8, 4, 2 * workers), engines[workers])  # every worker's imports and kernels loaded
            run_sweep(_map_sweep(24, 2, 2 * workers), engines[workers])  # and the N = 24 grids' operators
            out[f"dask_cluster_start_{workers}_s"] = time.perf_counter() - start
        reports = {1: [], 2: []}

        def mapped(workers: int) -> None:
            store = _map_sweep(24, SPEEDUP_MAP, SPEEDUP_MAP)
            reports[workers].append((run_sweep(store, engines[workers]), store))

        speedup = paired_ratio(lambda: mapped(1), lambda: mapped(2), pairs=SPEEDUP_PAIRS)
        speedup.store(out, "dask_speedup_2_workers")
        report, store = min(reports[1], key=lambda item: item[0].wall_s)
        overhead = (report.wall_s - report.compute_s) / store.points
        out.update(dask_overhead_per_point_s=overhead, dask_overhead_fraction=overhead * store.points
                   / report.compute_s, dask_chunk_points=store.chunk)  # fmt: skip
        share = 100 * out["dask_overhead_fraction"]
        side = f"{SPEEDUP_MAP} x {SPEEDUP_MAP} map, N = 24"
        log(f"{side}, one worker: {report.wall_s:.1f} s in {report.chunks} tasks of {store.chunk} "
            f"points; scheduler overhead {overhead * 1e3:.2f} ms per point ({share:.1f} % of the work)")  # fmt: skip
        log(f"{side}, one worker against two, interleaved: speed-up x{speedup.text()} (one worker "
            f"{min(speedup.numerator_s):.1f} s, two {min(speedup.denominator_s):.1f} s at best)")  # fmt: skip
        store = _map_sweep(24, 100, 100)
        report = run_sweep(store, engines[2])
        out.update(map100_n24_s=report.wall_s, map100_n24_failed=report.failed)
        log(f"100 x 100 map (Fig. 5 ranges), N = 24 global, two workers: {report.wall_s:.1f} s "
            f"({report.wall_s / store.points * 1e3:.1f} ms per point, {report.failed} failed points)")
    finally:
        for client, cluster in clusters:
            client.close()
            cluster.close()


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


#: The deploy goal during the suite's deploy run: from the default 80 km, 20 km out at the deployer's 10 m/s
#: (0.01 m/s^2 to reach it), so that it is still reeling out when the window ends (rate factor 100: some
#: 1500 s of simulated time, about 10 km).
SUITE_DEPLOY_M = 20_000.0
SUITE_DEPLOY_RATE_M_S = 10.0


@dataclass
class SuiteRun:
    """What one run of the node suite measured (`run_node_suite`)."""

    latencies_ms: list[float]  # the ROS client's, publication (DDS source time) to receipt, every state
    published: int  # states the sim says it published (its diagnostics, once paused)
    recorded: int  # states in the recorder's bag
    rate: float  # achieved rate factor, median of the sim's diagnostics during the window
    state_rate_hz: float  # states received per wall second during the window
    window_lengths_m: tuple[float, float]  # the tether's length at the start and at the end of the window
    query_times: list[float]  # the live stability query after the window, cold then cached, s
    query_message: str  # the cold query's answer
    receipts: list  # the WebSocket client's (receipt ns, server log ns, payload)
    published_ns: dict[int, int]  # step count -> DDS source time of its first publication

    @property
    def lost(self) -> int:
        """States published that the client or the recorder did not get."""
        return max(0, self.published - min(self.recorded, len(self.latencies_ms)))

    def latency_percentiles_ms(self) -> tuple[float, float]:
        p50, p99 = np.percentile(self.latencies_ms, [50, 99])
        return float(p50), float(p99)


def run_node_suite(log: Callable[[str], None], seconds: float, deploy_m: float = 0.0) -> SuiteRun:
    """Sim (N = 115, 50 Hz, rate factor 100), analysis, recorder and live view as processes; a ROS client
    here and a Foxglove WebSocket client in a process of its own (bench/live_client.py) measure during a
    window of ``seconds``.  ``deploy_m`` > 0: a tether/deploy goal that far out (at SUITE_DEPLOY_RATE_M_S)
    is accepted before the window opens and runs through it."""
    import rclpy
    from ament_index_python.packages import get_package_prefix
    from diagnostic_msgs.msg import DiagnosticArray
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rclpy.action import ActionClient
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import SetBool

    from tether_msgs.action import Deploy
    from tether_msgs.msg import TetherState
    from tether_msgs.srv import QueryStability
    from tether_msgs_py import names
    from tether_msgs_py.qos import STREAM_QOS

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

    def exe(pkg: str, name: str) -> str:
        return str(Path(get_package_prefix(pkg)) / "lib" / pkg / name)

    workdir = Path(tempfile.mkdtemp(prefix="tethersim-bench-"))
    sim_args = ["-p", "nodes:=115", "-p", "stencil:=3", "-p", "distribution:=uniform", "-p", "rate_factor:=100.0",
                "-p", "publish_rate_hz:=50.0", "-p", "start_after_subscribers:=4"]  # fmt: skip
    port = free_port()
    commands = [
        [exe("tether_sim", "record"), "--ros-args", "-p", f"out_dir:={workdir}", "-p", "bag_name:=bench"],
        [exe("tether_analysis", "analysis")],
        [exe("tether_sim", "foxglove"), "--ros-args", "-p", f"port:={port}"],
        [exe("tether_sim", "sim"), "--ros-args", *sim_args],
    ]
    processes = [
        subprocess.Popen([sys.executable, *c], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for c in commands
    ]
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("bench_client", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    latencies, diagnostics, received_steps, lengths, published_ns = [], [], [], [], {}

    def on_state(msg: TetherState, info: dict) -> None:
        latencies.append((info["received_timestamp"] - info["source_timestamp"]) * 1e-6)
        received_steps.append(msg.step_count)
        lengths.append(msg.length_m)
        published_ns.setdefault(msg.step_count, info["source_timestamp"])

    node.create_subscription(TetherState, names.STATE_TOPIC, on_state, STREAM_QOS)
    receipts_path = workdir / "live_receipts.pickle"
    live = subprocess.Popen([sys.executable, str(Path(__file__).with_name("live_client.py")),
                             f"ws://127.0.0.1:{port}", "/" + names.STATE_TOPIC, str(receipts_path)])  # fmt: skip
    node.create_subscription(DiagnosticArray, names.DIAGNOSTICS_TOPIC, diagnostics.append, STREAM_QOS)
    client = node.create_client(QueryStability, names.STABILITY_SERVICE)

    def spin_for(duration: float, until: Callable[[], bool] = lambda: False) -> None:
        end = time.monotonic() + duration
        while time.monotonic() < end and not until():
            executor.spin_once(timeout_sec=0.02)

    sim = processes[-1]
    try:
        spin_for(30.0, lambda: len(latencies) > 0)
        if deploy_m > 0:
            deployer = ActionClient(node, Deploy, names.DEPLOY_ACTION)
            spin_for(30.0, deployer.server_is_ready)
            goal = Deploy.Goal(target_length_m=lengths[-1] + deploy_m, max_rate_m_s=SUITE_DEPLOY_RATE_M_S)
            sent = deployer.send_goal_async(goal)
            spin_for(30.0, sent.done)
            if not (sent.done() and sent.result().accepted):
                raise RuntimeError("the sim did not accept the deploy goal")
        start, first, first_diagnostics = time.monotonic(), len(latencies), len(diagnostics)
        start_length = lengths[-1]
        spin_for(seconds)
        wall, in_window = time.monotonic() - start, len(latencies) - first
        window_lengths = (start_length, lengths[-1])
        window_diagnostics = diagnostics[first_diagnostics:]
        query_times, answers = [], []
        for _ in range(2):  # cold, then cached
            t0 = time.perf_counter()
            future = client.call_async(QueryStability.Request(use_live_config=True, modes=5))
            spin_for(120.0, future.done)
            query_times.append(time.perf_counter() - t0)
            answers.append(future.result().message if future.done() else "no answer")
        pause = node.create_client(SetBool, names.PAUSE_SERVICE)
        future = pause.call_async(SetBool.Request(data=True))  # freeze the count, then read it
        spin_for(10.0, future.done)
        paused_at = len(diagnostics)
        spin_for(3.0, lambda: len(diagnostics) > paused_at + 1)
    finally:  # the sim first, so that the recorder and the clients have its last messages
        sim.send_signal(signal.SIGINT)
        sim.wait(timeout=20)
        spin_for(1.0)
        for process in processes[:-1]:
            process.send_signal(signal.SIGINT)
            process.wait(timeout=20)
        live.wait(timeout=20)
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    # the sim's statuses only: the analysis node and the live view publish on /diagnostics too
    sim_statuses = [
        {kv.key: kv.value for kv in status.values}
        for d in diagnostics for status in d.status if status.name.endswith(": simulation")
    ]  # fmt: skip
    window_statuses = [
        {kv.key: kv.value for kv in status.values}
        for d in window_diagnostics for status in d.status if status.name.endswith(": simulation")
    ]  # fmt: skip
    if not sim_statuses:
        raise RuntimeError(f"no diagnostics from the sim on {names.DIAGNOSTICS_TOPIC}: its published count is unknown")
    published = int(sim_statuses[-1]["states_published"])
    with (workdir / "bench" / "bench_0.mcap").open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        recorded_steps = [m.step_count for _, _, _, m in reader.iter_decoded_messages(topics=["/" + names.STATE_TOPIC])]
    if live.returncode != 0 or not receipts_path.is_file():
        raise RuntimeError(f"the Foxglove WebSocket client failed (exit {live.returncode})")
    receipts = pickle.loads(receipts_path.read_bytes())
    shutil.rmtree(workdir)  # the bag and the receipts have been read
    missed = sorted(set(recorded_steps) - set(received_steps))
    if missed:  # where in the run the client's losses fell (index among the recorded states)
        log(
            f"  client missed {len(missed)} state(s), at recorded index "
            + ", ".join(str(recorded_steps.index(k)) for k in missed[:10])
            + f" of {len(recorded_steps)}"
        )
    recorded = sum(
        count for cid, count in summary.statistics.channel_message_counts.items()
        if summary.channels[cid].topic == "/" + names.STATE_TOPIC
    )  # fmt: skip
    rates = [float(values["achieved_rate_factor"]) for values in window_statuses]
    return SuiteRun(
        latencies_ms=latencies, published=published, recorded=recorded,
        rate=float(np.nanmedian(rates)) if rates else math.nan,  # during the measurement window
        state_rate_hz=in_window / wall, window_lengths_m=window_lengths, query_times=query_times,
        query_message=answers[0], receipts=receipts, published_ns=published_ns,
    )  # fmt: skip


def node_suite(out: dict, log: Callable[[str], None], seconds: float) -> None:
    """The node suite at a fixed length (`run_node_suite`), and the live view's latency."""
    from rclpy.serialization import deserialize_message

    from tether_msgs.msg import TetherState

    run = run_node_suite(log, seconds)
    p50, p99 = run.latency_percentiles_ms()
    receipts, published_ns, query_times = run.receipts, run.published_ns, run.query_times
    if not receipts:
        raise RuntimeError("the Foxglove WebSocket client received no state")
    # Publish (the sample's DDS source time, seen by the ROS client) to WebSocket receipt, matched by step
    # count; a paused sim republishes its last state, so each step counts once, at its first publication.
    # The frame's log time is the server's DDS receipt: it splits the path into DDS and WebSocket parts.
    first_receipt: dict[int, tuple[int, int]] = {}
    for at, logged, payload in receipts:
        first_receipt.setdefault(deserialize_message(payload, TetherState).step_count, (at, logged))
    timed = [(at, logged, published_ns[step]) for step, (at, logged) in first_receipt.items() if step in published_ns]
    live_ms = [(at - sent) * 1e-6 for at, _, sent in timed]
    live_p50, live_p99 = np.percentile(live_ms, [50, 99])
    to_server_p99 = float(np.percentile([(logged - sent) * 1e-6 for _, logged, sent in timed], 99))
    published, recorded, received, rate = run.published, run.recorded, len(run.latencies_ms), run.rate
    out.update(
        latency_p50_ms=p50, latency_p99_ms=p99, messages_published=published,
        messages_received=received, messages_recorded=recorded, messages_lost=run.lost,
        achieved_rate_factor=rate, state_rate_hz=run.state_rate_hz,
        stability_cold_s=query_times[0], stability_cached_s=query_times[1],
        foxglove_latency_p50_ms=float(live_p50), foxglove_latency_p99_ms=float(live_p99),
        foxglove_messages_received=len(receipts), foxglove_states_timed=len(live_ms),
        foxglove_dds_to_server_p99_ms=to_server_p99,
    )  # fmt: skip
    log(f"node suite (N = 115, 50 Hz, rate factor 100): achieved rate factor {rate:.1f}, "
        f"{run.state_rate_hz:.1f} states/s; latency p50 {p50:.2f} ms, p99 {p99:.2f} ms; published {published}, "
        f"received {received}, recorded {recorded}; stability query cold {query_times[0] * 1e3:.0f} ms, "
        f"cached {query_times[1] * 1e3:.1f} ms")  # fmt: skip
    log(f"live view (ros2 run tether_sim foxglove, one WebSocket client): publish to client receipt p50 "
        f"{live_p50:.2f} ms, p99 {live_p99:.2f} ms over {len(live_ms)} distinct states "
        f"({len(receipts)} messages received); publish to the server's DDS receipt p99 "
        f"{to_server_p99:.2f} ms")  # fmt: skip


def deploy_suite(out: dict, log: Callable[[str], None], seconds: float) -> None:
    """The node suite under a deploy goal (`run_node_suite` with one running through the window)."""
    run = run_node_suite(log, seconds, deploy_m=SUITE_DEPLOY_M)
    p50, p99 = run.latency_percentiles_ms()
    (l_start, l_end), received = run.window_lengths_m, len(run.latencies_ms)
    out.update(
        deploy_latency_p50_ms=p50, deploy_latency_p99_ms=p99, deploy_messages_published=run.published,
        deploy_messages_received=received, deploy_messages_recorded=run.recorded, deploy_messages_lost=run.lost,
        deploy_achieved_rate_factor=run.rate, deploy_window_reeled_m=l_end - l_start,
    )  # fmt: skip
    log(f"node suite under a deploy goal ({SUITE_DEPLOY_M / 1e3:g} km out at <= {SUITE_DEPLOY_RATE_M_S:g} m/s): "
        f"{l_start / 1e3:.3f} to {l_end / 1e3:.3f} km during the window, achieved rate factor {run.rate:.1f}, "
        f"{run.state_rate_hz:.1f} states/s; latency p50 {p50:.2f} ms, p99 {p99:.2f} ms; published {run.published}, "
        f"received {received}, recorded {run.recorded}; the stability query after the window: "
        f"{run.query_message}")  # fmt: skip


def three_dimensional(out: dict, log: Callable[[str], None]) -> None:
    """The 3-D model beside the planar one: one orbit at N = 40 (global Chebyshev and L = 3 uniform) with
    rk4 on the compiled kernel, and the first 5 modes at N = 115 (two half-size shift-invert problems)."""
    for label, grid in (("", Discretization(40, 3, "uniform")), ("_global", Discretization(40))):
        walls = {}
        for planar in (True, False):
            model = TetherModel(TetherParameters(), grid, ModelOptions(planar=planar))
            kick = Perturbation(tip_velocity_m_s=(0.0, 0.1, 0.0 if planar else 0.1))
            y0 = kick.apply(model, solve_equilibrium(model).state)
            make_stepper("rk4", model, y0).advance_to(0.01)  # compiled kernels loaded
            walls[planar], _, steps = rk4_orbit(model, y0)
        out[f"orbit_wall_s_3d{label}"] = walls[False]
        out[f"orbit_3d_over_planar{label}"] = walls[False] / walls[True]
        log(f"one orbit, N = 40 {'global' if label else 'L = 3 uniform'}, rk4 ({steps} steps): 3-D "
            f"{walls[False]:.4f} s, planar {walls[True]:.4f} s -> ratio {walls[False] / walls[True]:.2f}")  # fmt: skip
    model = TetherModel(TetherParameters(), Discretization(115, 3, "uniform"))
    analyse(model, modes=5, method="shift-invert")  # warm caches (grid operators)
    first5, result = timed(lambda: analyse(model, modes=5, method="shift-invert"), REPEATS)
    out["eig_first5_n115_3d_s"] = first5
    planes = ", ".join(m.plane for m in result.modes)
    log(f"N = 115 (L = 3), 3-D: equilibrium + first 5 modes (shift-invert, two blocks) {first5 * 1e3:.1f} ms "
        f"(planes {planes}; planar {out.get('eig_first5_n115_s', math.nan) * 1e3:.1f} ms)")  # fmt: skip


#: The steppers that take reeled runs (etd2 freezes the fixed-length Jacobian) and their settings for the deployment:
#: rk4 at its stable step at the start (the shortest length, where the step is smallest), dopri5 at its defaults,
#: Radau at rtol 1e-6 (its steps are set by accuracy, not stability), rosw3 (Rosenbrock-W) at rtol 1e-4, the
#: tolerance of its accuracy contract on this run (steppers.rosenbrock_w).
DEPLOY_STEPPERS = (("rk4", {}), ("dopri5", {}), ("radau", {"rtol": 1e-6, "atol": 1e-9}),
                   ("rosw3", {"rtol": 1e-4, "atol": 1e-7}))  # fmt: skip
#: A deployment row faster than this (s) is timed REPEATS times, the shortest counting (the slow rows run once).
DEPLOY_REPEAT_BELOW_S = 1.0
#: The reference of the deployment rows' errors: dopri5 at rtol 1e-11 (atol 1e-13).
DEPLOY_REFERENCE_RTOL = 1e-11
#: A row counts for deploy_orbit_n40_s only when its tip position and its length after the orbit are both within
#: this of the reference (m; 5e-4 l0 at l0 = 1 km, rosw3's contract, 2.5e-5 of the 20 km deployed).
DEPLOY_TOLERANCE_M = 0.5
#: The deployment's start and end lengths (m), reached in one orbit by l-dot / l = ln(end / start) / period.
DEPLOY_LENGTHS_M = (1000.0, 20000.0)
#: The share of the orbit over which the numpy and the compiled right-hand side run the same dopri5 steps.
DEPLOY_RATIO_SPAN = ORBIT / 50


def deployment(out: dict, log: Callable[[str], None]) -> None:
    """One orbit of an exponential deployment from 1 km to 20 km at N = 40 (L = 3 uniform), planar, with each stepper
    that takes reeled runs on the compiled reeled kernel; the numpy/kernel ratio of the same dopri5 steps."""
    start_m, end_m = DEPLOY_LENGTHS_M
    parameters = TetherParameters(length_m=start_m)
    grid = Discretization(40, 3, "uniform")
    law = ReelLaw("exponential", exponential_per_s=math.log(end_m / start_m) / parameters.orbit_period_s)
    fixed = TetherModel(parameters, grid, PLANAR)
    model = TetherModel(parameters, grid, PLANAR, reel=law)
    numpy_model = TetherModel(parameters, grid, PLANAR, reel=law, backend="numpy")
    y0 = model.reeled_start(solve_equilibrium(fixed).state)
    for name in ("dopri5", "rk4", "rosw3"):  # compiled loops loaded
        make_stepper(name, model, y0).advance_to(1e-3)
    reference = make_stepper("dopri5", model, y0, rtol=DEPLOY_REFERENCE_RTOL, atol=1e-2 * DEPLOY_REFERENCE_RTOL)
    exact = reference.advance_to(ORBIT)
    rows, velocity = {}, parameters.orbit_rate_rad_s * start_m
    for name, settings in DEPLOY_STEPPERS:
        walls = []
        while not walls or (min(walls) < DEPLOY_REPEAT_BELOW_S and len(walls) < REPEATS):
            stepper = make_stepper(name, model, y0, **settings)
            wall, y = timed(lambda stepper=stepper: stepper.advance_to(ORBIT))
            walls.append(wall)
        wall = min(walls)
        pitch = math.degrees(math.atan2(y[model.layout.tip("y")], y[model.layout.tip("x")]))
        tip_error = float(np.abs(tip_m(model, y) - tip_m(model, exact)).max())
        length_error = abs(y[-2] - exact[-2]) * start_m
        rows[name] = (wall, y[-2] * start_m, pitch, max(tip_error, length_error) <= DEPLOY_TOLERANCE_M)
        out[f"deploy_orbit_n40_{name}_s"] = wall
        out[f"deploy_orbit_n40_{name}_steps"] = stepper.nsteps
        out[f"deploy_orbit_n40_{name}_tip_error_m"] = tip_error
        out[f"deploy_orbit_n40_{name}_length_error_m"] = length_error
        jacobians = f", {stepper.njev} Jacobians" if hasattr(stepper, "njev") else ""
        log(f"  {name:<7} {wall:7.3f} s, {stepper.nsteps} steps ({stepper.nfev} evaluations{jacobians}): length "
            f"{y[-2] * start_m:.1f} m, rate {y[-1] * velocity:.3f} m/s, pitch {pitch:.2f} deg; against dopri5 at "
            f"rtol {DEPLOY_REFERENCE_RTOL:g}: tip {tip_error:.3g} m, length {length_error:.3g} m"
            f"{'' if rows[name][3] else f' (beyond {DEPLOY_TOLERANCE_M:g} m: not counted)'}")  # fmt: skip
    best = min((name for name in rows if rows[name][3]), key=lambda name: rows[name][0])
    steady = 0.5 * math.degrees(math.asin(-4 * law.exponential_per_s / (3 * parameters.orbit_rate_rad_s)))
    out.update(deploy_orbit_n40_s=rows[best][0], deploy_orbit_n40_integrator=best, deploy_final_length_m=rows[best][1],
               deploy_final_pitch_deg=rows[best][2], deploy_steady_pitch_deg=steady)  # fmt: skip
    ratio = paired_ratio(
        lambda: make_stepper("dopri5", numpy_model, y0).advance_to(DEPLOY_RATIO_SPAN),
        lambda: make_stepper("dopri5", model, y0).advance_to(DEPLOY_RATIO_SPAN),
        pairs=3,
    )
    ratio.store(out, "deploy_kernel_speedup")
    log(f"one orbit ({parameters.orbit_period_s:.0f} s) of a deployment {start_m / 1e3:g} -> {end_m / 1e3:g} km "
        f"(l-dot/l = {law.exponential_per_s:.3e} 1/s), N = 40, L = 3 uniform, planar: {best} {rows[best][0]:.3f} s "
        f"(closed-form steady pitch {steady:.2f} deg); numpy right-hand side against the kernel over "
        f"1/{ORBIT / DEPLOY_RATIO_SPAN:.0f} orbit of dopri5 steps: x{ratio.text()}")  # fmt: skip


#: The retrieval row: 20 km hauled in at 1 m/s for one orbit (to 14.7 km), its reference dopri5 at this rtol.
RETRIEVAL_START_M, RETRIEVAL_RATE_M_S, RETRIEVAL_REFERENCE_RTOL = 20000.0, -1.0, 1e-10


def retrieval(out: dict, log: Callable[[str], None]) -> None:
    """One orbit of a 1 m/s retrieval from 20 km at N = 40 (L = 3 Chebyshev), planar, full aerodynamics, with the
    integrator and tolerances `auto` chooses, against dopri5 at rtol 1e-10."""
    parameters = TetherParameters(length_m=RETRIEVAL_START_M)
    grid = Discretization(40, 3, "chebyshev")
    fixed = TetherModel(parameters, grid, PLANAR)
    model = TetherModel(parameters, grid, PLANAR, reel=ReelLaw("rate", rate_m_s=RETRIEVAL_RATE_M_S))
    y0 = model.reeled_start(solve_equilibrium(fixed).state)
    integrator = choose_integrator(model, y0)
    make_stepper(integrator, model, y0).advance_to(1e-3)  # compiled loops loaded
    exact = make_stepper("dopri5", model, y0, rtol=RETRIEVAL_REFERENCE_RTOL,
                         atol=1e-2 * RETRIEVAL_REFERENCE_RTOL).advance_to(ORBIT)  # fmt: skip
    walls = []
    for _ in range(REPEATS):
        stepper = make_stepper(integrator, model, y0, **auto_options(integrator))
        wall, y = timed(lambda stepper=stepper: stepper.advance_to(ORBIT))
        walls.append(wall)
    tip_error = float(np.abs(tip_m(model, y) - tip_m(model, exact)).max())
    length_error = abs(y[-2] - exact[-2]) * RETRIEVAL_START_M
    within = max(tip_error, length_error) <= DEPLOY_TOLERANCE_M
    out.update(retrieval_orbit_n40_s=min(walls) if within else math.inf, retrieval_orbit_n40_integrator=integrator,
               retrieval_orbit_n40_steps=stepper.nsteps, retrieval_tip_error_m=tip_error,
               retrieval_length_error_m=length_error, retrieval_final_length_m=y[-2] * RETRIEVAL_START_M)  # fmt: skip
    log(f"one orbit of a {RETRIEVAL_RATE_M_S:g} m/s retrieval from {RETRIEVAL_START_M / 1e3:g} km, N = 40, L = 3 "
        f"Chebyshev, planar: {integrator} {min(walls):.3f} s, {stepper.nsteps} steps, length "
        f"{y[-2] * RETRIEVAL_START_M:.1f} m; against dopri5 at rtol {RETRIEVAL_REFERENCE_RTOL:g}: "
        f"tip {tip_error:.3g} m, "
        f"length {length_error:.3g} m"
        f"{'' if within else f' (beyond {DEPLOY_TOLERANCE_M:g} m: not counted)'}")  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--suite-seconds", type=float, default=15.0, help="wall time of each node-suite window")
    parser.add_argument("--only", choices=SECTIONS, action="append", help="run only this section (repeatable)")
    args = parser.parse_args()
    chosen = set(args.only or SECTIONS)
    stream = sys.stderr if args.json else sys.stdout

    def log(text: str) -> None:
        print(text, file=stream, flush=True)

    out: dict = {}
    if "simulation" in chosen:
        log("== simulation speed")
        simulation_speed(out, log)
        damped_orbit(out, log)
        log("== accuracy per cost (consistent reading, no drag or damping, N = 12, one orbit)")
        work_precision(out, log)
    if "stability" in chosen:
        log("== stability analysis")
        stability(out, log)
    if "3d" in chosen:
        log("== three dimensions")
        three_dimensional(out, log)
    if "reel" in chosen:
        log("== deployment (reeled kernel)")
        deployment(out, log)
        retrieval(out, log)
    if "sweeps" in chosen:
        log("== sweeps on Dask")
        sweeps(out, log)
    suites = [(title, measure) for section, title, measure in (
        ("suite", "node suite", node_suite), ("deploy", "node suite under a deploy goal", deploy_suite),
    ) if section in chosen]  # fmt: skip
    if suites:
        with contextlib.ExitStack() as stack:  # the exported ROS_DOMAIN_ID, else a free one held for the runs
            if not os.environ.get("ROS_DOMAIN_ID"):
                os.environ["ROS_DOMAIN_ID"] = str(stack.enter_context(domain_id()))
            for title, measure in suites:
                log(f"== {title}")
                measure(out, log, args.suite_seconds)
    log("== targets")
    for key, (op, limit) in TARGETS.items():
        if key not in out:
            continue
        value = out[key]
        ok = value <= limit if op == "<=" else value >= limit
        log(f"  {key:<20} {value:>12.4g}  target {op} {limit:g}  {'met' if ok else 'NOT met'}")
    if args.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
