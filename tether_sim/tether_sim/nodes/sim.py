"""`ros2 run tether_sim sim`: the nonlinear tether model integrated live, paced by a rate factor.

Publishes the tether state, markers and the force on the Shuttle at publish_rate_hz, /clock at
clock_rate_hz (unless publish_clock is false), diagnostics at 1 Hz and its configuration latched;
serves reset and pause; applies the latest reel command of tether/reel_command at each tick (the deployer's
parameters bound it) and serves the tether/deploy action (every goal ends with its result: a failure of its
bookkeeping aborts it, never the tick).  Every configuration parameter is a field of
tether_msgs/msg/TetherConfig (plus the initial perturbation); a change is validated as a whole and applied
at once, or rejected with the reason.  A key the node does not know stops the start, naming it.

Clock.  The sim is the clock source: it paces itself on the steady clock whatever use_sim_time says
(with use_sim_time true its timers would wait for the /clock it publishes itself), and every output
is stamped with its simulated time.  That time only grows: a configuration change that restarts the
run from the equilibrium keeps it going; only the reset service takes it back to 0.  Every restart
and reset is logged and counted on /diagnostics.  A paused sim publishes nothing new (no state or
/clock stamped twice).

The work is done in ticks of at most MAX_TICK_S of wall time (shorter when the clock or the states
are published faster); a tick integrates for at most 80 % of its period (or one step, when a single
step is longer), on a stepping thread of its own, so the executor never waits for a step: a
configuration too costly for the requested rate factor runs slower, with WARN diagnostics naming the
requested and the achieved rate factors and the measured wall time of a step.  A parameter change that
rebuilds the run (model and equilibrium: seconds at N = 400) is built inside the parameter callback, so
that its answer carries the outcome (a run that cannot start is rejected with the reason), but only the
parameter services wait for it: they are the only callbacks of the node's default callback group, while
the services, timers and the old run's ticks go on on other threads of a multi-threaded executor (rclpy
parameter callbacks are synchronous, so answering after the build means a thread waits for it); a lock
makes the replacement of the run atomic for them.  SIGINT and SIGTERM exit 0 at once, whatever is being
computed.  Every field of every message is checked finite before
any is published.
"""

from __future__ import annotations

import array
import contextlib
import math
import reprlib
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

from tether_msgs.action import Deploy
from tether_msgs.msg import ReelCommand, TetherConfig, TetherState
from tether_msgs_py import conversions, names
from tether_msgs_py.qos import CLOCK_QOS, LATCHED_QOS, REEL_COMMAND_QOS, STREAM_QOS

from ..config import CONFIG_KEYS, DEPLOYER_KEYS, PACING_KEYS, ConfigError, RunConfig
from ..core import EquilibriumError, IntegrationError
from ..core.reel import ReelLaw
from ..runner import SimulationRunner
from . import params, serving

DESCRIPTIONS: dict[str, str] = {
    "scenario": "name of the scenario these parameters came from",
    "altitude_m": "Shuttle orbit altitude R_B - R_E [m]",
    "length_m": "unstretched tether length l0 [m]",
    "youngs_modulus_pa": "Young's modulus E [Pa]",
    "diameter_m": "tether diameter a [m]",
    "linear_density_kg_m": "tether mass per unstretched length m [kg/m]",
    "tether_drag_coefficient": "tether drag coefficient C_d",
    "damping_kg_s": "tether damping c [kg/s], applied by damping_model",
    "subsatellite_mass_kg": "subsatellite mass M [kg]",
    "subsatellite_drag_coefficient": "subsatellite drag coefficient C_D",
    "subsatellite_area_m2": "subsatellite reference area S [m^2]",
    "earth_radius_m": "Earth equatorial radius R_E [m]",
    "gravitational_parameter_m3_s2": "Earth gravitational parameter [m^3/s^2]",
    "earth_rotation_rate_rad_s": "Earth rotation rate Omega [rad/s]",
    "sea_level_density_kg_m3": "sea-level density rho_1 [kg/m^3]",
    "nodes": "number of nodes N",
    "stencil": "adjacent nodes per derivative L (0: all, the global polynomial)",
    "distribution": "node distribution: chebyshev or uniform",
    "reading": "outer derivative: paper (d/ds) or consistent (d/ds0)",
    "tether_aerodynamics": "drag on the tether",
    "subsatellite_aerodynamics": "drag on the subsatellite",
    "damping": "tether damping term",
    "damping_model": "damping law: kelvin_voigt (default; c l0 times the strain rate, only removes energy, "
    "safe to integrate) or paper (c times ds/dt as eq. 4 prints it, Table 3's; its unresolved modes grow)",
    "massless_tether": "massless straight tether (Fig. 6 case 1)",
    "planar": "the paper's planar model (state 4(N-1)); false (default): 3-D, with the orbit-normal z and its rate w",
    "atmosphere": "density profile: ussa1976 (US Standard Atmosphere 1976, the paper's) or nrlmsis (NRLMSIS 2.1 "
    "with the indices below)",
    "f107": "nrlmsis: daily F10.7 of the previous day [sfu], 50 to 400",
    "f107a": "nrlmsis: 81-day mean F10.7 [sfu], 50 to 400",
    "ap": "nrlmsis: daily Ap, 0 to 400",
    "time_utc": "nrlmsis: date and time of the profile, ISO 8601 UTC",
    "longitude_deg": "nrlmsis: longitude of the profile on the equator [deg], -180 to 180",
    "integrator": "time stepper: rational_rk, rk4, dopri5, rosw3, radau, bdf, rk45, dop853, etd2 (with Kelvin-Voigt "
    "damping above about 20 kg/s at N = 20 take radau: the damped modes make rk4's stable step tiny)",
    "rate_factor": "simulated seconds per wall second (0: as fast as possible)",
    "publish_rate_hz": "state, markers and wrench publication rate [Hz]",
    "tip_velocity_m_s": "initial velocity kick of the subsatellite [x, y] or [x, y, z] (z: orbit normal) [m/s]",
    "tip_displacement_m": "initial displacement of the subsatellite, linear along the tether [x, y] or [x, y, z] [m]",
}
#: The deployer's parameters (applied at once, no restart).
DEPLOYER_DESCRIPTIONS: dict[str, str] = {
    "max_reel_rate_m_s": "deployer: largest reel rate [m/s] (> 0)",
    "max_reel_acceleration_m_s2": "deployer: largest reel acceleration [m/s^2] (> 0)",
    "min_reel_tension_n": "deployer: lowest tension a tension command holds [N] (>= 0)",
    "max_reel_tension_n": "deployer: highest tension a tension command holds [N]",
    "reel_brake": "deployer: true holds the length whatever the reel commands say",
    "reel_command_timeout_s": "a rate or tension command older than this (simulated s) falls back to hold; 0: never",
}
#: The perturbation's vectors: [x, y] in the orbit plane, or [x, y, z] with z along the orbit normal.
VECTOR_KEYS = ("tip_velocity_m_s", "tip_displacement_m")
RANGES: dict[str, Any] = {
    "rate_factor": FloatingPointRange(from_value=0.0, to_value=1e6),
    "publish_rate_hz": FloatingPointRange(from_value=0.01, to_value=1000.0),
    "nodes": IntegerRange(from_value=3, to_value=400),
    "stencil": IntegerRange(from_value=0, to_value=400),
}
#: How often the stepping thread looks at its stop flag, and how long destroying the node waits for a tick, s.
STEPPING_POLL_S = 0.1
STEPPING_JOIN_S = 1.0
#: Executor threads: a parameter change building a run, the services and timers, a deploy goal waiting for its
#: end, and one to spare.
EXECUTOR_THREADS = 4
#: A deploy goal succeeds once the length is this close to its target, m.
DEPLOY_TOLERANCE_M = 0.5
#: Shortest wall time between two warnings of dropped or refused reel commands, s: a flood logs one a second.
#: (rclpy keeps a call site's throttle: each call of one site passes the same.)
REEL_WARNING_THROTTLE_S = 1.0
#: The longest the sim waits for its subscribers before it starts anyway.
START_HOLD_LIMIT_S = 30.0
#: The node's own parameters (not part of the run's configuration), fixed at start-up.
NODE_DESCRIPTIONS: dict[str, str] = {
    "frame_id": "frame of all outputs",
    "start_after_subscribers": "hold at t = 0 until the state topic has this many subscribers (at most "
    f"{START_HOLD_LIMIT_S:g} s)",
    "publish_clock": "publish the simulated time on /clock (one clock per ROS graph: false on all sims but one)",
    "clock_rate_hz": "/clock publication rate [Hz]",
}
DEFAULT_CLOCK_RATE_HZ = 100.0
CLOCK_RATE_RANGE_HZ = (1.0, 1000.0)
DIAGNOSTICS_PERIOD_S = 1.0
#: Longest tick, s: services, parameters and signals wait at most this long, whatever the rates.
MAX_TICK_S = 0.05
#: Share of a tick's period it may spend integrating; the rest is left to services and parameters.
TICK_BUDGET = 0.8
#: After the wanted subscribers match, the hold lasts this much longer: discovery is per side, and a
#: subscriber that the sim already counts may not know the sim yet and would drop the first states.
DISCOVERY_SETTLE_S = 0.5


class DeployRun:
    """One accepted tether/deploy goal: the stepping thread starts its law, follows it and ends it; the goal's
    execute callback waits for `done` and reports `outcome` ("succeed", "abort" or "cancel") with `result`."""

    def __init__(self, handle: Any, law: ReelLaw) -> None:
        self.handle, self.law = handle, law
        self.started = False
        self.start_s = math.nan
        self.peak_pitch_rad = 0.0
        self.done = threading.Event()
        self.outcome = ""
        self.result = Deploy.Result()


class SimNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("tether_sim", **kwargs)
        defaults = RunConfig().to_mapping()
        params.keep_doubles(self, [*params.float_keys(defaults), "clock_rate_hz"])
        for key in CONFIG_KEYS:
            # types are checked by RunConfig, which names the key (and takes 80000 for 80000.0)
            descriptor = ParameterDescriptor(description=DESCRIPTIONS[key], dynamic_typing=True)
            if key in RANGES:
                target = "floating_point_range" if isinstance(RANGES[key], FloatingPointRange) else "integer_range"
                setattr(descriptor, target, [RANGES[key]])
            self.declare_parameter(key, defaults[key], descriptor)
        fixed = {"read_only": True}  # fixed at start-up: rclpy refuses a set, naming the parameter
        self.declare_parameter(
            "frame_id", conversions.FRAME_ID, ParameterDescriptor(description=NODE_DESCRIPTIONS["frame_id"], **fixed)
        )
        self.declare_parameter(
            "start_after_subscribers",
            0,
            ParameterDescriptor(
                description=NODE_DESCRIPTIONS["start_after_subscribers"] + ", so that recorders started alongside "
                "miss nothing",
                integer_range=[IntegerRange(from_value=0, to_value=100)],
                **fixed,
            ),
        )
        self.declare_parameter(
            "publish_clock", True, ParameterDescriptor(description=NODE_DESCRIPTIONS["publish_clock"], **fixed)
        )
        low, high = CLOCK_RATE_RANGE_HZ
        self.declare_parameter(
            "clock_rate_hz",
            DEFAULT_CLOCK_RATE_HZ,
            ParameterDescriptor(
                description=NODE_DESCRIPTIONS["clock_rate_hz"],
                floating_point_range=[FloatingPointRange(from_value=low, to_value=high)],
                **fixed,
            ),
        )
        deployer = RunConfig().deployer_mapping()
        params.keep_doubles(self, [k for k in DEPLOYER_KEYS if k != "reel_brake"])
        for key in DEPLOYER_KEYS:
            self.declare_parameter(key, deployer[key],
                                   ParameterDescriptor(description=DEPLOYER_DESCRIPTIONS[key], dynamic_typing=True))
        params.reject_unknown(self)
        values = {key: _value(self.get_parameter(key).value) for key in CONFIG_KEYS}
        check_vectors(values)
        # start-up: a bad file stops the node with the reason
        config = RunConfig().with_values(values).with_deployer(
            {key: self.get_parameter(key).value for key in DEPLOYER_KEYS})
        self.runner = start_run(config, [k for k in CONFIG_KEYS if values[k] != defaults[k]])
        self.frame_id = str(self.get_parameter("frame_id").value)
        self.publish_clock = bool(self.get_parameter("publish_clock").value)
        self.clock_rate_hz = float(self.get_parameter("clock_rate_hz").value)  # in its range: rclpy checked it
        self._wanted_subscribers = int(self.get_parameter("start_after_subscribers").value)
        self._hold_until = time.monotonic() + START_HOLD_LIMIT_S
        self._matched_at = math.inf  # when the wanted subscribers were first all matched

        self.state_pub = self.create_publisher(TetherState, names.STATE_TOPIC, STREAM_QOS)
        self.markers_pub = self.create_publisher(MarkerArray, names.MARKERS_TOPIC, STREAM_QOS)
        self.wrench_pub = self.create_publisher(WrenchStamped, names.WRENCH_TOPIC, STREAM_QOS)
        self.clock_pub = self.create_publisher(Clock, names.CLOCK_TOPIC, CLOCK_QOS) if self.publish_clock else None
        self.config_pub = self.create_publisher(TetherConfig, names.CONFIG_TOPIC, LATCHED_QOS)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS_TOPIC, STREAM_QOS)
        # the parameter services keep the default group to themselves: a build there holds nothing else
        self._serving = MutuallyExclusiveCallbackGroup()
        self._lock = threading.RLock()  # the run's replacement against the services' and ticks' use of it
        self._advancing = threading.Lock()  # held by the stepping thread while it advances the run
        self._holding = False  # no tick advances the run: a rebuilt one is taking over
        self._building = False  # a parameter change builds a run (on an executor thread)
        self.create_service(Trigger, names.RESET_SERVICE, self._on_reset, callback_group=self._serving)
        self.create_service(SetBool, names.PAUSE_SERVICE, self._on_pause, callback_group=self._serving)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_subscription(ReelCommand, names.REEL_COMMAND_TOPIC, self._on_reel_command, REEL_COMMAND_QOS,
                                 callback_group=self._serving)  # fmt: skip
        self._received: ReelCommand | None = None  # the latest valid command, not yet applied
        self._command: ReelCommand | None = None  # the applied command (None: none since the start)
        self._command_t = math.nan  # simulated time the applied command was received at
        self._reel_dirty = False  # the deployer's parameters changed: the applied command is applied again
        self._goal: DeployRun | None = None  # the deploy goal the stepping thread runs
        self._goal_taken = False  # a goal is accepted and not yet ended: another is rejected
        self._goal_lock = threading.Lock()
        ActionServer(self, Deploy, names.DEPLOY_ACTION, execute_callback=self._execute_deploy,
                     goal_callback=self._on_deploy_goal, cancel_callback=lambda _handle: CancelResponse.ACCEPT,
                     callback_group=ReentrantCallbackGroup())  # fmt: skip

        self.reel_mode = ReelCommand.MODE_HOLD  # the applied reel command's mode (hold at a fixed length)
        self.states_published = 0
        self._slack_nodes = 0  # in the last published state
        self.clocks_published = 0
        self.ticks = 0  # ticks that advanced the run
        self.resets = 0  # reset service calls: sim time back to 0
        self.restarts = 0  # configuration changes that restarted the run (sim time goes on)
        self.last_event = ""  # the latest reset or restart, as logged
        self._last_state_t = -math.inf  # stamp of the last state and clock published
        # the stepping thread and the services both publish: each check of a stamp and its publication as one
        self._publish_lock = threading.RLock()
        self._last_clock_t = -math.inf
        self._last_tick = time.monotonic()
        self._next_state_at = self._next_clock_at = self._last_tick
        self._rate_window: list[tuple[float, float]] = []  # (wall, sim) samples for the achieved rate
        self._dropped_s = 0.0  # simulated time given up since the last diagnostics
        self._behind = False
        # ticks integrate on their own thread: no step, however long, holds the executor (services,
        # parameters, shutdown); the timer only asks for a tick, and asks coalesce while one runs
        self._tick_wanted = threading.Event()
        self._stepping = True
        self._stepping_thread = threading.Thread(target=self._stepping_loop, name="tether_sim_stepping", daemon=True)
        self._stepping_thread.start()
        # steady clock: the sim is the clock source and must not wait for the /clock it publishes
        self._steady = RosClock(clock_type=ClockType.STEADY_TIME)
        self._timer_period = self.tick_period(config)
        self._timer = self._create_tick_timer()
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics, clock=self._steady,
                          callback_group=self._serving)
        self._publish_config()
        if not self._wanted_subscribers:  # otherwise t = 0 is published when the hold ends
            self._publish_state()
            self._publish_clock()
        eq = self.runner.equilibrium.summary()
        self.get_logger().info(
            f"tether {config.parameters.length_m / 1e3:g} km, {config.parameters.subsatellite_mass_kg:g} kg: "
            f"equilibrium x_l = {eq['x_l_m']:.1f} m, y_l = {eq['y_l_m']:.1f} m; rate factor {config.rate_factor:g}"
        )
        self._note_use_sim_time(bool(self.get_parameter("use_sim_time").value))

    def tick_period(self, config: RunConfig) -> float:
        """Wall time between ticks, s: the state and clock periods, at most MAX_TICK_S."""
        clock = 1.0 / self.clock_rate_hz if self.publish_clock else math.inf
        return min(1.0 / config.publish_rate_hz, clock, MAX_TICK_S)

    def _create_tick_timer(self) -> Any:
        return self.create_timer(self._timer_period, self._tick, clock=self._steady, callback_group=self._serving)

    @property
    def sim_time_s(self) -> float:
        """The simulated time of the latest state, s (what /clock and every stamp carry)."""
        return self.runner.sim_time_s

    # ------------------------------------------------------------------ stepping and outputs
    def _tick(self) -> None:
        """The publication timer: asks the stepping thread for a tick."""
        self._tick_wanted.set()

    def _stepping_loop(self) -> None:
        while self._stepping:
            if not self._tick_wanted.wait(timeout=STEPPING_POLL_S):
                continue
            self._tick_wanted.clear()
            try:
                self._step_tick()
            except Exception as error:  # after a shutdown the publishers are gone: stop quietly
                if not self._stepping or not self.context.ok():
                    return
                self.runner.failure, self.runner.paused = f"internal error in a tick: {error!r}", True
                self.get_logger().error(f"simulation paused: {self.runner.failure}")

    def destroy_node(self) -> None:
        self._stepping = False
        self._tick_wanted.set()
        if self._stepping_thread is not threading.current_thread():
            self._stepping_thread.join(timeout=STEPPING_JOIN_S)  # a step still running is left behind (daemon)
        super().destroy_node()

    def _step_tick(self) -> None:
        now = time.monotonic()
        if self._wanted_subscribers:
            self._last_tick = now
            if self.state_pub.get_subscription_count() < self._wanted_subscribers and now < self._hold_until:
                self._matched_at = math.inf
                return
            self._matched_at = min(self._matched_at, now)
            if now < self._matched_at + DISCOVERY_SETTLE_S and now < self._hold_until:
                return
            if now >= self._hold_until:
                self.get_logger().warning(f"starting without {self._wanted_subscribers} state subscribers")
            self._wanted_subscribers = 0
            self._next_state_at = self._next_clock_at = now
            with self._lock:
                self._publish_state()  # t = 0 for everyone who waited
                self._publish_clock()
            return
        with self._advancing:  # the tick's start and what it advances change together
            wall_dt, self._last_tick = now - self._last_tick, now
            if self._holding:
                return  # a rebuilt run is about to take over from the current time
            runner = self.runner
            with self._lock:
                if runner is self.runner and not runner.paused:
                    self._apply_reel_command(runner)
                if runner is self.runner:
                    self._guard_goal(runner, lambda: self._follow_goal(runner))
            was_failed, dropped = bool(runner.failure), runner.dropped_s
            runner.advance(wall_dt, budget_s=TICK_BUDGET * self._timer_period)
            self.ticks += 1
        with self._lock:
            if runner is self.runner:  # else the run was replaced meanwhile: this tick belonged to the old one
                self._after_advance(runner, now, was_failed, dropped)

    def _after_advance(self, runner: SimulationRunner, now: float, was_failed: bool, dropped: float) -> None:
        self._dropped_s += runner.dropped_s - dropped
        if runner.failure:
            if not was_failed:
                self.get_logger().error(f"simulation paused: {runner.failure}")
                self._publish_diagnostics()
            return
        if now >= self._next_clock_at:  # each on its own schedule, kept on average, never bunched
            self._next_clock_at = _next(self._next_clock_at, now, 1.0 / self.clock_rate_hz)
            self._publish_clock()
        if now >= self._next_state_at:
            self._next_state_at = _next(self._next_state_at, now, 1.0 / runner.config.publish_rate_hz)
            self._publish_state()
        self._rate_window.append((now, self.runner.sim_time_s))
        while self._rate_window and now - self._rate_window[0][0] > 2.0:
            self._rate_window.pop(0)

    # ------------------------------------------------------------------ the reel
    def _on_reel_command(self, msg: ReelCommand) -> None:
        """A command from any node: checked (a bad one is dropped, logged with the field at most once per
        REEL_WARNING_THROTTLE_S), kept for the next tick, which applies the latest."""
        try:
            self._received = conversions.checked_reel_command(msg)
        except conversions.MessageError as error:
            self.get_logger().warning(f"reel command dropped: {error}", throttle_duration_sec=REEL_WARNING_THROTTLE_S)

    def _apply_reel_command(self, runner: SimulationRunner) -> None:
        """At the start of a tick: the latest command received becomes the reel's law (a fixed length is reeled
        from the current state on the first command that moves the reel; a configuration that cannot reel
        refuses it with the reason); an applied rate or tension command older than reel_command_timeout_s
        falls back to hold."""
        config, now = runner.config, runner.sim_time_s
        received, self._received = self._received, None
        applied, timeout = self._command, config.reel_command_timeout_s
        if received is not None:
            command = received
        elif (applied is not None and applied.mode != ReelCommand.MODE_HOLD and timeout > 0
              and now - self._command_t > timeout):  # fmt: skip
            self.get_logger().warning(
                f"reel command stale: {now - self._command_t:.3g} s old (reel_command_timeout_s = {timeout:g} s), "
                "holding the length")  # fmt: skip
            command = ReelCommand(mode=ReelCommand.MODE_HOLD, header=applied.header)
        elif self._reel_dirty and applied is not None:
            command = applied
        else:
            return
        self._reel_dirty = False
        mode = conversions.REEL_MODES[command.mode]
        if received is not None and self._goal is not None:
            reason = f"aborted: a reel command ({mode} {command.value:g}) took over the reel"
            self._guard_goal(runner, lambda: self._end_goal(runner, "abort", reason))
        try:
            law = config.commanded_reel(
                mode, command.value, runner.length_m, max_rate_m_s=command.max_rate_m_s,
                max_acceleration_m_s2=command.max_acceleration_m_s2, min_tension_n=command.min_tension_n,
                max_tension_n=command.max_tension_n)  # fmt: skip
            if runner.model.reel is not None or law.kind != "hold":  # a fixed length already holds
                config.check_reelable(law)
                runner.apply_reel(law)
        except ValueError as error:  # ConfigError among them
            self.get_logger().warning(f"reel command refused ({mode} {command.value:g}): {error}",
                                      throttle_duration_sec=REEL_WARNING_THROTTLE_S)  # fmt: skip
            return
        if received is not None:
            self._command_t = now
        self._command = command
        self.reel_mode = ReelCommand.MODE_HOLD if law.kind == "hold" else command.mode

    # ------------------------------------------------------------------ the deploy action
    def deploy_refusal(self, goal: Deploy.Goal) -> str:
        """Why a deploy goal cannot run now ('' when it can)."""
        config = self.runner.config
        altitude = config.parameters.altitude_m
        target, rate = goal.target_length_m, goal.max_rate_m_s
        if not (math.isfinite(target) and 0 < target < altitude):
            return f"target_length_m: {target:g} m is outside (0, altitude = {altitude:g} m)"
        if not (math.isfinite(rate) and 0 <= rate <= config.max_reel_rate_m_s):
            return (f"max_rate_m_s: {rate:g} m/s is not within [0, {config.max_reel_rate_m_s:g}] m/s (the deployer's "
                    "limit, max_reel_rate_m_s; 0 takes it)")  # fmt: skip
        if config.reel_brake:
            return "the brake is on (reel_brake)"
        try:
            config.check_reelable(self._deploy_law(goal))
        except ConfigError as error:
            return f"this configuration cannot reel: {error}"
        return "another deploy goal is running" if self._goal_taken else ""

    def _deploy_law(self, goal: Deploy.Goal) -> ReelLaw:
        config = self.runner.config
        rate = goal.max_rate_m_s or config.max_reel_rate_m_s
        return ReelLaw("to", target_length_m=goal.target_length_m, rate_m_s=rate,
                       acceleration_m_s2=config.max_reel_acceleration_m_s2)  # fmt: skip

    def _on_deploy_goal(self, goal: Deploy.Goal) -> GoalResponse:
        with self._goal_lock:
            reason = self.deploy_refusal(goal)
            if reason:
                self.get_logger().warning(f"deploy goal rejected: {reason}")
                return GoalResponse.REJECT
            self._goal_taken = True
            return GoalResponse.ACCEPT

    def _execute_deploy(self, handle: Any) -> Deploy.Result:
        """Hands the goal to the stepping thread and waits for its end."""
        run = DeployRun(handle, self._deploy_law(handle.request))
        with self._lock:
            self._goal = run
        try:
            while not run.done.wait(STEPPING_POLL_S):
                if not self._stepping or not self.context.ok():
                    run.outcome, run.result.message = "abort", "aborted: the sim is stopping"
                    break
            {"succeed": handle.succeed, "cancel": handle.canceled}.get(run.outcome, handle.abort)()
            return run.result
        finally:
            with self._goal_lock:
                self._goal_taken = False

    def _follow_goal(self, runner: SimulationRunner) -> None:
        """At the start of a tick: a new goal's law takes over the reel; a running goal ends when it is reached
        (then the reel holds), cancelled (hold), or the run fails or the brake comes on."""
        run = self._goal
        if run is None:
            return
        if not run.started:
            try:
                runner.config.check_reelable(run.law)
                runner.apply_reel(run.law)
            except ValueError as error:
                self._end_goal(runner, "abort", f"aborted: {error}")
                return
            run.started, run.start_s = True, runner.sim_time_s
            self._command, self._command_t, self.reel_mode = None, math.nan, ReelCommand.MODE_RATE
            self.get_logger().info(f"deploy goal: {run.law.describe()}")
            return
        if run.handle.is_cancel_requested:
            self._end_goal(runner, "cancel", f"cancelled: holding at {runner.length_m:.2f} m", hold=True)
        elif runner.failure:
            self._end_goal(runner, "abort", f"aborted: {runner.failure}")
        elif runner.config.reel_brake:
            self._end_goal(runner, "abort", "aborted: the brake came on (reel_brake)", hold=True)
        elif abs(runner.length_m - run.law.target_length_m) <= DEPLOY_TOLERANCE_M:
            self._end_goal(runner, "succeed", f"reached {runner.length_m:.2f} m", hold=True)

    def _guard_goal(self, runner: SimulationRunner, bookkeeping: Callable[[], None]) -> None:
        """The goal's bookkeeping in a tick: should it raise (a log call, a goal handle), the goal is aborted
        with the reason (the reel holds) and the tick goes on."""
        try:
            bookkeeping()
        except Exception as error:
            reason = f"internal error in the deploy goal's bookkeeping: {error!r}"
            with contextlib.suppress(Exception):  # the goal has its result even then: _end_goal releases it
                self._end_goal(runner, "abort", f"aborted: {reason}", hold=True)
            self.get_logger().error(reason)

    def _end_goal(self, runner: SimulationRunner, outcome: str, message: str, hold: bool = False) -> None:
        """The running goal (if any) ends with `outcome`; its execute callback gets the result whatever fails
        here."""
        run, self._goal = self._goal, None
        if run is None:
            return
        try:
            run.outcome = outcome
            duration = runner.sim_time_s - run.start_s if run.started else 0.0
            run.result = Deploy.Result(final_length_m=runner.length_m, duration_s=duration,
                                       peak_pitch_rad=run.peak_pitch_rad, message=message)  # fmt: skip
            if hold and not runner.failure:
                runner.apply_reel(runner.config.commanded_reel("hold"))
                self._command = ReelCommand(mode=ReelCommand.MODE_HOLD)
                self._command_t, self.reel_mode = runner.sim_time_s, ReelCommand.MODE_HOLD
            if outcome == "succeed":  # a call site per severity: rclpy refuses one that changes it
                self.get_logger().info(f"deploy goal {message}")
            else:
                self.get_logger().warning(f"deploy goal {message}")
        finally:
            run.done.set()

    def _deploy_feedback(self, snap: Any) -> None:
        run = self._goal
        if run is None or not run.started:
            return
        pitch = math.atan2(float(snap.y_m[-1]), float(snap.x_m[-1]))
        run.peak_pitch_rad = max(run.peak_pitch_rad, abs(pitch))
        run.handle.publish_feedback(Deploy.Feedback(length_m=snap.unstretched_length_m, rate_m_s=snap.reel_rate_m_s,
                                                    pitch_rad=pitch, tension_n=float(snap.tension_n[0])))  # fmt: skip

    def _publish_clock(self) -> None:
        with self._publish_lock:
            t = self.sim_time_s
            if self.clock_pub is not None and t > self._last_clock_t:  # never the same stamp twice
                self.clock_pub.publish(Clock(clock=conversions.to_time(t)))
                self._last_clock_t = t
                self.clocks_published += 1

    def _publish_state(self, restarted: bool = False) -> None:
        """Publish the current state, unless it was published already (paused, or no progress this tick);
        a restarted run's first state is new even when the old run's last one had the same stamp."""
        with self._publish_lock:
            self._publish_state_once(restarted)

    def _publish_state_once(self, restarted: bool) -> None:
        snap = self.runner.snapshot()
        t = snap.sim_time_s
        if t < self._last_state_t or (t == self._last_state_t and not restarted):
            return
        arrays = {
            "s0": snap.s0_m, "x": snap.x_m, "y": snap.y_m, "u": snap.u_m_s, "v": snap.v_m_s,
            "z": snap.z_m, "w": snap.w_m_s, "tension": snap.tension_n, "strain": snap.strain,
        }  # fmt: skip
        try:  # every field of every message is checked before any is published: all go out, or none
            messages = {
                names.STATE_TOPIC: (self.state_pub, conversions.state_to_msg(
                    t, {**arrays, "slack": snap.slack}, snap.jacobi_integral_j, snap.step_count, self.frame_id,
                    length_m=snap.unstretched_length_m, reel_rate_m_s=snap.reel_rate_m_s,
                    reel_tension_n=snap.tension_n[0], reel_mode=self.reel_mode)),
                names.MARKERS_TOPIC: (self.markers_pub, conversions.tether_markers(
                    t, snap.x_m, snap.y_m, snap.tension_n, self.frame_id, snap.z_m)),
                names.WRENCH_TOPIC: (self.wrench_pub, conversions.shuttle_wrench(
                    t, snap.x_m, snap.y_m, snap.tension_n[0], self.frame_id, snap.z_m)),
            }  # fmt: skip
            bad = [f"{topic} {field}" for topic, (_, msg) in messages.items()
                   for field in conversions.non_finite_fields(msg)]  # fmt: skip
            if bad:  # a finite state can still overflow in what is derived from it
                raise ValueError(f"non-finite {', '.join(bad[:4])}{' ...' if len(bad) > 4 else ''}")
        except (ValueError, ArithmeticError) as error:
            self.runner.failure = f"{error} at t = {t:.6g} s (the run diverged)"
            self.runner.paused = True
            self.get_logger().error(f"simulation paused: {self.runner.failure}")
            self._publish_diagnostics()
            return
        self._slack_nodes = int(np.count_nonzero(snap.slack))
        for publisher, msg in messages.values():
            publisher.publish(msg)
        self._last_state_t = t
        self.states_published += 1
        self._guard_goal(self.runner, lambda: self._deploy_feedback(snap))

    def _publish_config(self) -> None:
        self.config_pub.publish(conversions.config_to_msg(self.runner.config.to_mapping()))

    def achieved_rate_factor(self) -> float:
        if len(self._rate_window) < 2:
            return math.nan
        (w0, s0), (w1, s1) = self._rate_window[0], self._rate_window[-1]
        return (s1 - s0) / (w1 - w0) if w1 > w0 else math.nan

    def _publish_diagnostics(self) -> None:
        runner = self.runner
        requested, achieved = runner.config.rate_factor, self.achieved_rate_factor()
        behind = self._dropped_s > 0 and not runner.paused
        self._dropped_s = 0.0
        name = self.get_fully_qualified_name()
        status = DiagnosticStatus(name=f"{name}: simulation", hardware_id=name)
        if runner.failure:
            status.level, status.message = DiagnosticStatus.ERROR, runner.failure
        elif runner.paused:
            status.level, status.message = DiagnosticStatus.WARN, "paused"
        elif behind:
            status.level = DiagnosticStatus.WARN
            measured = f"{achieved:.3g}" if math.isfinite(achieved) else "not yet measured"
            budget_s = TICK_BUDGET / runner.config.publish_rate_hz
            cause = (
                f"one {runner.config.integrator} step takes {runner.step_wall_s:.3g} s, beyond the tick budget of "
                f"{budget_s:.3g} s" if runner.step_wall_s > budget_s else
                f"{runner.config.integrator} needs more steps per tick than {TICK_BUDGET:.0%} of its period allows"
            )  # fmt: skip
            status.message = f"behind: rate factor {requested:g} requested, {measured} achieved ({cause})"
        else:
            slack = f", {self._slack_nodes} of {runner.model.s0.size} nodes slack" if self._slack_nodes else ""
            status.level, status.message = DiagnosticStatus.OK, f"running{slack}"
        if behind and not self._behind:
            self.get_logger().warning(f"cannot keep the pace, simulated time lags: {status.message}")
        elif self._behind and not behind and not runner.paused:
            self.get_logger().info(f"keeping rate factor {requested:g} again")
        self._behind = behind
        values = {
            "sim_time_s": runner.sim_time_s,
            "achieved_rate_factor": achieved,
            "rate_factor": requested,
            "lag_s": runner.lag_s,
            "dropped_sim_time_s": runner.dropped_s,
            "steps": runner.stepper.nsteps,
            "step_wall_s": runner.step_wall_s,
            "rhs_evaluations": runner.stepper.nfev,
            "jacobi_drift": runner.jacobi_drift(),
            "slack_nodes": self._slack_nodes,
            "states_published": self.states_published,
            "clocks_published": self.clocks_published,
            "publish_clock": self.publish_clock,
            "integrator": runner.config.integrator,
            "resets": self.resets,
            "restarts": self.restarts,
            "last_reset_or_restart": self.last_event or "none",
            "reel_length_m": runner.length_m,
            "reel_rate_m_s": runner.reel_rate_m_s,
            "reel_tension_n": runner.reel_tension_n,
            "reel_mode": conversions.REEL_MODES[self.reel_mode],
            "reel_command_age_s": runner.sim_time_s - self._command_t if self._command is not None else "none",
        }
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = conversions.to_time(runner.sim_time_s)  # sim time, as every output of the sim
        self.diagnostics_pub.publish(msg)

    def _event(self, text: str) -> None:
        """A reset or restart: logged, and on /diagnostics at once."""
        self.last_event = text
        self.get_logger().warning(text)
        self._publish_diagnostics()

    def _note_use_sim_time(self, enabled: bool) -> None:
        if enabled:
            self.get_logger().info(
                "use_sim_time is true: the sim is the clock source; it paces on the steady clock and stamps "
                "every output with its own simulated time, as it does with use_sim_time false"
            )

    # ------------------------------------------------------------------ parameters and services
    def _on_set_parameters(self, parameters: Sequence[Parameter]) -> SetParametersResult:
        """Validate and build, then replace the run under the lock.  The old run goes on meanwhile (its
        ticks, pause and reset are served on other threads); sets come one at a time (one callback group)."""
        changes = {p.name: _value(p.value) for p in parameters if p.name in CONFIG_KEYS}  # the node's own: read-only
        deployer = {p.name: p.value for p in parameters if p.name in DEPLOYER_KEYS}
        built = None
        try:
            check_vectors(changes)
            config = self.runner.config.with_values(changes).with_deployer(deployer)
            old_values = self.runner.config.to_mapping()
            restart = sorted(k for k in changes if k not in PACING_KEYS and changes[k] != old_values[k])
            if restart:  # built completely before it replaces the running one
                self._building = True
                built = start_run(config, changes, start_time_s=self.runner.sim_time_s)
                # the old run stops where it is (after the step under way), the new one goes on from there
                with self._advancing:
                    self._holding = True
                if built.sim_time_s != self.runner.sim_time_s:
                    built.reset(self.runner.sim_time_s)
            with self._lock:
                return self._apply(parameters, config, restart, built)
        except ConfigError as error:
            return SetParametersResult(successful=False, reason=str(error))
        finally:
            self._holding = self._building = False

    def _apply(
        self, parameters: Sequence[Parameter], config: RunConfig, restart: list[str], built: SimulationRunner | None
    ) -> SetParametersResult:
        old = runner = self.runner
        if built is not None:
            runner = built
            if runner.sim_time_s != old.sim_time_s:  # a reset came meanwhile: sim time goes on from there
                runner.reset(old.sim_time_s)
            runner.paused = old.paused and not old.failure  # a paused sim stays paused
        runner.config = config
        self.runner = runner
        if built is not None:  # the restarted run has a fixed length again, at rest: hold until commanded
            self._end_goal(runner, "abort", "aborted: the run restarted (a configuration parameter changed)")
            self._command, self._command_t, self.reel_mode = None, math.nan, ReelCommand.MODE_HOLD
        elif any(p.name in DEPLOYER_KEYS for p in parameters):
            self._reel_dirty = True  # the applied command again, within the new limits (or the brake)
        period = self.tick_period(config)
        if period != self._timer_period:
            self._timer.cancel()
            self.destroy_timer(self._timer)
            self._timer_period = period
            self._timer = self._create_tick_timer()
        now = time.monotonic()
        self._next_state_at = min(self._next_state_at, now + 1.0 / config.publish_rate_hz)
        self._rate_window.clear()
        self._last_tick = now
        self._publish_config()
        if restart:
            self.restarts += 1
            self._event(
                f"{', '.join(restart)} changed: the run restarts from the equilibrium plus the configured "
                f"perturbation at t = {runner.sim_time_s:.6g} s (sim time goes on)"
            )
            self._publish_state(restarted=True)
        for p in parameters:
            if p.name == "use_sim_time":
                self._note_use_sim_time(bool(p.value))
        return SetParametersResult(successful=True)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            return self._reset(response)

    def _reset(self, response: Trigger.Response) -> Trigger.Response:
        before = self.runner.sim_time_s
        self.runner.reset(0.0)
        self._end_goal(self.runner, "abort", "aborted: the run was reset")
        self._command, self._command_t, self.reel_mode = None, math.nan, ReelCommand.MODE_HOLD
        self.resets += 1
        self._rate_window.clear()
        self._last_tick = time.monotonic()
        self._last_state_t = self._last_clock_t = -math.inf  # time goes back: the next stamps are lower
        self._event(f"reset: back to the equilibrium plus the configured perturbation at t = 0 s (from {before:.6g} s)")
        self._publish_state()
        self._publish_clock()
        response.success, response.message = True, "reset to the equilibrium plus the configured perturbation"
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        with self._lock:
            return self._pause(request, response)

    def _pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        if self.runner.failure and not request.data:
            response.success, response.message = False, f"cannot resume after a failure ({self.runner.failure}); reset"
            return response
        self.runner.paused = bool(request.data)
        self._last_tick = time.monotonic()
        if request.data:  # /clock stops at the paused time, the time of the last state
            self._publish_state()
            self._publish_clock()
        response.success, response.message = True, "paused" if request.data else "running"
        return response


def _next(due: float, now: float, period: float) -> float:
    """The next due time of a schedule with this period: one period on, or half a period from now when late."""
    return max(due + period, now + 0.5 * period)


def check_vectors(values: Mapping[str, Any]) -> None:
    """ConfigError naming the key when a perturbation vector among `values` has not 2 or 3 components; the
    vectors go on to RunConfig as given (the 2-component form is the in-plane one)."""
    for key in VECTOR_KEYS:
        value = values.get(key, (0.0, 0.0))
        if not isinstance(value, list | tuple) or len(value) not in (2, 3):
            shown = reprlib.repr(value)
            raise ConfigError(key, f"must be 2 or 3 numbers, [x, y] or [x, y, z] (z: orbit normal), got {shown}")


def _value(value: Any) -> Any:
    """A parameter value as RunConfig takes it (arrays set over the parameter services come as array.array)."""
    return list(value) if isinstance(value, array.array) else value


def start_run(config: RunConfig, keys: Iterable[str], start_time_s: float = 0.0) -> SimulationRunner:
    """The run of a configuration from start_time_s; ConfigError naming the keys when it cannot start (no
    equilibrium, or an initial state the integrator cannot take)."""
    try:
        return SimulationRunner(config, start_time_s)
    except (EquilibriumError, IntegrationError, ArithmeticError, ValueError, np.linalg.LinAlgError) as error:
        raise ConfigError(", ".join(keys) or "configuration", f"the run cannot start: {error}") from None


def main(args: list[str] | None = None) -> None:
    """Entry point (`serving.serve_until_stopped`): a signal is honoured at once (exit 0) whatever is being
    computed (a run of N = 400 being built, a step longer than a tick)."""
    if params.wants_help(args):
        summary = __doc__.split("\n\n")[0].split(": ", 1)[1]
        print(params.usage("tether_sim sim", summary, {**DESCRIPTIONS, **DEPLOYER_DESCRIPTIONS, **NODE_DESCRIPTIONS}))
        return
    serving.serve_until_stopped(
        "tether_sim", SimNode, args=args, threads=EXECUTOR_THREADS,
        refused=(ConfigError, params.UnknownParameterError), busy=_computing,
    )  # fmt: skip


def _computing(node: SimNode) -> bool:
    """A tick or a rebuild still running on the node's own threads."""
    stepping = getattr(node, "_stepping_thread", None)
    return (stepping is not None and stepping.is_alive()) or getattr(node, "_building", False)


