"""`ros2 run tether_analysis analysis`: on-line spectra of the tether state and the stability service.

Subscribes to the state and the latched configuration, keeps streaming spectra of y_l, x_l, z_l (out of
the orbit plane) and the Shuttle tension and publishes them at spectrum_rate_hz.  Any message the types
allow is either taken or refused (tether_analysis.core.state_spectra: sizes, node count, finite values
in range, stamps), refusals counted by reason on /diagnostics at 1 Hz with the last reason.
QueryStability is answered by the eigenanalysis of the live configuration or the requested overrides;
the live configuration is analysed at the current length (the unstretched length of the latest state
taken, while a deployment changes it; a length override wins), and the answer says which length it analysed
(cached per model and mode count: pacing, integrator and perturbation do not change the answer): a
cached query at once, one to compute through a queue of at most MAX_PENDING_QUERIES analyses on one
thread (an identical query joins the one queued; beyond the bound the answer is "busy" with the reason;
an analysis is dropped when no client of the service is left to take it), awaited without holding an
executor thread, so queries never stall the spectra.  A bad query answers success = false with the
reason.

Outputs are stamped on the simulated time of the latest state while a sim runs (the node's clock
before any state arrived) and carry that state's frame id; the spectra are published at
spectrum_rate_hz of wall time, whatever use_sim_time says.  The parameters are bounded (each bound
says why), fixed at start-up, and an unknown one stops the start naming it.
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from tether_msgs.msg import Spectrum, StabilityReport, TetherConfig, TetherState
from tether_msgs.srv import QueryStability
from tether_msgs_py import conversions, names
from tether_msgs_py.qos import LATCHED_QOS, STREAM_QOS
from tether_sim.config import MODEL_VARIANTS, ConfigError, RunConfig
from tether_sim.core import EquilibriumError, TetherModel
from tether_sim.nodes import params, serving
from tether_sim.nodes.signals import StopRequest

from ..core.spectrum import NotReadyError
from ..core.stability import analyse, analyse_auto, stability_summary
from ..core.state_spectra import SIGNALS, StateSpectra

#: variant name -> the option keys it overrides in the queried configuration
VARIANTS = {name: variant.flags for name, variant in MODEL_VARIANTS.items()}
DEFAULT_MODES = 10
MAX_MODES = 200
CACHE_SIZE = 64
#: Most distinct analyses queued or running at once; a query that needs another answers "busy".
MAX_PENDING_QUERIES = 8
DIAGNOSTICS_PERIOD_S = 1.0
#: Requests are taken as they come (answered from the cache, queued or refused as busy): keep them all until
#: then (the default keeps the last 10 and silently drops older requests, whose clients then wait forever).
QUERY_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE
)
#: name -> (default, description)
PARAMETERS: dict[str, tuple[float | int, str]] = {
    "sample_interval_s": (10.0, "resampling grid of the spectra [s]"),
    "window_samples": (1024, "spectrum window length [samples]; the first spectra appear once it is full"),
    "spectrum_rate_hz": (1.0, "spectrum publication rate [Hz]"),
    "max_gap_s": (3600.0, "a longer gap in simulated time restarts the spectra [s]"),
}
#: The pendular mode, the slowest of the tether (about 2.03e-3 rad/s, a period of about 3100 s, at the
#: paper's cases), needs at least two samples per period.
MAX_SAMPLE_INTERVAL_S = 1000.0
#: Grid samples one state may add (max_gap_s / sample_interval_s): more would stall the node on one message.
MAX_GAP_SAMPLES = 100_000


class AbandonedError(RuntimeError):
    """An analysis dropped before it started: no client was left to take its answer."""


class AnalysisNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("tether_analysis", **kwargs)
        params.keep_doubles(self, [name for name, (default, _) in PARAMETERS.items() if isinstance(default, float)])
        for name, (default, text) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text, read_only=True))
        params.reject_unknown(self)
        dt = float(
            params.bounded(self, "sample_interval_s", 1e-3, MAX_SAMPLE_INTERVAL_S, "the pendular period is ~3100 s")
        )
        window = int(
            params.bounded(self, "window_samples", 16, 65536, "memory and FFT time per publication", integer=True)
        )
        rate = float(params.bounded(self, "spectrum_rate_hz", 1e-3, 20.0, "a timer period from 50 ms to 1000 s"))
        max_gap = float(
            params.bounded(
                self, "max_gap_s", dt, MAX_GAP_SAMPLES * dt,
                f"from sample_interval_s to {MAX_GAP_SAMPLES} grid samples filled from one state",
            )
        )  # fmt: skip
        self.window_s = window * dt
        self.get_logger().info(
            f"the first spectra appear once {window} samples x {dt:g} s = {self.window_s:g} s of simulated time "
            "have arrived"
        )
        self.stream = StateSpectra(
            dt=dt, buffer_samples=window, zero_pad=4, max_peaks=8, peak_threshold=0.002, max_gap=max_gap
        )
        self.spectra = self.stream.spectra
        self._spectra_lock = threading.Lock()
        self.live_config: RunConfig | None = None
        #: Unstretched length of the latest state taken, m (None before one carried a length, or after the
        #: model changed): the length a live query analyses.
        self.current_length_m: float | None = None
        self.frame_id = conversions.FRAME_ID  # of the latest state
        self.configs_rejected = 0
        self.last_config_rejection = ""
        self._reported_rejections = 0  # states refused up to the last diagnostics
        self._cache: OrderedDict[tuple, dict[str, Any]] = OrderedDict()  # (model_key, modes) -> summary
        self._cache_lock = threading.Lock()
        self.cache_hits = 0  # valid queries answered from the cache
        self.cache_misses = 0  # valid queries that had to be computed

        streams = MutuallyExclusiveCallbackGroup()
        queries = ReentrantCallbackGroup()  # queries await their analysis: many in flight, none holds a thread
        self._pending: dict[tuple, Future] = {}  # (model_key, modes) -> the analysis queued or running
        self._requests: OrderedDict[tuple, tuple[RunConfig, int]] = OrderedDict()  # request -> validated query
        self._analyses = ThreadPoolExecutor(max_workers=1, thread_name_prefix="tether_analysis_query")
        self._analysing = threading.Event()  # set while an analysis computes on its thread
        self._wake = self.create_guard_condition(lambda: None, callback_group=queries)
        self.queries_busy = 0  # queries answered busy: the queue was full
        self.queries_joined = 0  # queries that awaited the identical analysis already queued
        self.queries_abandoned = 0  # analyses dropped: no client left
        self.create_subscription(TetherState, names.STATE_TOPIC, self._on_state, STREAM_QOS, callback_group=streams)
        self.create_subscription(TetherConfig, names.CONFIG_TOPIC, self._on_config, LATCHED_QOS, callback_group=streams)
        self.spectrum_pub = self.create_publisher(Spectrum, names.SPECTRUM_TOPIC, STREAM_QOS)
        self.report_pub = self.create_publisher(StabilityReport, names.STABILITY_TOPIC, LATCHED_QOS)
        # spectrum_rate_hz per wall second, whatever use_sim_time says (under the sim's clock the period would
        # shrink with the rate factor)
        steady = RosClock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / rate, self._publish_spectra, callback_group=streams, clock=steady)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS_TOPIC, STREAM_QOS)
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics, callback_group=streams, clock=steady)
        self.create_service(
            QueryStability, names.STABILITY_SERVICE, self._on_query, qos_profile=QUERY_QOS, callback_group=queries
        )

    def destroy_node(self) -> None:
        self._analyses.shutdown(wait=False, cancel_futures=True)  # the queued analyses go; a running one ends
        super().destroy_node()

    @property
    def analysing(self) -> bool:
        """True while an eigenanalysis computes (on the analysis thread)."""
        return self._analysing.is_set()

    # ------------------------------------------------------------------ streams
    @property
    def states_received(self) -> int:
        return self.stream.received

    @property
    def states_rejected(self) -> int:
        return self.stream.rejected_total

    def _on_config(self, msg: TetherConfig) -> None:
        try:
            config = RunConfig().with_values(_config_values(conversions.config_from_msg(msg)))
        except ConfigError as error:
            self.configs_rejected += 1
            self.last_config_rejection = str(error)
            self.get_logger().error(f"ignoring configuration: {error}", throttle_duration_sec=5.0)
            return
        if self.live_config is None or config.rate_factor != self.live_config.rate_factor:
            rate = config.rate_factor
            wall = f"about {self.window_s / rate:.3g} s" if rate > 0 else "as little as the sim allows"
            self.get_logger().info(
                f"the sim runs at rate factor {config.rate_factor:g}: a spectrum window of {self.window_s:g} s of "
                f"simulated time fills in {wall} of wall time"
            )
        if self.live_config is not None and config.model_key != self.live_config.model_key:
            self.current_length_m = None  # a restarted run: its states will say their length
        self.live_config = config

    def _on_state(self, msg: TetherState) -> None:
        with self._spectra_lock:
            if not self.stream.add(msg):
                self.get_logger().warning(f"rejected a state: {self.stream.last_rejection}", throttle_duration_sec=5.0)
                return
            self.frame_id = msg.header.frame_id
            length = float(msg.length_m)  # finite: checked_state took it; 0 from publishers that do not know
            if length > 0:
                self.current_length_m = length

    def _publish_spectra(self) -> None:
        with self._spectra_lock:
            for name, (unit, _) in SIGNALS.items():
                try:
                    spectrum = self.spectra[name].spectrum()
                except NotReadyError:
                    continue
                msg = conversions.spectrum_to_msg(
                    spectrum.t_end, name, unit, spectrum.omega, spectrum.amplitude,
                    [(p.omega, p.amplitude) for p in spectrum.peaks], spectrum.n_samples, spectrum.time_span,
                    self.frame_id,
                )  # fmt: skip
                if conversions.non_finite_fields(msg):  # never publish a NaN spectrum
                    self.get_logger().error(f"no {name} spectrum: non-finite values", throttle_duration_sec=5.0)
                    continue
                self.spectrum_pub.publish(msg)

    def _publish_diagnostics(self) -> None:
        """Counts of the states taken and refused (by kind, with the last reason), and of refused configurations."""
        with self._spectra_lock:
            stream = self.stream
            rejected = stream.rejected_total
            values: dict[str, Any] = {
                "states_received": stream.received,
                "states_rejected": rejected,
                "restarts": stream.restarts,
                **{f"rejected: {kind}": count for kind, count in sorted(stream.rejected.items())},
                "last_rejection": stream.last_rejection,
                "configs_rejected": self.configs_rejected,
                "last_config_rejection": self.last_config_rejection,
                "queries_pending": len(self._pending),
                "queries_busy": self.queries_busy,
                "queries_abandoned": self.queries_abandoned,
            }
            fresh = rejected - self._reported_rejections
            self._reported_rejections = rejected
        node = self.get_fully_qualified_name()
        status = DiagnosticStatus(name=f"{node}: state stream", hardware_id=node)
        if fresh:
            status.level = DiagnosticStatus.WARN
            status.message = f"{fresh} states rejected, the last: {values['last_rejection']}"
        else:
            status.level, status.message = DiagnosticStatus.OK, "running"
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = conversions.to_time(self.stamp_s())
        self.diagnostics_pub.publish(msg)

    # ------------------------------------------------------------------ stability service
    async def _on_query(
        self, request: QueryStability.Request, response: QueryStability.Response
    ) -> QueryStability.Response:
        """Checked and answered from the cache at once; an analysis to compute joins the bounded queue (or
        the identical one already in it) and is awaited without holding an executor thread."""
        start = time.perf_counter()
        try:
            # a request seen before skips even the validation (which builds the model: dear at large N)
            live = self.live_config if request.use_live_config else None
            current_length_m = self.current_length_m if request.use_live_config else None
            seen = (live, current_length_m, tuple(request.override_names), tuple(request.override_values),
                    request.reading, request.variant, request.modes)  # fmt: skip
            with self._cache_lock:
                known = self._requests.get(seen)
                busy = known is None and len(self._pending) >= MAX_PENDING_QUERIES
            if busy:
                return self._busy(response)
            config, modes = known or self.query_config(request, current_length_m)
            auto = "nodes" not in request.override_names  # N as --nodes auto chooses it
            key = (config.model_key, modes, auto)  # pacing, integrator and perturbation do not change the answer
            with self._cache_lock:
                self._requests[seen] = (config, modes)
                while len(self._requests) > 4 * CACHE_SIZE:
                    self._requests.popitem(last=False)
                cached = self._cache.get(key)
                pending = self._pending.get(key)
                computes = False
                if cached is not None:
                    self.cache_hits += 1
                    self._cache.move_to_end(key)
                elif pending is not None:
                    self.queries_joined += 1
                else:
                    if len(self._pending) >= MAX_PENDING_QUERIES:
                        return self._busy(response)
                    self.cache_misses += 1
                    computes = True
                    pending = self._pending[key] = Future()
                    self._analyses.submit(self._analyse, key, config, modes, auto, pending)
            note = "cached" if cached is not None else "computed" if computes else "joined an identical analysis"
            if cached is None:
                outcome = await pending
                if isinstance(outcome, Exception):
                    raise outcome
                cached = outcome
        except AbandonedError as error:
            response.success, response.message = False, str(error)
            return response
        except EquilibriumError as error:  # the fields to look at: the requested changes
            changed = [*request.override_names, *(k for k in ("reading", "variant") if getattr(request, k))]
            fields = ", ".join(changed) or ("use_live_config" if request.use_live_config else "defaults")
            if current_length_m is not None and "length_m" not in request.override_names:
                fields += f" at the current length l = {current_length_m / 1e3:.3f} km"
            response.success, response.message = False, f"{fields}: {error}"
            return response
        except (ConfigError, ValueError, np.linalg.LinAlgError) as error:
            response.success, response.message = False, str(error)
            return response
        report = conversions.report_to_msg(
            self.stamp_s(), cached, config.to_mapping(),
            time.perf_counter() - start, self.frame_id,
        )  # fmt: skip
        first = cached["modes"][0]
        response.success = True
        length = f"at l = {config.parameters.length_m / 1e3:.3f} km ({_length_source(request, current_length_m)})"
        grid = f"N = {cached['nodes']}{', auto' if auto else ''}"
        response.message = (
            f"{cached['verdict']} ({note}) {length}, {grid}: {cached['reason']}; first mode {first['real']:+.3e} 1/s, "
            f"{first['imag']:.4e} rad/s"
        )
        response.report = report
        self.report_pub.publish(report)
        return response

    def stamp_s(self) -> float:
        """The simulated time of the latest state; the node's clock before any state arrived."""
        t = self.stream.last_time
        return t if math.isfinite(t) else self.get_clock().now().nanoseconds * 1e-9

    def _busy(self, response: QueryStability.Response) -> QueryStability.Response:
        self.queries_busy += 1
        response.success = False
        response.message = (
            f"busy: {len(self._pending)} analyses queued or running (at most {MAX_PENDING_QUERIES}); "
            "cached and identical queries are still answered, try again later"
        )
        return response

    def _analyse(self, key: tuple, config: RunConfig, modes: int, auto: bool, done: Future) -> None:
        """On the analysis thread: the summary (or the exception) into `done`, cached; skipped when no client
        of the service is left to take the answer (every one gave up).  auto: N as --nodes auto chooses it."""
        outcome: Any
        self._analysing.set()
        try:
            if self.count_clients(names.STABILITY_SERVICE) == 0:
                self.queries_abandoned += 1
                raise AbandonedError("abandoned: no client of the service is left to take the answer")
            model = TetherModel(config.parameters, config.discretization, config.options)
            outcome = stability_summary(analyse_auto(model, modes=modes) if auto else analyse(model, modes=modes))
            with self._cache_lock:
                self._cache[key] = outcome
                while len(self._cache) > CACHE_SIZE:
                    self._cache.popitem(last=False)
        except Exception as error:  # handed to every query waiting on it, which answers with the reason
            outcome = error
        finally:
            with self._cache_lock:
                self._pending.pop(key, None)
            self._analysing.clear()
        done.set_result(outcome)
        self._wake.trigger()  # the executor resumes the queries that wait on it

    def query_config(
        self, request: QueryStability.Request, current_length_m: float | None = None
    ) -> tuple[RunConfig, int]:
        """The configuration a query asks for, validated; raises ConfigError with the reason.  The live
        configuration is taken at ``current_length_m`` (the latest state's length) when given, unless the
        query overrides length_m."""
        overrides: dict[str, Any] = {}
        if request.use_live_config:
            if self.live_config is None:
                raise ConfigError("use_live_config", f"no configuration received on {names.CONFIG_TOPIC} yet")
            config = self.live_config
            if current_length_m is not None:
                overrides["length_m"] = current_length_m
        else:
            config = RunConfig()
        names_, values = list(request.override_names), list(request.override_values)
        if len(names_) != len(values):
            raise ConfigError("override_values", f"{len(values)} values for {len(names_)} names")
        for name, value in zip(names_, values, strict=True):
            if name in ("nodes", "stencil"):
                if not float(value).is_integer():
                    raise ConfigError(name, f"must be an integer, got {value!r}")
                overrides[name] = int(value)
            elif name in ("rate_factor", "publish_rate_hz") or name not in _PHYSICAL:
                shown = name if name.isidentifier() else repr(name)  # any text can come in: keep it on one line
                raise ConfigError(shown, "not a physical parameter, nodes or stencil")
            else:
                overrides[name] = float(value)
        if request.reading:
            overrides["reading"] = request.reading
        if request.variant:
            if request.variant not in VARIANTS:
                raise ConfigError("variant", f"must be one of {', '.join(VARIANTS)}, got {request.variant!r}")
            overrides.update(VARIANTS[request.variant])
        modes = int(request.modes) or DEFAULT_MODES
        if modes > MAX_MODES:
            raise ConfigError("modes", f"at most {MAX_MODES}, got {modes}")
        return config.with_values(overrides), modes


_PHYSICAL = set(RunConfig().parameters.to_dict())


def _length_source(request: QueryStability.Request, current_length_m: float | None) -> str:
    """Where the analysed length came from."""
    if "length_m" in request.override_names:
        return "the length override"
    if request.use_live_config and current_length_m is not None:
        return "the current length"
    return "the configured length" if request.use_live_config else "the default length"


def _config_values(values: dict[str, Any]) -> dict[str, Any]:
    """TetherConfig fields as RunConfig keys (the message carries no perturbation)."""
    return {k: v for k, v in values.items() if k in RunConfig().to_mapping()}


def main(args: list[str] | None = None, stop: StopRequest | None = None) -> None:
    """Entry point (`serving.serve_until_stopped`): a signal is honoured at once (exit 0), also while an
    eigenanalysis runs. ``stop``: the request the executable installed before its imports."""
    if params.wants_help(args):
        summary = __doc__.split("\n\n")[0].split(": ", 1)[1]
        print(params.usage("tether_analysis analysis", summary, {k: v[1] for k, v in PARAMETERS.items()}))
        return
    serving.serve_until_stopped("tether_analysis", AnalysisNode, args=args, stop=stop, refused=(ValueError,),
                                busy=lambda node: node.analysing)  # fmt: skip
