"""An in-process sim under a node name of its own with a client beside it, for the reel and deploy tests: the
client follows the states and the sim's own /rosout lines and publishes reel commands, each returned once the
sim acknowledged it."""

from __future__ import annotations

import itertools
import time

from rcl_interfaces.msg import Log
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from tether_msgs.msg import ReelCommand, TetherState
from tether_msgs_py import conversions, names
from tether_msgs_py.qos import REEL_COMMAND_QOS, STREAM_QOS
from tether_sim.nodes.sim import DISCOVERY_SETTLE_S, SimNode
from tether_sim.testing import wait_for

#: As rosout publishes (transient local, depth 1000): a line logged before discovery matched still arrives.
ROSOUT_QOS = QoSProfile(depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
#: 10 km / 1000 kg at rest in its equilibrium (no kick), planar, N = 10: the hanging tension is 43.3 N.
BASE = {"rate_factor": 200.0, "publish_rate_hz": 20.0, "nodes": 10, "planar": True, "length_m": 10000.0,
        "subsatellite_mass_kg": 1000.0, "tip_velocity_m_s": [0.0, 0.0]}  # fmt: skip
TIMEOUT_S = 120.0  # wall time for a few hundred simulated seconds on a loaded machine
_SIMS = itertools.count()


def stamp(msg) -> float:
    return conversions.from_time(msg.header.stamp)


class ReelSim:
    """The sim of BASE with `overrides`, and a client node that holds its states and its log lines."""

    def __init__(self, graph, client: str, **overrides) -> None:
        values = {**BASE, **overrides}
        # a node name of its own: rosout publishes a process's logs by logger name, so a sim of an earlier test
        # in this process that is still alive would otherwise carry this one's lines
        self.name = f"tether_sim_{next(_SIMS)}"
        self.sim = graph.add(SimNode(
            context=graph.context, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()],
            cli_args=["--ros-args", "-r", f"__node:={self.name}"],
        ))  # fmt: skip
        self.node = graph.node(f"{client}_{len(graph.nodes)}")
        self.states: list[TetherState] = []
        self.logs: list[str] = []
        self.node.create_subscription(TetherState, names.STATE_TOPIC, self.states.append, STREAM_QOS)
        self.node.create_subscription(
            Log, "/rosout", lambda m: self.logs.append(m.msg) if m.name == self.name else None, ROSOUT_QOS
        )
        self.publisher = self.node.create_publisher(ReelCommand, names.REEL_COMMAND_TOPIC, REEL_COMMAND_QOS)
        wait_for(lambda: self.states and self.publisher.get_subscription_count() > 0, what="the sim")
        time.sleep(DISCOVERY_SETTLE_S)  # discovery is per side: the sim may not know this publisher yet

    def command(self, command: ReelCommand) -> float:
        """Publishes the command, delivered (acknowledged: the topic is reliable); the simulated time of the
        last state before it."""
        t = stamp(self.states[-1])
        self.publisher.publish(command)
        assert self.publisher.wait_for_all_acked(Duration(seconds=TIMEOUT_S)), "the command was not acknowledged"
        return t

    def applied(self, mode: int, after_s: float) -> float:
        """The simulated time of the first state after `after_s` in `mode`: the sim took the command no later.
        Delivery takes wall time, which at a high rate factor is many simulated seconds on a loaded machine, so
        a test times what the command does from here, not from when it was sent."""
        def first() -> float | None:
            return next((stamp(s) for s in self.states if stamp(s) > after_s and s.reel_mode == mode), None)

        wait_for(lambda: first() is not None, what=f"a state in mode {mode} after {after_s:g} s", timeout_s=TIMEOUT_S)
        return first()

    def until(self, t_s: float) -> list[TetherState]:
        wait_for(lambda: stamp(self.states[-1]) >= t_s, what=f"the state at t = {t_s:g} s", timeout_s=TIMEOUT_S)
        return list(self.states)

    def log(self, text: str) -> str:
        wait_for(lambda: any(text in line for line in self.logs), timeout_s=TIMEOUT_S, what=f"a log line with {text!r}")
        return next(line for line in self.logs if text in line)
