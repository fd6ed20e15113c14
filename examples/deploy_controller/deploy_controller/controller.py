"""`deploy_controller`: deploys or retrieves the tether to a target length by reel commands.

An ordinary rclpy node, written against the generated types of tether_msgs only.  On every TetherState it
publishes a ReelCommand: MODE_RATE with the rate V = clip((l_c - l) / tau, -V_max, V_max) from the reported
unstretched length l (a proportional law of the form T = K_l (l - l_c) + K_d l-dot turned into a rate:
the reel follows V within the deployer's acceleration limit), until |l - l_c| <= tolerance_m; then it logs
"target reached" once and commands MODE_HOLD from then on.

Parameters: target_length_m (l_c, m, > 0, required), max_rate_m_s (V_max, m/s, > 0), time_constant_s (tau,
s, > 0; tau >= V_max / a keeps the approach within the deployer's acceleration a), tolerance_m (m, > 0).
"""

from __future__ import annotations

import math
import signal
import sys
import threading

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from tether_msgs.msg import ReelCommand, TetherState

#: The sim's state stream and the reel commands (reliable, volatile).
STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)  # fmt: skip
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)  # fmt: skip
DEFAULTS = {"target_length_m": 0.0, "max_rate_m_s": 0.5, "time_constant_s": 60.0, "tolerance_m": 1.0}


class DeployController(Node):
    def __init__(self) -> None:
        super().__init__("deploy_controller")
        values = {name: float(self.declare_parameter(name, default).value) for name, default in DEFAULTS.items()}
        for name, value in values.items():
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: must be finite and > 0, got {value:g}")
        self.target_m = values["target_length_m"]
        self.max_rate_m_s = values["max_rate_m_s"]
        self.time_constant_s = values["time_constant_s"]
        self.tolerance_m = values["tolerance_m"]
        self.reached = False
        self.commands = self.create_publisher(ReelCommand, "tether/reel_command", COMMAND_QOS)
        self.create_subscription(TetherState, "tether/state", self.on_state, STATE_QOS)
        self.get_logger().info(f"deploying to {self.target_m:g} m at <= {self.max_rate_m_s:g} m/s")

    def rate_command(self, length_m: float) -> float:
        """V = clip((l_c - l) / tau, -V_max, V_max), m/s."""
        return max(-self.max_rate_m_s, min(self.max_rate_m_s, (self.target_m - length_m) / self.time_constant_s))

    def on_state(self, state: TetherState) -> None:
        error = self.target_m - state.length_m
        if not self.reached and abs(error) <= self.tolerance_m:
            self.reached = True
            t = state.header.stamp.sec + state.header.stamp.nanosec * 1e-9
            self.get_logger().info(f"target reached: length {state.length_m:.2f} m at t = {t:.1f} s")
        command = ReelCommand(header=state.header, max_rate_m_s=self.max_rate_m_s)
        if self.reached:
            command.mode = ReelCommand.MODE_HOLD
        else:
            command.mode, command.value = ReelCommand.MODE_RATE, self.rate_command(state.length_m)
        self.commands.publish(command)


#: Longest wait for work before the spin loop looks at the stop request again.
SPIN_TIMEOUT_S = 0.1


def main(args: list[str] | None = None) -> None:
    # SIGINT and SIGTERM stop the spin loop, which then shuts rclpy down: rclpy's own handler shuts the
    # context down under a spinning executor, which can then fail to take a message (a RuntimeError
    # instead of a clean exit, seen on a loaded machine)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = DeployController()
    except ValueError as error:
        print(f"deploy_controller: error: {error}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        raise SystemExit(2) from None
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
    finally:
        executor.shutdown(timeout_sec=0.0)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
