"""The `tether` command line: the model and its analysis for researchers, SI units in flags.

    tether equilibrium --length-km L --mass-kg M [...] [--json]
    tether eigen --length-km L --mass-kg M [--modes K] [...] [--json]
    tether simulate --length-km L --mass-kg M --duration-s T [--perturb KIND=A,B] [--reel LAW] [--out FILE]
    tether map --length-km A:B:K --mass-kg A:B:K [--variant V] [--out FILE.csv|DIR.zarr] [--plot FILE.png]
               [--converge] [--jobs J | --scheduler tcp://HOST:PORT | --scheduler-file FILE]
    tether sweep --grid NAME=A:B:K ... | --sample NAME=LOW:HIGH ... --samples K [--out FILE.csv|DIR.zarr]
    tether montecarlo --runs K --draw NAME=normal:MEAN:SD ... --duration-s T [--out FILE.csv|DIR.zarr]
    tether paper --out DIR
    tether solar [--nodes N] [--time-utc T] [--longitude-deg LON] [--json]
    tether demo [--scenario NAME|FILE] [--sim-duration-s T] [--rate-factor F] [--out DIR] [--json]
    tether bag reindex DIR

Bad arguments exit with status 2 and one line `tether: error: <reason>`.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import sys
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from tether_analysis.core import analyse, stability_summary
from tether_analysis.core.stability import AUTO_MAX_NODES, AUTO_START_NODES, VERDICTS, analyse_auto, next_nodes
from tether_analysis.core.sweep import MAX_JOBS, STATUSES
from tether_analysis.output import OutputError, atomic_output, check_writable
from tether_analysis.sweeps import SWEEP_PARAMETERS, Design, EngineError, StoreError, SweepStore, Work
from tether_analysis.sweeps.design import MAX_POINTS, Axis, axis_values, parse_axis, parse_distribution, parse_range
from tether_analysis.sweeps.parameters import MODEL_PARAMETERS, NRLMSIS_PARAMETERS, config_changes, parameter
from tether_sim.config import (
    DEFAULT_MAX_REEL_RATE_M_S,
    MODEL_VARIANTS,
    NRLMSIS_KEYS,
    REEL_SPECS,
    ConfigError,
    RunConfig,
    checked_atmosphere,
    checked_parameters,
)
from tether_sim.core import (
    ATMOSPHERE_MODELS,
    DAMPING_MODELS,
    INTEGRATORS,
    AtmosphereOptions,
    Discretization,
    EquilibriumError,
    IntegrationError,
    ModelOptions,
    ParameterError,
    Perturbation,
    TetherModel,
    TetherParameters,
    make_stepper,
    record,
    solve_equilibrium,
)
from tether_sim.core.steppers.selection import (
    AUTO,
    AUTO_OPTIONS,
    MAX_EXPLICIT_STEPS_PER_ORBIT,
    STIFF_INTEGRATOR,
    auto_options,
    choose_integrator,
)

EXIT_INTERRUPTED = 130  # the shell's code for SIGINT
EXIT_USAGE = 2
EXIT_BROKEN_PIPE = 141  # the shell's code for SIGPIPE: the reader of stdout went away
#: Most nodes a converged map tries (--max-nodes default).
CONVERGE_MAX_NODES = 48
#: Modes `tether eigen` lists by default.
DEFAULT_EIGEN_MODES = 10
#: Most samples of a `tether simulate` time history.
MAX_SAMPLES = 1_000_000


class CliError(Exception):
    """A reason to stop with a one-line message."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"tether: error: {message}\n")

    def parse_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: Any = None
    ) -> argparse.Namespace:
        parsed = super().parse_args(args, namespace)
        for name, value in vars(parsed).items():  # Python 3.11 turns --flag=-- into [], unconverted, unchecked
            if isinstance(value, list) and (value == [] or [] in value):
                self.error(f"argument {self._flag_of(name)}: expected one argument")
        return parsed

    def _flag_of(self, dest: str) -> str:
        """The option that stores into `dest`, in this parser or its subcommands' (--dest when none)."""
        parsers: list[argparse.ArgumentParser] = [self]
        while parsers:
            parser = parsers.pop()
            for action in parser._actions:
                if isinstance(action, argparse._SubParsersAction):
                    parsers.extend(action.choices.values())
                elif action.dest == dest and action.option_strings:
                    return action.option_strings[-1]
        return "--" + dest.replace("_", "-")


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value}")
    return value


def _nodes_or_auto(text: str) -> int | str:
    """--nodes N or auto (raise N until the verdict is resolved: stability.analyse_auto)."""
    return AUTO if text == AUTO else _positive_int(text)


def _jobs(text: str) -> int:
    value = _positive_int(text)
    if value > MAX_JOBS:
        raise argparse.ArgumentTypeError(f"at most {MAX_JOBS} worker processes, got {value}")
    return value


def _add_model_arguments(parser: argparse.ArgumentParser, auto_nodes: bool = False) -> None:
    """The model's flags; auto_nodes: --nodes also takes, and defaults to, auto (the stability verdict's N)."""
    defaults = TetherParameters()
    grid = Discretization()
    g = parser.add_argument_group("physical parameters (defaults: the paper's)")
    g.add_argument(
        "--length-km", type=_finite_float, default=defaults.length_m / 1e3, help="unstretched length l0 [km]"
    )
    g.add_argument(
        "--mass-kg", type=_finite_float, default=defaults.subsatellite_mass_kg, help="subsatellite mass M [kg]"
    )
    g.add_argument(
        "--damping",
        type=_finite_float,
        default=defaults.damping_kg_s,
        metavar="KG_PER_S",
        help="tether damping c [kg/s] (the law: --damping-model)",
    )
    g.add_argument(
        "--tether-cd",
        type=_finite_float,
        default=defaults.tether_drag_coefficient,
        metavar="X",
        help="tether drag coefficient C_d",
    )
    g.add_argument(
        "--sat-cd",
        type=_finite_float,
        default=defaults.subsatellite_drag_coefficient,
        metavar="X",
        help="subsatellite drag coefficient C_D",
    )
    g.add_argument(
        "--area",
        type=_finite_float,
        default=defaults.subsatellite_area_m2,
        metavar="M2",
        help="subsatellite reference area S [m^2]",
    )
    g.add_argument(
        "--altitude-km", type=_finite_float, default=defaults.altitude_m / 1e3, help="Shuttle altitude R_B - R_E [km]"
    )
    d = parser.add_argument_group("discretization and model variant")
    if auto_nodes:
        d.add_argument("--nodes", type=_nodes_or_auto, default=AUTO, metavar="N",
                       help=f"number of nodes N, or auto (default): N = {AUTO_START_NODES}, then 4/3 the last, "
                       f"until the verdict is resolved (at most {AUTO_MAX_NODES})")  # fmt: skip
    else:
        d.add_argument("--nodes", type=_positive_int, default=grid.nodes, metavar="N", help="number of nodes N")
    d.add_argument(
        "--stencil", type=_positive_int, default=grid.stencil, metavar="L", help="adjacent nodes per derivative L"
    )
    d.add_argument(
        "--distribution", choices=("uniform", "chebyshev"), default=grid.distribution, help="node distribution"
    )
    d.add_argument(
        "--reading",
        choices=("paper", "consistent"),
        default="paper",
        help="outer derivative d/ds (paper) or d/ds0 (consistent)",
    )
    _add_damping_model_argument(d)
    d.add_argument("--no-tether-drag", action="store_true", help="switch off aerodynamics on the tether")
    d.add_argument("--no-sat-drag", action="store_true", help="switch off aerodynamics on the subsatellite")
    d.add_argument("--massless", action="store_true", help="massless straight tether (Fig. 6 case 1)")
    _add_planar_argument(d)
    _add_atmosphere_arguments(parser)


#: The flag of each atmosphere key of the run configuration.
ATMOSPHERE_FLAGS = {"atmosphere": "--atmosphere", "f107": "--f107", "f107a": "--f107a", "ap": "--ap",
                    "time_utc": "--time-utc", "longitude_deg": "--longitude-deg"}  # fmt: skip


def _add_atmosphere_arguments(parser: argparse.ArgumentParser, choose: bool = True, indices: bool = True) -> None:
    """--atmosphere and the NRLMSIS inputs (choose=False: the inputs only, for a command of its own atmospheres;
    indices=False: without --f107, --f107a, --ap, for `tether map`, whose axes they are)."""
    d = AtmosphereOptions()
    a = parser.add_argument_group("atmosphere")
    if choose:
        a.add_argument(
            "--atmosphere",
            choices=ATMOSPHERE_MODELS,
            default=d.model,
            help="density profile: ussa1976 (US Standard Atmosphere 1976, the paper's) or nrlmsis (NRLMSIS 2.1 "
            "with the indices below, nothing fetched)",
        )
    if choose and indices:
        a.add_argument("--f107", type=_finite_float, metavar="SFU",
                       help=f"nrlmsis: daily F10.7 of the previous day [sfu] (default {d.f107:g})")  # fmt: skip
        a.add_argument("--f107a", type=_finite_float, metavar="SFU",
                       help=f"nrlmsis: 81-day mean F10.7 [sfu] (default {d.f107a:g})")  # fmt: skip
        a.add_argument("--ap", type=_finite_float, metavar="AP", help=f"nrlmsis: daily Ap (default {d.ap:g})")
    a.add_argument("--time-utc", metavar="ISO8601",
                   help=f"nrlmsis: date and time of the profile, UTC (default {d.time_utc})")  # fmt: skip
    a.add_argument("--longitude-deg", type=_finite_float, metavar="DEG",
                   help=f"nrlmsis: longitude on the equator [deg] (default {d.longitude_deg:g})")  # fmt: skip


def atmosphere_options(args: argparse.Namespace, model: str | None = None) -> AtmosphereOptions:
    """The atmosphere the flags describe (model: the one to take instead of --atmosphere); CliError naming
    the flag for a bad value, and for an nrlmsis input given with the ussa1976 atmosphere."""
    model = model or args.atmosphere
    given = {k: getattr(args, k) for k in NRLMSIS_KEYS if getattr(args, k, None) is not None}
    if model == "ussa1976" and given:
        raise CliError(f"{ATMOSPHERE_FLAGS[next(iter(given))]}: an nrlmsis input; give --atmosphere nrlmsis with it")
    try:
        return checked_atmosphere(AtmosphereOptions(), {"atmosphere": model, **given})
    except ConfigError as error:
        raise CliError(f"{ATMOSPHERE_FLAGS[error.key]}: {error.reason}") from None


def _add_planar_argument(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    parser.add_argument(
        "--planar",
        action="store_true",
        help="the paper's planar model (state 4(N-1)); default: 3-D, with the orbit-normal z and its rate w",
    )


def _add_damping_model_argument(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    parser.add_argument(
        "--damping-model",
        choices=DAMPING_MODELS,
        default=ModelOptions().damping_model,
        help="what --damping multiplies: kelvin_voigt (default), c l0 times the strain rate, which only removes "
        "energy (no mode grows because of it); paper, c times ds/dt as eq. 4 prints it, whose unresolved "
        "modes grow (Table 3 is computed with it)",
    )


def build_model(args: argparse.Namespace) -> TetherModel:
    """The model the flags describe; invalid values raise CliError naming the flag's parameter."""
    values = {
        "altitude_m": args.altitude_km * 1e3,
        "length_m": args.length_km * 1e3,
        "subsatellite_mass_kg": args.mass_kg,
        "damping_kg_s": args.damping,
        "tether_drag_coefficient": args.tether_cd,
        "subsatellite_drag_coefficient": args.sat_cd,
        "subsatellite_area_m2": args.area,
    }
    defaults = TetherParameters()
    atmosphere = atmosphere_options(args)
    try:  # only the changed values, so that a value out of the model's range is named
        parameters = checked_parameters(defaults, {k: v for k, v in values.items() if v != getattr(defaults, k)})
        nodes = AUTO_START_NODES if args.nodes == AUTO else args.nodes
        stencil = None if args.stencil is None else min(args.stencil, nodes) if args.nodes == AUTO else args.stencil
        discretization = Discretization(nodes, stencil, args.distribution)
        options = ModelOptions(
            reading=args.reading,
            damping_model=args.damping_model,
            tether_aerodynamics=not args.no_tether_drag,
            subsatellite_aerodynamics=not args.no_sat_drag,
            massless_tether=args.massless,
            atmosphere=atmosphere,
            planar=args.planar,
        )
        return TetherModel(parameters, discretization, options)
    except (ParameterError, ValueError) as error:
        raise CliError(str(error)) from None


def _equilibrium(model: TetherModel) -> Any:
    try:
        return solve_equilibrium(model)
    except EquilibriumError as error:
        raise _no_equilibrium(model, error) from None


def _no_equilibrium(model: TetherModel, error: EquilibriumError) -> CliError:
    """The reason, naming the parameters that differ from the paper's (the ones to look at)."""
    defaults = TetherParameters().to_dict()
    changed = [k for k, v in model.parameters.to_dict().items() if v != defaults[k]]
    return CliError(f"{', '.join(changed) or 'parameters'}: {error}")


def _describe(model: TetherModel) -> dict[str, Any]:
    d = model.discretization
    return {
        "parameters": model.parameters.to_dict(),
        "discretization": {"nodes": d.nodes, "stencil": d.stencil_size, "distribution": d.distribution},
        "options": asdict(model.options),
        "orbit_rate_rad_s": model.parameters.orbit_rate_rad_s,
    }


def strict_json(value: Any) -> Any:
    """value for a strict JSON parser: every NaN or infinite float becomes None (null)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [strict_json(v) for v in value]
    return value


def _print_json(value: Any) -> None:
    """One JSON object on stdout, without the NaN/Infinity tokens that strict parsers refuse."""
    print(json.dumps(strict_json(value), allow_nan=False))


def _print_table(title: str, rows: dict[str, float]) -> None:
    print(title)
    width = max(len(k) for k in rows)
    for key, value in rows.items():
        print(f"  {key:<{width}}  {value:.6g}")


def cmd_equilibrium(args: argparse.Namespace) -> int:
    model = build_model(args)
    eq = _equilibrium(model)
    result = {"equilibrium": eq.summary(), "products": model.products.to_dict(), **_describe(model)}
    if args.json:
        _print_json(result)
    else:
        _print_table(f"equilibrium (l0 = {args.length_km:g} km, M = {args.mass_kg:g} kg)", eq.summary())
        _print_table("characteristic products", model.products.to_dict())
    return 0


def _parse_perturbation(items: Sequence[str]) -> Perturbation:
    kinds = {"velocity": "tip_velocity_m_s", "displacement": "tip_displacement_m"}
    fields: dict[str, tuple[float, ...]] = {}
    for item in items:
        kind, _, values = item.partition("=")
        if kind not in kinds:
            raise CliError(
                f"--perturb: unknown kind {kind!r} (velocity=VX,VY[,VZ] in m/s or displacement=DX,DY[,DZ] in m)"
            )
        try:
            components = tuple(float(v) for v in values.split(","))
        except ValueError:
            components = ()
        if len(components) not in (2, 3):
            raise CliError(f"--perturb: expected {kind}=A,B or {kind}=A,B,C with two or three numbers, got {item!r}")
        if not all(math.isfinite(c) for c in components):
            raise CliError(f"--perturb: components must be finite, got {item!r}")
        fields[kinds[kind]] = components
    return Perturbation(**fields)


#: What `--integrator auto` takes for a reeled run: adaptive, as the spectrum moves with the length.


def _reeled(model: TetherModel, y0: Any, spec: str) -> tuple[TetherModel, Any]:
    """The model with the reel law of `spec` (validated by RunConfig) and its start from y0."""
    try:
        config = RunConfig(model.parameters, model.discretization, model.options).with_reel(spec)
    except ConfigError as error:
        raise CliError(f"--reel: {error.reason}") from None
    reeled = TetherModel(model.parameters, model.discretization, model.options, reel=config.reel)
    return reeled, reeled.reeled_start(y0)


def cmd_simulate(args: argparse.Namespace) -> int:
    model = build_model(args)
    if not args.duration_s > 0:
        raise CliError(f"--duration-s: must be > 0, got {args.duration_s:g}")
    if not args.sample_s > 0:
        raise CliError(f"--sample-s: must be > 0, got {args.sample_s:g}")
    if not args.duration_s / args.sample_s <= MAX_SAMPLES:
        raise CliError(f"--sample-s: at most {MAX_SAMPLES} samples over --duration-s, got {args.sample_s:g} s")
    _output_file("--out", args.out, (".csv", ".npz"))
    eq = _equilibrium(model)
    perturbation = _parse_perturbation(args.perturb or ["velocity=0,0.1"])
    try:
        y0 = perturbation.apply(model, eq.state)
    except ValueError as error:  # a z component for the planar model
        raise CliError(f"--perturb: {error}") from None
    if args.reel:  # the equilibrium above stays the fixed-length one, at the starting length
        model, y0 = _reeled(model, y0, args.reel)
    integrator = choose_integrator(model, y0) if args.integrator == AUTO else args.integrator
    options = auto_options(integrator) if args.integrator == AUTO else {}
    try:  # guarded (tether_sim.core.guards): stability limit, Jacobi budget, material bounds
        stepper = make_stepper(integrator, model, y0, reference=eq.state, **options)
    except IntegrationError as error:
        raise CliError(f"refused at the start: {error}") from None
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as error:  # the equilibrium itself was usable
        raise CliError(f"--perturb: the integrator cannot start from the perturbed state ({error})") from None
    try:
        history = record(model, stepper, args.duration_s, args.sample_s)
    except IntegrationError as error:
        raise CliError(str(error)) from None
    if args.out:
        _write_history(Path(args.out), history)
    summary = history.summary()
    summary["steps"] = float(stepper.nsteps)
    summary["rhs_evaluations"] = float(stepper.nfev)
    if args.json:
        final = history.final()
        reel = {"reel": model.reel.describe()} if model.reel is not None else {}
        _print_json({"equilibrium": eq.summary(), "history": summary, "final": final, "integrator": integrator,
                     **_describe(model), **reel})  # fmt: skip
    else:
        _print_table(f"equilibrium (l0 = {args.length_km:g} km, M = {args.mass_kg:g} kg)", eq.summary())
        _print_table(f"time history ({integrator}, {summary['duration_s']:g} s)", summary)
        _print_table("end state", history.final())
        if args.out:
            print(f"wrote {args.out}")
    return 0


def _output_file(flag: str, name: str | None, suffixes: tuple[str, ...] | None = None) -> None:
    """An output file of the command line, checked before any work: a known format, its folder made."""
    if not name:
        return
    path = Path(name)
    if suffixes and path.suffix not in suffixes:
        raise CliError(f"{flag}: unknown format {path.suffix!r} (use {' or '.join(suffixes)})")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise CliError(f"{flag}: cannot create {path.parent}: {error.strerror or error}") from None
    try:
        check_writable(path)  # a read-only folder or a name too long: before the work, not after
    except OutputError as error:
        raise CliError(f"{flag}: {error}") from None
    if path.exists() and not path.is_file():
        raise CliError(f"{flag}: {path} is not a file")


def _write_history(path: Path, history: Any) -> None:
    columns = {
        "time_s": history.time_s,
        "x_l_m": history.tip_x_m,
        "y_l_m": history.tip_y_m,
        "tension_shuttle_N": history.tension_shuttle_n,
        "tension_subsatellite_N": history.tension_subsatellite_n,
        "length_m": history.length_m,
        "unstretched_length_m": history.unstretched_length_m,
        "reel_rate_m_s": history.reel_rate_m_s,
    }
    try:
        with atomic_output(path) as stream:
            if path.suffix == ".npz":
                np.savez(stream, states=history.states, **columns)
            else:
                data = np.column_stack(list(columns.values()))
                np.savetxt(stream, data, delimiter=",", header=",".join(columns), comments="", fmt="%.10g")
    except OSError as error:
        raise CliError(f"--out: {error}") from None


def cmd_eigen(args: argparse.Namespace) -> int:
    if args.modes is not None and args.modes <= 0:
        raise CliError(f"--modes: must be > 0, got {args.modes}")
    model = build_model(args)
    modes = DEFAULT_EIGEN_MODES if args.modes is None else args.modes
    if args.modes is None:  # a default this command chose is never refused
        modes = min(modes, model.state_size)
    else:  # a model has as many eigenvalues as state variables
        largest = model if args.nodes != AUTO else auto_largest_model(model)
        if args.modes > largest.state_size:
            most = f"N = {largest.discretization.nodes}{', the most --nodes auto takes' if args.nodes == AUTO else ''}"
            raise CliError(f"--modes: this model has at most {largest.state_size} modes ({most}), got {args.modes}")
    try:
        result = analyse_auto(model, modes=modes) if args.nodes == AUTO else analyse(model, modes=modes)
    except EquilibriumError as error:
        raise _no_equilibrium(model, error) from None
    if args.modes is not None and len(result.modes) < modes:  # on stderr: --json keeps its output
        print(
            f"tether eigen: note: --modes {modes}: the model has {len(result.modes)} modes "
            f"(N = {result.nodes}; more nodes give more), all listed",
            file=sys.stderr,
        )
    summary = stability_summary(result)
    if args.json:
        _print_json(summary)
        return 0
    case = f"l0 = {args.length_km:g} km, M = {args.mass_kg:g} kg, c = {args.damping:g} kg/s"
    grid = f"N = {result.nodes}{', auto' if args.nodes == AUTO else ''}"
    print(f"{case}: {verdict_word(result.verdict)} ({grid}: {result.reason})")
    print(f"  {'mode':>4}  {'n [1/s]':>11}  {'phi [rad/s]':>11}  {'period [s]':>10}  plane  kind")
    for k, mode in enumerate(result.modes, 1):
        period = 2 * math.pi / mode.imag_rad_s if mode.imag_rad_s > 0 else math.inf
        note = "" if mode.resolved else "  (not resolved at this N)"
        print(
            f"  {k:>4}  {mode.real_1_s:>+11.3e}  {mode.imag_rad_s:>11.4e}  {period:>10.1f}  {mode.plane:<5}  "
            f"{mode.kind}{note}"
        )
    _print_table("equilibrium", summary["equilibrium"])  # type: ignore[arg-type]
    return 0


def auto_largest_model(model: TetherModel) -> TetherModel:
    """The model on the finest grid --nodes auto may take (N = 16, 21, ... up to AUTO_MAX_NODES)."""
    nodes = AUTO_START_NODES
    while next_nodes(nodes) <= AUTO_MAX_NODES:
        nodes = next_nodes(nodes)
    grid = model.discretization
    stencil = None if grid.stencil is None else min(grid.stencil, nodes)
    return TetherModel(model.parameters, Discretization(nodes, stencil, grid.distribution), model.options)


#: The verdicts in one letter, as the solar table prints them.
VERDICT_LETTERS = {"stable": "s", "unstable": "U", "unresolved": "?"}


def verdict_word(verdict: str) -> str:
    """The verdict as the console tables print it: stable, UNSTABLE, UNRESOLVED."""
    return verdict if verdict == "stable" else verdict.upper()


def _require_nrlmsis(args: argparse.Namespace, flags: dict[str, str]) -> None:
    """CliError for an nrlmsis input among the swept or fixed parameters {name: the flag that gave it}
    without --atmosphere nrlmsis (under another atmosphere it changes nothing); and for one given twice."""
    for name, flag in flags.items():
        if name not in NRLMSIS_PARAMETERS:
            continue
        if args.atmosphere != "nrlmsis":
            raise CliError(f"{flag}: {name} is an nrlmsis input; give --atmosphere nrlmsis with it")
        if getattr(args, name, None) is not None:
            raise CliError(f"{flag}: {name} is given by {ATMOSPHERE_FLAGS[name]} too")


def _sweep_base(args: argparse.Namespace, fixed: dict[str, float]) -> dict[str, Any]:
    """The base RunConfig of a sweep as its mapping: discretization, variant and damping law of the
    flags, the fixed parameter values {sweep name: value}; CliError naming the key of a bad one."""
    values: dict[str, Any] = {"nodes": args.nodes, "stencil": args.stencil or 0, "distribution": args.distribution}
    values["damping_model"] = args.damping_model
    values["planar"] = bool(getattr(args, "planar", False))
    if hasattr(args, "atmosphere"):
        atmosphere = atmosphere_options(args)
        values.update({"atmosphere": atmosphere.model, **{key: getattr(atmosphere, key) for key in NRLMSIS_KEYS}})
    if getattr(args, "variant", None):
        values.update(MODEL_VARIANTS[args.variant].flags)
    try:
        values.update(config_changes(RunConfig(), fixed))
        return RunConfig().with_values(values).to_mapping()
    except (ConfigError, ValueError) as error:
        raise CliError(str(error)) from None


def _check_values(base: dict[str, Any], names: Sequence[str], rows: Sequence[Sequence[float]]) -> None:
    """Every given combination of swept values is a valid RunConfig (CliError naming the key)."""
    config = RunConfig().with_values(base)
    for row in rows:
        try:
            config.with_values(config_changes(config, dict(zip(names, row, strict=True))))
        except ConfigError as error:
            raise CliError(str(error)) from None


def _engine_out(args: argparse.Namespace) -> Path | None:
    """--out checked before any work (.csv or .zarr); --jobs with --scheduler refused."""
    if (args.scheduler or args.scheduler_file) and args.jobs is not None:
        raise CliError("--jobs: sizes the local cluster; an existing cluster (--scheduler) has its own workers")
    if args.scheduler and args.scheduler_file:
        raise CliError("--scheduler-file: give the cluster by its address or by its scheduler file, not both")
    if not args.out:
        return None
    out = Path(args.out)
    if out.suffix not in (".csv", ".zarr"):
        raise CliError(f"--out: unknown format {out.suffix!r} (use .csv or .zarr)")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        check_writable(out)
    except OutputError as error:
        raise CliError(f"--out: {error}") from None
    except OSError as error:
        raise CliError(f"--out: cannot create {out.parent}: {error.strerror or error}") from None
    if out.suffix == ".csv" and out.exists() and not out.is_file():
        raise CliError(f"--out: {out} is not a file")
    return out


def _run_sweep(args: argparse.Namespace, work: Work, design: Design) -> SweepStore:
    """The sweep on the engine of the flags, its records kept (and resumed) where --out says."""
    from tether_analysis.sweeps.runner import execute, store_path

    if design.points > MAX_POINTS:
        raise CliError(f"at most {MAX_POINTS} points in one sweep, got {design.points}")
    out = _engine_out(args)
    path = store_path(out)
    try:
        store, report = execute(work, design, out, args.jobs, args.scheduler, args.scheduler_file)
    except StoreError as error:
        raise CliError(f"--out: {error}") from None
    except EngineError as error:
        raise CliError(f"--scheduler: {error}") from None
    except OSError as error:  # the store could not be written (a full disk): what it had is removed
        if path is not None and path != out and path.exists():
            import shutil

            shutil.rmtree(path, ignore_errors=True)
        reason = error.strerror or str(error)
        raise CliError(f"--out: cannot write {out}: {reason}") from None
    print(f"computed {report.computed} points in {report.wall_s:.1f} s on {report.workers} worker(s)"
          + (f" ({report.reused} were done before)" if report.reused else ""), file=sys.stderr)  # fmt: skip
    return store


def _write_outputs(store: SweepStore, out: Path | None, csv_writer: Any) -> None:
    if out is None:
        return
    if out.suffix == ".csv":
        try:
            csv_writer(store, out)
        except OSError as error:
            raise CliError(f"--out: {error}") from None
        store.remove()
    print(f"wrote {out}")


def _report_failures(store: SweepStore) -> None:
    """The reasons of the points that failed, most frequent first (at most three), on stderr."""
    failed = store.status > 0
    if not np.any(failed):
        return
    reasons: dict[str, int] = {}
    for reason in store.reasons[failed]:
        reasons[reason] = reasons.get(reason, 0) + 1
    for reason, count in sorted(reasons.items(), key=lambda kv: -kv[1])[:3]:
        print(f"  {count} point(s): {reason}", file=sys.stderr)


def _discretization_arguments(p: argparse.ArgumentParser, nodes: int, distribution: str) -> None:
    _add_damping_model_argument(p)
    p.add_argument("--nodes", type=_positive_int, default=nodes, metavar="N", help="number of nodes N")
    p.add_argument("--stencil", type=_positive_int, default=None, metavar="L", help="adjacent nodes L (default N)")
    p.add_argument("--distribution", choices=("uniform", "chebyshev"), default=distribution)


def _converge_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--converge", action="store_true",
        help="choose N per point from --nodes up: the smallest N whose first-mode real part is within 1 %% of "
        "the one at 3N/4 (the N used is reported per point)",
    )  # fmt: skip
    p.add_argument("--max-nodes", type=_positive_int, default=CONVERGE_MAX_NODES, metavar="N",
                   help=f"most nodes --converge tries (default {CONVERGE_MAX_NODES})")  # fmt: skip


def _engine_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("where it runs (Dask)")
    g.add_argument("--jobs", type=_jobs, default=None,
                   help="worker processes of the local Dask cluster (default and most: the cores; 1: in this "
                   "process, no cluster)")  # fmt: skip
    g.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask cluster (`dask scheduler`)")
    g.add_argument("--scheduler-file", metavar="FILE", help="run on the Dask cluster this scheduler file names")
    g.add_argument("--out", help="records as CSV (.csv) or as a Zarr store (.zarr); a rerun resumes an interrupted one")


def _sweep_work(args: argparse.Namespace, base: dict[str, Any], names: Sequence[str], modes: int) -> Work:
    if args.converge and args.max_nodes < args.nodes:
        raise CliError(f"--max-nodes: must be >= --nodes ({args.nodes}), got {args.max_nodes}")
    kind = "converged" if args.converge else "stability"
    return Work(kind, base, tuple(names), modes=modes, max_nodes=args.max_nodes if args.converge else 0)


def cmd_map(args: argparse.Namespace) -> int:
    axes: list[Axis] = []
    fixed: dict[str, float] = {}
    for name in MODEL_PARAMETERS:
        text = getattr(args, f"axis_{name}")
        if text is None:
            continue
        try:
            values = axis_values(text, parameter(name).flag)
        except ValueError as error:
            raise CliError(str(error)) from None
        if values.size == 1:
            fixed[name] = float(values[0])
        else:
            axes.append(Axis(name, tuple(float(v) for v in values)))
    if len(axes) > 2:
        raise CliError(f"{parameter(axes[2].name).flag}: a map has two axes, got {len(axes)} (tether sweep takes more)")
    for name in ("length_km", "mass_kg"):  # the paper's axes, always in the CSV
        if name not in fixed and all(a.name != name for a in axes):
            fixed[name] = float(getattr(RunConfig().parameters, parameter(name).key)) / parameter(name).scale
    _require_nrlmsis(args, {name: parameter(name).flag for name in [*fixed, *(a.name for a in axes)]})
    base = _sweep_base(args, fixed)
    names = [a.name for a in axes]
    # every value of each axis (the others at their first), then the corners: the characteristic
    # products are monotonic in each parameter, so the corners bound the grid
    first = [a.values[0] for a in axes]
    rows = [[*first[:j], v, *first[j + 1 :]] for j, a in enumerate(axes) for v in a.values]
    rows += [list(corner) for corner in itertools.product(*[(a.values[0], a.values[-1]) for a in axes])]
    _check_values(base, names, rows)
    if args.plot:
        _output_file("--plot", args.plot, (".png",))
        if len(axes) < 2:
            raise CliError("--plot: needs two parameters with at least two values each")
    design = Design("grid", axes=tuple(axes))
    store = _run_sweep(args, _sweep_work(args, base, names, 1), design)
    from tether_analysis.sweeps.output import plot_map, write_map_csv

    _write_outputs(store, Path(args.out) if args.out else None, write_map_csv)
    if args.plot:
        try:
            print(f"wrote {plot_map(store, Path(args.plot))}")
        except OSError as error:
            raise CliError(f"--plot: {error}") from None
    _report_failures(store)
    failed = int(np.sum(np.isnan(store.columns["first_real_1_s"])))
    print(f"{store.points} points, {verdict_counts(store)}, {failed} failed")
    if args.converge:
        used = store.columns["nodes_used"][store.columns["nodes_used"] > 0]
        unconverged = int(np.sum(store.status == STATUSES.index("not_converged")))
        if used.size:
            print(f"nodes per point: {used.min()} to {used.max()} (median {np.median(used):g}), "
                  f"{unconverged} not converged by N = {args.max_nodes}")  # fmt: skip
    return 0


def verdict_counts(store: SweepStore) -> str:
    """"K unstable, K unresolved": the points of each verdict as the store holds them (`verdict`), the one count
    every output of a map gives."""
    verdict = store.columns["verdict"]
    return ", ".join(f"{int(np.sum(verdict == VERDICTS.index(v)))} {v}" for v in ("unstable", "unresolved"))


def _named_values(items: Sequence[str] | None, flag: str) -> dict[str, float]:
    """--set NAME=VALUE ... as {name: value}."""
    out: dict[str, float] = {}
    for item in items or []:
        name, sep, text = item.partition("=")
        try:
            if not sep:
                raise ValueError(f"expected NAME=VALUE, got {item!r}")
            parameter(name)
            value = _finite_float(text)
        except (ValueError, argparse.ArgumentTypeError) as error:
            raise CliError(f"{flag}: {error}") from None
        out[name] = value
    return out


def cmd_sweep(args: argparse.Namespace) -> int:
    if bool(args.grid) == bool(args.sample):
        raise CliError("--grid: give the parameters either as --grid NAME=A:B:K or as --sample NAME=LOW:HIGH")
    if args.modes <= 0:
        raise CliError(f"--modes: must be > 0, got {args.modes}")
    try:
        if args.grid:
            design = Design("grid", axes=tuple(parse_axis(text) for text in args.grid))
        else:
            if args.samples is None:
                raise ValueError("--samples: how many points to draw from the --sample ranges")
            design = Design(args.method, ranges=tuple(parse_range(text) for text in args.sample),
                            count=args.samples, seed=args.seed)  # fmt: skip
    except ValueError as error:
        flag = "--grid" if args.grid else "--sample"
        raise CliError(str(error) if str(error).startswith("--") else f"{flag}: {error}") from None
    if len(set(design.names)) != len(design.names):
        raise CliError("--grid: a parameter is given twice")
    fixed = _named_values(args.set, "--set")
    if set(fixed) & set(design.names):
        raise CliError(f"--set: {sorted(set(fixed) & set(design.names))[0]} is swept too")
    swept = "--grid" if args.grid else "--sample"
    _require_nrlmsis(args, {**dict.fromkeys(fixed, "--set"), **dict.fromkeys(design.names, swept)})
    base = _sweep_base(args, fixed)
    store = _run_sweep(args, _sweep_work(args, base, design.names, args.modes), design)
    from tether_analysis.sweeps.output import plot_map, write_sweep_csv

    _write_outputs(store, Path(args.out) if args.out else None, write_sweep_csv)
    if args.plot:
        if design.method != "grid" or len(design.axes) != 2:
            raise CliError("--plot: needs a grid of two parameters")
        try:
            print(f"wrote {plot_map(store, Path(args.plot))}")
        except OSError as error:
            raise CliError(f"--plot: {error}") from None
    _report_failures(store)
    print(f"{store.points} points, {verdict_counts(store)}, {int(np.sum(store.status > 0))} failed or not converged")
    return 0


def cmd_montecarlo(args: argparse.Namespace) -> int:
    if not args.duration_s > 0:
        raise CliError(f"--duration-s: must be > 0, got {args.duration_s:g}")
    if not args.sample_s > 0 or args.duration_s / args.sample_s > MAX_SAMPLES:
        raise CliError(f"--sample-s: must be > 0 with at most {MAX_SAMPLES} samples, got {args.sample_s:g}")
    try:
        ranges = tuple(parse_distribution(text) for text in args.draw)
    except ValueError as error:
        raise CliError(f"--draw: {error}") from None
    fixed = _named_values(args.set, "--set")
    _require_nrlmsis(args, {**dict.fromkeys(fixed, "--set"), **{r.name: "--draw" for r in ranges}})
    base = _sweep_base(args, fixed)
    design = Design("montecarlo", ranges=ranges, count=args.runs, seed=args.seed)
    work = Work("montecarlo", base, design.names, duration_s=args.duration_s, sample_s=args.sample_s,
                integrator=args.integrator)  # fmt: skip
    store = _run_sweep(args, work, design)
    from tether_analysis.sweeps.output import write_sweep_csv

    _write_outputs(store, Path(args.out) if args.out else None, write_sweep_csv)
    _report_failures(store)
    ok = store.status == 0
    c = store.columns
    if np.any(ok):
        print(f"peak pitch {np.min(c['peak_pitch_deg'][ok]):.4g} to {np.max(c['peak_pitch_deg'][ok]):.4g} deg; "
              f"tension {np.min(c['tension_min_N'][ok]):.4g} to {np.max(c['tension_max_N'][ok]):.4g} N")  # fmt: skip
    print(f"{store.points} runs, {int(np.sum(ok))} completed, {int(np.sum(~ok))} failed")
    return 0


def cmd_paper(args: argparse.Namespace) -> int:
    from .paper.report import regenerate

    try:
        Path(args.out).mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise CliError(f"--out: cannot create {args.out}: {error.strerror or error}") from None
    try:
        regenerate(Path(args.out), quick=args.quick, jobs=args.jobs)
    except OSError as error:  # each file is written whole or not at all (output.atomic_output)
        raise CliError(f"--out: {error}") from None
    return 0


def cmd_solar(args: argparse.Namespace) -> int:
    from .paper.solar import solar_levels, solar_table
    from .paper.tables import TABLE3_GRID

    base = atmosphere_options(args, model="nrlmsis")
    try:
        grid = Discretization(args.nodes if args.nodes is not None else TABLE3_GRID.nodes)
    except ValueError as error:
        raise CliError(f"--nodes: {str(error).partition(': ')[2]}") from None
    levels = solar_levels(base)
    rows = solar_table(grid, levels)
    if args.json:
        _print_json({
            "nodes": grid.nodes,
            "atmospheres": {name: asdict(atmosphere) for name, atmosphere in levels.items()},
            "rows": [row.record() for row in rows],
        })  # fmt: skip
        return 0
    print(f"Table 3, first mode n [1/s] (stable: s, unstable: U, unresolved: ?), N = {grid.nodes}, NRLMSIS 2.1 at "
          f"{base.time_utc} UTC, longitude {base.longitude_deg:g} deg")  # fmt: skip
    for name, atmosphere in levels.items():
        if atmosphere.model == "nrlmsis":
            print(f"  {name}: F10.7 = {atmosphere.f107:g}, F10.7a = {atmosphere.f107a:g}, Ap = {atmosphere.ap:g}")
    names = list(levels)
    print(f"  {'l0 km':>5} {'M kg':>5} {'c kg/s':>6} {'paper':>10}" + "".join(f" {n:>12}" for n in names))
    for row in rows:
        cells = "".join(f" {row.first[n].real:>+10.3e} {VERDICT_LETTERS[row.verdict[n]]}" for n in names)
        r = row.row
        print(f"  {r.length_km:>5g} {r.mass_kg:>5g} {r.damping_kg_s:>6g} {r.first.real:>+10.3e}{cells}")
    return 0


def demo_mode_lines(modes: Sequence[dict[str, Any]], peaks_rad_s: Sequence[float], duration_s: float) -> list[str]:
    """The demo's table of the first six modes (as `tether eigen` lists them: rates, plane, kind) with
    the spectral peak of y_l nearest to each, within two resolution bins of a window of duration_s."""
    lines = [f"  {'mode':>4}  {'n [1/s]':>11}  {'phi [rad/s]':>11}  plane  kind         nearest spectral peak (y_l)"]
    near = 2 * 2 * math.pi / duration_s
    for k, mode in enumerate(modes[:6], 1):
        peaks = [p for p in peaks_rad_s if abs(p - mode["imag"]) <= near]
        seen = f"{min(peaks, key=lambda p: abs(p - mode['imag'])):.4e} rad/s" if peaks else "none within 2 bins"
        lines.append(f"  {k:>4}  {mode['real']:>+11.3e}  {mode['imag']:>11.4e}  {mode['plane']:<5}  "
                     f"{mode['kind']:<12} {seen}")  # fmt: skip
    return lines


def cmd_demo(args: argparse.Namespace) -> int:
    from .demo import DemoError, run_demo

    say = (lambda text: print(text, file=sys.stderr)) if args.json else print
    config_dir = Path(args.config_dir) if args.config_dir else None
    try:
        result = run_demo(
            args.scenario, args.sim_duration_s, args.rate_factor, Path(args.out), config_dir, log=say
        )
    except DemoError as error:
        raise CliError(str(error)) from None
    if args.json:
        _print_json(result.to_json())
        return 0
    _print_table("equilibrium", result.equilibrium)
    print(f"stability: {verdict_word(result.verdict)}")
    for line in demo_mode_lines(result.modes, result.peaks_rad_s, args.sim_duration_s):
        print(line)
    print(f"simulated {result.sim_time_s:.0f} s in {result.wall_time_s:.1f} s of wall time")
    print(f"recording: {result.bag}")
    for topic, count in result.topics.items():
        print(f"  {topic:<28} {count:>7} messages")
    return 0


def cmd_bag_reindex(args: argparse.Namespace) -> int:
    from tether_sim.recording.bag import BagError
    from tether_sim.recording.reindex import reindex

    try:
        result = reindex(Path(args.dir))
    except BagError as error:
        raise CliError(str(error)) from None
    for contents in result.files:
        state = f"rebuilt ({contents.dropped_bytes} bytes of a cut chunk dropped)" if contents.rebuilt else "complete"
        print(f"{contents.path}: {state}, {contents.message_count} messages")
    print(f"wrote {result.metadata_path}")
    for topic, count in result.counts.items():
        print(f"  {topic:<28} {count:>7} messages")
    return 0


def make_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="tether", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("equilibrium", help="steady state (eqs. 19-22) and characteristic products")
    _add_model_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=cmd_equilibrium)

    p = sub.add_parser("eigen", help="stability of the equilibrium: eigenvalues and mode kinds (eqs. 23-24)")
    _add_model_arguments(p, auto_nodes=True)
    p.add_argument("--modes", type=int, default=None, metavar="K",
                   help=f"number of modes to list (default {DEFAULT_EIGEN_MODES}, or all the model has)")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=cmd_eigen)

    p = sub.add_parser("map", help="first-mode real part over a grid of two parameters (Figs. 4-6)")
    defaults = RunConfig().to_mapping()
    for name in MODEL_PARAMETERS:
        row = SWEEP_PARAMETERS[name]
        default = float(defaults[row.key]) / row.scale if name != "damping" else 0.0
        needs = " (--atmosphere nrlmsis)" if name in NRLMSIS_PARAMETERS else ""
        p.add_argument(row.flag, metavar="A:B:K", default="0" if name == "damping" else None, dest=f"axis_{name}",
                       help=f"{row.label.replace('$', '')}{needs}: A:B:K, A:B:K:log, V1,V2,... or one value "
                       f"(default {default:g})")  # fmt: skip
    cases = ", ".join(str(variant.fig6_case) for variant in MODEL_VARIANTS.values())
    p.add_argument("--variant", choices=tuple(MODEL_VARIANTS), default="full", help=f"model (Fig. 6 cases {cases})")
    _discretization_arguments(p, 16, "chebyshev")
    _converge_arguments(p)
    _engine_arguments(p)
    _add_atmosphere_arguments(p, indices=False)
    _add_planar_argument(p)
    p.add_argument("--plot", help="write the map with its n = 0 boundary (PNG, and PDF beside it)")
    p.set_defaults(handler=cmd_map)

    p = sub.add_parser("sweep", help="equilibrium, first modes and verdict over N parameters (grid or samples)")
    p.add_argument("--grid", action="append", metavar="NAME=A:B:K",
                   help=f"a grid axis (repeat per parameter); NAME one of {', '.join(SWEEP_PARAMETERS)}")  # fmt: skip
    p.add_argument("--sample", action="append", metavar="NAME=LOW:HIGH[:log]", help="a sampled range (repeat)")
    p.add_argument("--samples", type=_positive_int, metavar="K", help="number of samples")
    p.add_argument("--method", choices=("lhs", "random"), default="lhs", help="sampling: Latin hypercube or random")
    p.add_argument("--seed", type=int, default=0, help="seed of the samples")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="a fixed parameter (repeat)")
    p.add_argument("--modes", type=int, default=3, metavar="K", help="modes recorded per point")
    p.add_argument("--variant", choices=tuple(MODEL_VARIANTS), default="full", help=f"model (Fig. 6 cases {cases})")
    _discretization_arguments(p, 16, "chebyshev")
    _converge_arguments(p)
    _engine_arguments(p)
    _add_atmosphere_arguments(p)
    p.add_argument("--plot", help="for a grid of two parameters: the map with its n = 0 boundary (PNG)")
    p.set_defaults(handler=cmd_sweep)

    p = sub.add_parser("montecarlo", help="nonlinear runs from perturbations drawn from distributions")
    p.add_argument("--runs", type=_positive_int, required=True, metavar="K", help="number of runs")
    p.add_argument("--draw", action="append", required=True, metavar="NAME=normal:MEAN:SD|uniform:LOW:HIGH",
                   help=f"a drawn quantity (repeat); NAME one of {', '.join(SWEEP_PARAMETERS)}")  # fmt: skip
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="a fixed parameter (repeat)")
    p.add_argument("--seed", type=int, default=0, help="seed of the draws (run i depends on it and i only)")
    p.add_argument("--duration-s", type=_finite_float, required=True, help="simulated time of each run [s]")
    p.add_argument("--sample-s", type=_finite_float, default=10.0, help="sampling interval [s]")
    p.add_argument("--integrator", choices=(AUTO, *INTEGRATORS), default=AUTO, help="time stepper (as simulate)")
    p.add_argument("--variant", choices=tuple(MODEL_VARIANTS), default="full", help=f"model (Fig. 6 cases {cases})")
    _discretization_arguments(p, Discretization().nodes, Discretization().distribution)
    _engine_arguments(p)
    _add_atmosphere_arguments(p)
    p.set_defaults(handler=cmd_montecarlo, converge=False)

    p = sub.add_parser("paper", help="regenerate Tables 3-4 and Figs. 2-8 with the deviations from the paper")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--quick", action="store_true", help="coarser grids and shorter runs (a smoke test)")
    p.add_argument("--jobs", type=_jobs, default=None, help="worker processes (default and most: the cores)")
    p.set_defaults(handler=cmd_paper)

    p = sub.add_parser("solar", help="Table 3's first modes under solar minimum, mean and maximum (NRLMSIS 2.1)")
    p.add_argument("--nodes", type=_positive_int, default=None, metavar="N", help="number of nodes N (default 24)")
    _add_atmosphere_arguments(p, choose=False)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=cmd_solar)

    p = sub.add_parser("demo", help="run sim, analysis and recorder as ROS 2 processes on one scenario")
    p.add_argument("--scenario", default="paper_80km_1000kg", metavar="NAME|FILE", help="scenario name or file")
    p.add_argument("--sim-duration-s", type=_finite_float, default=16000.0, help="simulated time [s]")
    p.add_argument("--rate-factor", type=_finite_float, default=1000.0, help="simulated seconds per wall second")
    p.add_argument("--out", default="out/demo", help="output folder (the bag goes in it)")
    p.add_argument("--config-dir", help="where scenarios/NAME.yaml are looked up (default: the installed ones)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=cmd_demo)

    p = sub.add_parser("bag", help="recordings: `bag reindex DIR` finishes a cut one (as ros2 bag reindex)")
    bag = p.add_subparsers(dest="bag_command", required=True, parser_class=_Parser)
    p = bag.add_parser("reindex", help="rebuild the MCAP summary and metadata.yaml of a cut recording")
    p.add_argument("dir", help="the bag folder (with its *_0.mcap)")
    p.set_defaults(handler=cmd_bag_reindex)

    p = sub.add_parser("simulate", help="nonlinear time history from a perturbed equilibrium")
    _add_model_arguments(p)
    p.add_argument("--duration-s", type=_finite_float, required=True, help="simulated time [s]")
    p.add_argument("--sample-s", type=_finite_float, default=10.0, help="sampling interval [s]")
    p.add_argument(
        "--perturb",
        action="append",
        metavar="KIND=A,B",
        help="velocity=VX,VY[,VZ] [m/s] at the subsatellite or displacement=DX,DY[,DZ] [m] (linear along the "
        "tether; Z along the orbit normal, 3-D model only); default velocity=0,0.1",
    )
    p.add_argument(
        "--integrator",
        choices=(AUTO, *INTEGRATORS),
        default=AUTO,
        help=f"time stepper; {AUTO} (default): {STIFF_INTEGRATOR} at rtol {AUTO_OPTIONS[STIFF_INTEGRATOR]['rtol']:g} "
        "for Kelvin-Voigt damping and reeled runs (the damped top of the spectrum and the reel's transport make "
        f"them stiff), else rk4 where its stable step takes at most {MAX_EXPLICIT_STEPS_PER_ORBIT:.0e} steps per "
        f"orbit, {STIFF_INTEGRATOR} where it does not",
    )
    p.add_argument(
        "--reel",
        metavar="LAW",
        help="reel the tether at the Shuttle: " + "; ".join(REEL_SPECS.values())
        + f"; rates up to the deployer's {DEFAULT_MAX_REEL_RATE_M_S:g} m/s; {AUTO} integrates it with "
        f"{STIFF_INTEGRATOR}",
    )
    p.add_argument("--out", help="write the time history (.csv or .npz)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=cmd_simulate)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    try:
        status = int(args.handler(args))
        sys.stdout.flush()  # here, where a closed pipe is caught, not at exit
        return status
    except CliError as error:
        print(f"tether: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:  # `tether eigen ... | head`: stop quietly, what is left unread goes nowhere
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except (KeyboardInterrupt, SystemError) as error:
        # Ctrl-C; inside a compiled loop it surfaces as numba's SystemError caused by the interrupt
        if isinstance(error, SystemError) and not isinstance(error.__cause__, KeyboardInterrupt):
            raise
        print("tether: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
