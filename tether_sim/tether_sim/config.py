"""A run's configuration as one validated value, built from flat mappings (node parameters, scenario
files, service overrides) whose keys are the field names of `tether_msgs/msg/TetherConfig`.

Validation happens here, before anything is applied: a mapping is either turned into a complete
`RunConfig` or rejected with a `ConfigError` naming the key and the reason.
"""

from __future__ import annotations

import math
import re
import reprlib
import stat
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import yaml

from .core import (
    ATMOSPHERE_MODELS,
    DAMPING_MODELS,
    INTEGRATORS,
    AtmosphereOptions,
    Discretization,
    ModelOptions,
    ParameterError,
    Perturbation,
    ReelLaw,
    TetherModel,
    TetherParameters,
)

PHYSICAL_KEYS = tuple(f.name for f in fields(TetherParameters))
#: Boolean model options; planar: the paper's planar model (false, the default: 3-D, out of plane too).
OPTION_KEYS = ("tether_aerodynamics", "subsatellite_aerodynamics", "damping", "massless_tether", "planar")
#: The inputs of the nrlmsis atmosphere (AtmosphereOptions' fields besides the model, under the same names).
NRLMSIS_KEYS = ("f107", "f107a", "ap", "time_utc", "longitude_deg")
#: Largest scenario file accepted (a scenario is a few hundred bytes).
MAX_SCENARIO_BYTES = 64 * 1024
#: Deepest nesting of mappings and lists accepted in a scenario file (a scenario needs 4).
MAX_SCENARIO_DEPTH = 32
#: Fully qualified name of the sim node, whose section a scenario file must have.
SIM_NODE = "/tether_sim"
#: The deployer's largest reel rate, m/s, by default (TSS-1 deployed at up to about 1 m/s, YES2 at tens).
DEFAULT_MAX_REEL_RATE_M_S = 10.0
#: The deployer's largest acceleration, m/s^2, by default: gentle enough that a change of rate of 1 m/s does not
#: ring the undamped longitudinal bounce slack (10 km / 1000 kg, N = 10: at 0.05 m/s^2 the reel tension falls to 2 N).
DEFAULT_MAX_REEL_ACCELERATION_M_S2 = 0.01
#: The deployer's largest tension, N, by default (beyond the paper's tether's breaking load, 826 N, which the
#: guards hold).
DEFAULT_MAX_REEL_TENSION_N = 1000.0
#: Viscous damping of the reel's tension servo under a tension command, N s/m: the reel (inertia 50 kg) holds
#: value + B l-dot against the tether, which damps the reel's bounce on the undamped tether; measured at 10 km /
#: 1000 kg (N = 10), a command 1.7 N above the hanging tension is held within 2 % over 300 s.
REEL_SERVO_DAMPING_N_S_M = 2.0
#: The reel specifications `RunConfig.with_reel` reads, and the numbers each takes.
REEL_SPECS = {
    "rate": "rate=V (m/s, negative retrieves)",
    "exponential": "exponential=K (1/s, l-dot/l)",
    "to": "to=L_KM,RATE_M_S (smooth profile to a target length)",
    "tension": "tension=T_N,K_L,K_D,L_KM (tension control toward a length)",
}


class ConfigError(ValueError):
    """A configuration value was rejected; `key` names it."""

    def __init__(self, key: str, reason: str) -> None:
        super().__init__(f"{key}: {reason}")
        self.key = key
        self.reason = reason


@dataclass(frozen=True)
class RunConfig:
    """Everything a simulation runs with."""

    parameters: TetherParameters = field(default_factory=TetherParameters)
    discretization: Discretization = field(default_factory=Discretization)
    options: ModelOptions = field(default_factory=ModelOptions)
    integrator: str = "rk4"
    rate_factor: float = 1.0  # simulated seconds per wall second; 0: as fast as possible
    publish_rate_hz: float = 10.0
    #: (along x, along y, along z); given with 2 components, z is 0.  The planar model takes no z.
    tip_velocity_m_s: tuple[float, float, float] = (0.0, 0.1, 0.0)
    tip_displacement_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scenario: str = ""
    #: None: a fixed length; else the reel law (core.reel), validated by `with_reel`.
    reel: ReelLaw | None = None
    #: The deployer's rate limit, m/s: a law asking for more is refused, tension control is held within it.
    max_reel_rate_m_s: float = DEFAULT_MAX_REEL_RATE_M_S
    #: The deployer's acceleration limit, m/s^2 (the rate follower of reel commands and the brake).
    max_reel_acceleration_m_s2: float = DEFAULT_MAX_REEL_ACCELERATION_M_S2
    #: The deployer's tension limits, N (tension commands are held within them).
    min_reel_tension_n: float = 0.0
    max_reel_tension_n: float = DEFAULT_MAX_REEL_TENSION_N
    #: True: the brake holds the length whatever the reel commands say.
    reel_brake: bool = False
    #: A rate or tension command older than this (simulated s) falls back to hold; 0: never stale.
    reel_command_timeout_s: float = 0.0

    @property
    def perturbation(self) -> Perturbation:
        return Perturbation(tip_velocity_m_s=self.tip_velocity_m_s, tip_displacement_m=self.tip_displacement_m)

    @property
    def model_key(self) -> tuple[TetherParameters, Discretization, ModelOptions]:
        """What the model, its equilibrium and its spectrum depend on, hashable: the parameters, the
        discretization and the options (not the integrator, pacing, perturbation or scenario name)."""
        return (self.parameters, self.discretization, self.options)

    def to_mapping(self) -> dict[str, Any]:
        """Flat mapping with the TetherConfig field names (stencil 0 = global)."""
        d = self.discretization
        out: dict[str, Any] = {"scenario": self.scenario, **self.parameters.to_dict()}
        out.update(nodes=d.nodes, stencil=0 if d.stencil is None else d.stencil, distribution=d.distribution)
        out["reading"] = self.options.reading
        out.update({k: getattr(self.options, k) for k in OPTION_KEYS})
        out["damping_model"] = self.options.damping_model
        atmosphere = self.options.atmosphere
        out["atmosphere"] = atmosphere.model
        out.update({k: getattr(atmosphere, k) for k in NRLMSIS_KEYS})
        out.update(integrator=self.integrator, rate_factor=self.rate_factor, publish_rate_hz=self.publish_rate_hz)
        out.update(tip_velocity_m_s=list(self.tip_velocity_m_s), tip_displacement_m=list(self.tip_displacement_m))
        return out

    def with_values(self, values: Mapping[str, Any]) -> RunConfig:
        """A validated copy with the given keys changed; unknown keys and bad values raise ConfigError."""
        # a file's keys need not be plain names, nor strings: quote the others, bounded, on one line
        unknown = sorted(_key(k) for k in set(values) - set(CONFIG_KEYS))
        if unknown:
            raise ConfigError(unknown[0], f"unknown key (known: {', '.join(CONFIG_KEYS)})")
        physical = {k: _number(k, v) for k, v in values.items() if k in PHYSICAL_KEYS}
        parameters = checked_parameters(self.parameters, physical)
        d = self.discretization
        nodes = _integer("nodes", values.get("nodes", d.nodes))
        stencil = _integer("stencil", values.get("stencil", 0 if d.stencil is None else d.stencil))
        distribution = _choice("distribution", values.get("distribution", d.distribution), ("chebyshev", "uniform"))
        try:
            discretization = Discretization(nodes, None if stencil == 0 else stencil, distribution)  # type: ignore[arg-type]
        except ValueError as error:
            key = str(error).split(":")[0]
            raise ConfigError(key, str(error).split(": ", 1)[-1]) from None
        reading = _choice("reading", values.get("reading", self.options.reading), ("paper", "consistent"))
        damping = values.get("damping_model", self.options.damping_model)
        damping_model = _choice("damping_model", damping, DAMPING_MODELS)
        flags = {k: _boolean(k, values.get(k, getattr(self.options, k))) for k in OPTION_KEYS}
        atmosphere = checked_atmosphere(self.options.atmosphere, values)
        options = ModelOptions(reading=reading, damping_model=damping_model, atmosphere=atmosphere, **flags)  # type: ignore[arg-type]
        integrator = _choice("integrator", values.get("integrator", self.integrator), INTEGRATORS)
        rate = _number("rate_factor", values.get("rate_factor", self.rate_factor))
        if rate < 0:
            raise ConfigError("rate_factor", f"must be >= 0 (0: as fast as possible), got {rate}")
        publish = _number("publish_rate_hz", values.get("publish_rate_hz", self.publish_rate_hz))
        if not 0 < publish <= 1000:
            raise ConfigError("publish_rate_hz", f"must be in (0, 1000], got {publish}")
        kicks = {
            key: _vector(key, values.get(key, getattr(self, key))) for key in ("tip_velocity_m_s", "tip_displacement_m")
        }
        for key, vector in kicks.items():
            if options.planar and vector[2] != 0.0:
                raise ConfigError(key, f"the planar model has no out-of-plane component, got z = {vector[2]}")
        config = replace(
            self,
            parameters=parameters,
            discretization=discretization,
            options=options,
            integrator=integrator,
            rate_factor=rate,
            publish_rate_hz=publish,
            scenario=_text("scenario", values.get("scenario", self.scenario)),
            **kicks,
        )
        try:  # the combination must also make a model (e.g. the consistent reading's grid)
            TetherModel(config.parameters, config.discretization, config.options)
        except ValueError as error:
            raise ConfigError("discretization", str(error).split(": ", 1)[-1]) from None
        return config


    def with_reel(self, spec: str | None, max_reel_rate_m_s: float | None = None) -> RunConfig:
        """A validated copy with the reel law of `spec` (one of REEL_SPECS' forms; None or '': a fixed
        length); bad specs, a target length outside (0, altitude) and rates beyond the deployer's limit
        raise ConfigError("reel", ...)."""
        limit = self.max_reel_rate_m_s if max_reel_rate_m_s is None else _number("max_reel_rate_m_s", max_reel_rate_m_s)
        if not (math.isfinite(limit) and limit > 0):
            raise ConfigError("max_reel_rate_m_s", f"must be finite and > 0, got {limit}")
        law = None if not spec else _reel_law(spec, self.parameters, limit)
        config = replace(self, reel=law, max_reel_rate_m_s=limit)
        if law is not None:
            config.check_reelable(law)
        return config

    def check_reelable(self, law: ReelLaw) -> None:
        """ConfigError("reel", why) when this configuration cannot run the law: etd2, or a model without its
        reeled form (the consistent reading's weak form, damping)."""
        if self.integrator == "etd2":
            raise ConfigError("reel", "the etd2 integrator freezes the fixed-length equilibrium's Jacobian; "
                                      "a reeled run needs another (rk4, dopri5, rosw3, radau)")  # fmt: skip
        try:  # the reel's model must exist: the paper's reading or the massless tether, no damping
            TetherModel(self.parameters, self.discretization, self.options, reel=law)
        except ValueError as error:
            raise ConfigError("reel", str(error).split(": ", 1)[-1]) from None

    def deployer_mapping(self) -> dict[str, Any]:
        """The deployer's parameters (DEPLOYER_KEYS), by name."""
        return {key: getattr(self, key) for key in DEPLOYER_KEYS}

    def with_deployer(self, values: Mapping[str, Any]) -> RunConfig:
        """A validated copy with the deployer's parameters (DEPLOYER_KEYS) changed; ConfigError naming the key."""
        unknown = sorted(_key(k) for k in set(values) - set(DEPLOYER_KEYS))
        if unknown:
            raise ConfigError(unknown[0], f"unknown key (known: {', '.join(DEPLOYER_KEYS)})")
        merged = {**self.deployer_mapping(), **values}
        numbers = {key: _number(key, merged[key]) for key in DEPLOYER_KEYS if key != "reel_brake"}
        for key in ("max_reel_rate_m_s", "max_reel_acceleration_m_s2"):
            if not (math.isfinite(numbers[key]) and numbers[key] > 0):
                raise ConfigError(key, f"must be finite and > 0, got {numbers[key]}")
        for key in ("min_reel_tension_n", "max_reel_tension_n", "reel_command_timeout_s"):
            if not (math.isfinite(numbers[key]) and numbers[key] >= 0):
                raise ConfigError(key, f"must be finite and >= 0, got {numbers[key]}"
                                  + (" (0: never stale)" if key == "reel_command_timeout_s" else ""))  # fmt: skip
        if not numbers["min_reel_tension_n"] < numbers["max_reel_tension_n"]:
            low, high = numbers["min_reel_tension_n"], numbers["max_reel_tension_n"]
            raise ConfigError("min_reel_tension_n", f"must be below max_reel_tension_n ({low:g} >= {high:g} N)")
        return replace(self, reel_brake=_boolean("reel_brake", merged["reel_brake"]), **numbers)

    def commanded_reel(self, mode: str, value: float = 0.0, length_m: float = 0.0, *, max_rate_m_s: float = 0.0,
                       max_acceleration_m_s2: float = 0.0, min_tension_n: float = 0.0,
                       max_tension_n: float = 0.0) -> ReelLaw:  # fmt: skip
        """The reel law of a reel command (mode "rate", "tension" or "hold"; limits of 0 take the deployer's,
        the others only narrow them; length_m the length now, l_c of the tension servo).  A rate is held
        within the rate limit; the brake (reel_brake) makes every command a hold."""
        def narrowed(given: float, configured: float) -> float:
            return min(given, configured) if given > 0 else configured

        rate_limit = narrowed(max_rate_m_s, self.max_reel_rate_m_s)
        acceleration = narrowed(max_acceleration_m_s2, self.max_reel_acceleration_m_s2)
        if self.reel_brake or mode == "hold":
            return ReelLaw("hold", acceleration_m_s2=acceleration)
        if mode == "rate":
            return ReelLaw("follow", rate_m_s=max(-rate_limit, min(rate_limit, value)), acceleration_m_s2=acceleration)
        if mode != "tension":
            raise ValueError(f"mode: unknown '{mode}' (rate, tension or hold)")
        low = max(min_tension_n, self.min_reel_tension_n)
        high = narrowed(max_tension_n, self.max_reel_tension_n)
        if not low < high:
            raise ValueError(f"min_tension_n: the command's tension limits leave nothing of the deployer's "
                             f"[{self.min_reel_tension_n:g}, {self.max_reel_tension_n:g}] N")  # fmt: skip
        return ReelLaw("tension", tension_n=value, damping_n_s_m=REEL_SERVO_DAMPING_N_S_M, target_length_m=length_m,
                       rate_m_s=rate_limit, tension_min_n=low, tension_max_n=high)  # fmt: skip


def _check_pull(parameters: TetherParameters, acceleration_m_s2: float, what: str) -> None:
    """ConfigError("reel", ...) for a payout that accelerates faster than the gravity gradient pulls the
    subsatellite out at the start, 3 omega^2 l: the tension M (3 omega^2 l - l-dd) would be negative at once (the
    tether slack from the first step, which the collocated reading cannot carry)."""
    w, length = parameters.orbit_rate_rad_s, parameters.length_m
    pull = 3.0 * w * w * length
    if acceleration_m_s2 > pull:
        shortest = acceleration_m_s2 / (3.0 * w * w)
        raise ConfigError("reel", f"{what} {acceleration_m_s2:.3g} m/s^2, but the gravity gradient pulls the "
                                  f"subsatellite out at 3 omega^2 l = {pull:.3g} m/s^2 at l = {length / 1e3:g} km: "
                                  f"the tether would go slack at once (tension M (3 omega^2 l - a) < 0); start from "
                                  f"{shortest / 1e3:.3g} km or longer")  # fmt: skip


def _reel_law(spec: str, parameters: TetherParameters, limit: float) -> ReelLaw:
    """The ReelLaw of one spec, checked against the geometry and the deployer's rate limit."""
    kind, _, text = str(spec).partition("=")
    forms = "; ".join(REEL_SPECS.values())
    if kind not in REEL_SPECS or not text:
        raise ConfigError("reel", f"unknown spec {_Shown().repr(spec)} (one of: {forms})")
    counts = {"rate": 1, "exponential": 1, "to": 2, "tension": 4}
    try:
        numbers = [float(v) for v in text.split(",")]
    except ValueError:
        numbers = []
    if len(numbers) != counts[kind] or not all(math.isfinite(v) for v in numbers):
        raise ConfigError("reel", f"expected {REEL_SPECS[kind]} with finite numbers, got {_Shown().repr(spec)}")
    altitude = parameters.altitude_m

    def length(km: float) -> float:
        if not 0 < km * 1e3 < altitude:
            raise ConfigError("reel", f"the target length {km:g} km is outside (0, altitude = {altitude / 1e3:g} km)")
        return km * 1e3

    def rate(value: float, what: str) -> float:
        if abs(value) > limit:
            raise ConfigError("reel", f"{what} {abs(value):g} m/s is beyond the deployer's limit {limit:g} m/s "
                                      "(max_reel_rate_m_s)")  # fmt: skip
        return value

    if kind == "rate":
        if numbers[0] == 0:
            raise ConfigError("reel", "rate=0 holds the length: leave --reel out for a fixed length")
        return ReelLaw("rate", rate_m_s=rate(numbers[0], "the rate"))
    if kind == "exponential":
        k = numbers[0]
        if k == 0:
            raise ConfigError("reel", "exponential=0 holds the length: leave --reel out for a fixed length")
        rate(k * parameters.length_m, "the starting rate k l0 =")
        law = ReelLaw("exponential", exponential_per_s=k, rate_m_s=limit)
        if k > 0:
            _check_pull(parameters, k * k * parameters.length_m, "the exponential law pays out at l-dd = k^2 l =")
        return law
    if kind == "to":
        target, speed = length(numbers[0]), numbers[1]
        if not speed > 0:
            raise ConfigError("reel", f"the profile's rate must be > 0 m/s, got {speed:g}")
        law = ReelLaw("to", target_length_m=target, rate_m_s=rate(speed, "the rate"))
        if target > parameters.length_m:
            _check_pull(parameters, law.acceleration_m_s2, "the profile pays out at up to")
        return law
    tension, gain, damping, target = numbers[0], numbers[1], numbers[2], length(numbers[3])
    if tension < 0 or gain < 0 or damping < 0:
        raise ConfigError("reel", f"T_N, K_L and K_D must be >= 0, got {_Shown().repr(spec)}")
    return ReelLaw("tension", tension_n=tension, gain_n_m=gain, damping_n_s_m=damping, target_length_m=target,
                   rate_m_s=limit)  # fmt: skip


CONFIG_KEYS: tuple[str, ...] = tuple(RunConfig().to_mapping())
#: The deployer's parameters (the sim node's, applied at once, no restart; not fields of TetherConfig).
DEPLOYER_KEYS: tuple[str, ...] = (
    "max_reel_rate_m_s", "max_reel_acceleration_m_s2", "min_reel_tension_n", "max_reel_tension_n", "reel_brake",
    "reel_command_timeout_s",
)  # fmt: skip
#: Keys that only change the pacing (or the name): a running simulation takes them without a restart.
PACING_KEYS = frozenset({"rate_factor", "publish_rate_hz", "scenario"})


@dataclass(frozen=True)
class ModelVariant:
    """A preset model, one of the paper's Fig. 6 cases: the option flags it sets (the others stay)."""

    fig6_case: int
    label: str  # the case as the Fig. 6 legend names it
    tether_aerodynamics: bool
    massless_tether: bool

    @property
    def flags(self) -> dict[str, bool]:
        """The option keys (of RunConfig and ModelOptions) that the variant sets."""
        return {"tether_aerodynamics": self.tether_aerodynamics, "massless_tether": self.massless_tether}

    def options(self, base: ModelOptions | None = None) -> ModelOptions:
        """`base` (default: the paper's model) with the variant's flags."""
        return replace(base or ModelOptions(), **self.flags)


#: The preset model variants, by the name `tether map --variant` and QueryStability.variant take.
MODEL_VARIANTS: dict[str, ModelVariant] = {
    # Fig. 6 case 3: drag on the tether and on the subsatellite
    "full": ModelVariant(3, "case 3: full model", tether_aerodynamics=True, massless_tether=False),
    # Fig. 6 case 2: massive tether without drag, drag on the subsatellite only
    "no_tether_drag": ModelVariant(2, "case 2: C_d = 0", tether_aerodynamics=False, massless_tether=False),
    # Fig. 6 case 1: massless straight tether (a spring), drag on the subsatellite only
    "massless": ModelVariant(1, "case 1: m = 0, C_d = 0", tether_aerodynamics=False, massless_tether=True),
}


def checked_parameters(base: TetherParameters, changes: Mapping[str, float]) -> TetherParameters:
    """`base` with the changes, validated; finite values whose derived quantities overflow or vanish
    (characteristic products, orbit rate) are refused too, naming the changed keys."""
    try:
        parameters = base.with_changes(**changes)
        products = parameters.products()
    except ParameterError as error:
        raise ConfigError(error.name, error.reason) from None
    except ArithmeticError as error:  # math's OverflowError carries (errno, text)
        reason = f"out of the model's range ({error.args[-1] if error.args else error.__class__.__name__})"
        raise ConfigError(", ".join(changes) or "parameters", reason) from None
    values = products.to_dict()
    values.pop("Pi_C")  # infinite without tether drag
    if not (all(math.isfinite(v) for v in values.values()) and products.Pi_M > 0 and products.Pi_S > 0):
        reason = "out of the model's range (a characteristic product overflows or vanishes)"
        raise ConfigError(", ".join(changes) or "parameters", reason)
    return parameters


def checked_atmosphere(base: AtmosphereOptions, values: Mapping[str, Any]) -> AtmosphereOptions:
    """`base` with the keys of `values` among "atmosphere" and NRLMSIS_KEYS, validated (ConfigError naming the
    key). The nrlmsis inputs are kept whatever the atmosphere, and take effect with nrlmsis only."""
    model = _choice("atmosphere", values.get("atmosphere", base.model), ATMOSPHERE_MODELS)
    changes = {k: (_text if k == "time_utc" else _number)(k, values[k]) for k in NRLMSIS_KEYS if k in values}
    try:
        return replace(base, model=model, **changes)
    except ValueError as error:
        key, _, reason = str(error).partition(": ")
        raise ConfigError(key, reason) from None


def section_applies(section: Any, node: str = SIM_NODE) -> bool:
    """Whether a parameter file's section name applies to the node of fully qualified name `node`, as ROS 2
    matches them: a leading '/' optional, '*' one name token, '**' any number of them (none included)."""
    if not isinstance(section, str) or not section:
        return False
    tokens = (section[1:] if section.startswith("/") else section).split("/")
    if not all(t in ("*", "**") or re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", t) for t in tokens):
        return False  # not a node name: ROS 2 refuses the file
    parts = ["(/[^/]+)*" if t == "**" else "/[^/]+" if t == "*" else f"/{t}" for t in tokens]
    return re.fullmatch("".join(parts), node) is not None


def load_scenario(path: str | Path, node: str = SIM_NODE) -> dict[str, Any]:
    """The `ros__parameters` of a scenario file (a ROS 2 parameter file for the sim node), safely parsed.

    Refused with the reason (ConfigError, key "scenario"): anything but a regular file, more than
    MAX_SCENARIO_BYTES (at most that many bytes plus one are read), text other than UTF-8 YAML, mappings or
    lists nested deeper than MAX_SCENARIO_DEPTH (checked on the event stream, before anything is built),
    and a section that does not apply to `node` (the sim would ignore it and run its defaults)."""
    path = Path(path)
    try:
        if not stat.S_ISREG(path.stat().st_mode):
            raise ConfigError("scenario", f"{path} is not a regular file")
        with path.open("rb") as stream:
            raw = stream.read(MAX_SCENARIO_BYTES + 1)
    except OSError as error:
        raise ConfigError("scenario", f"cannot read {path}: {error.strerror}") from None
    if len(raw) > MAX_SCENARIO_BYTES:
        raise ConfigError("scenario", f"{path} is larger than {MAX_SCENARIO_BYTES} bytes")
    try:
        text = raw.decode("utf-8")
        _check_depth(text, path)
        document = yaml.safe_load(text)
    except UnicodeDecodeError:
        raise ConfigError("scenario", f"{path} is not UTF-8 text") from None
    except yaml.YAMLError as error:
        raise ConfigError("scenario", f"{path} is not valid YAML ({error.__class__.__name__})") from None
    if not isinstance(document, dict) or len(document) != 1:
        raise ConfigError("scenario", f"{path}: expected one node section with ros__parameters")
    name, section = next(iter(document.items()))
    if not section_applies(name, node):
        raise ConfigError(
            "scenario", f"{path}: section {_key(name)} does not apply to the node {node} "
            f"(it would run its defaults): name it {node.rsplit('/', 1)[-1]} or /**",
        )  # fmt: skip
    if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
        raise ConfigError("scenario", f"{path}: expected a ros__parameters mapping")
    return dict(section["ros__parameters"])


def _check_depth(text: str, path: Path) -> None:
    """ConfigError when mappings or lists nest deeper than MAX_SCENARIO_DEPTH (the parser's events come
    without recursion; building the document would recurse once per level)."""
    depth = 0
    for event in yaml.parse(text, Loader=yaml.SafeLoader):
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_SCENARIO_DEPTH:
                raise ConfigError("scenario", f"{path}: nested deeper than {MAX_SCENARIO_DEPTH} levels")
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1


class _Shown(reprlib.Repr):
    """Values quoted in messages: bounded, however large or deeply shared (a YAML alias bomb) they are."""

    def __init__(self) -> None:
        super().__init__()
        self.maxlevel = 2
        self.maxtuple = self.maxlist = self.maxdict = self.maxset = 4
        self.maxstring = self.maxother = 60

    def repr_int(self, x: int, level: int) -> str:
        return super().repr_int(x, level) if x.bit_length() <= 256 else f"<an integer of {x.bit_length()} bits>"


_show = _Shown()


def _key(key: Any) -> str:
    return key if isinstance(key, str) and key.isidentifier() and len(key) <= 60 else _show.repr(key)


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(key, f"must be a number, got {_show.repr(value)}")
    try:
        number = float(value)
    except OverflowError:  # an integer beyond the float range
        number = math.inf
    if not math.isfinite(number):
        raise ConfigError(key, f"must be finite, got {_show.repr(value)}")
    return number


def _integer(key: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(key, f"must be an integer, got {_show.repr(value)}")
    if value.bit_length() > 63:
        raise ConfigError(key, f"out of range, got {_show.repr(value)}")
    return value


def _boolean(key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(key, f"must be true or false, got {_show.repr(value)}")
    return value


def _text(key: str, value: Any) -> str:
    if not isinstance(value, str):
        raise ConfigError(key, f"must be a string, got {_show.repr(value)}")
    return value


def _choice(key: str, value: Any, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ConfigError(key, f"must be one of {', '.join(allowed)}, got {_show.repr(value)}")
    return str(value)


def _vector(key: str, value: Any) -> tuple[float, float, float]:
    """[x, y] or [x, y, z] as (x, y, z) (z = 0 when omitted)."""
    if not isinstance(value, (list, tuple)) or len(value) not in (2, 3):
        raise ConfigError(key, f"must be two or three numbers [along x, along y(, along z)], got {_show.repr(value)}")
    numbers = tuple(_number(key, v) for v in value)
    return (numbers[0], numbers[1], numbers[2] if len(numbers) == 3 else 0.0)
