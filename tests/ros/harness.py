"""ROS 2 test harness: in-process nodes on a multi-threaded executor spun in a background thread,
and the suite's executables as child processes, found the way `ros2 run` finds them."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import rclpy
from ament_index_python.packages import get_package_prefix
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node

#: Longest wait for anything across processes (start-up, discovery, a first message), s.
PROCESS_TIMEOUT_S = 60.0


class Graph:
    """A private rclpy context with an executor thread; `wait_for` polls a condition with a timeout."""

    def __init__(self) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.executor = MultiThreadedExecutor(num_threads=4, context=self.context)
        self.nodes: list[Node] = []
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._running = True
        self._thread.start()

    def _spin(self) -> None:
        while self._running and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def add(self, node: Node) -> Node:
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name: str) -> Node:
        return self.add(rclpy.create_node(name, context=self.context))

    def close(self) -> None:
        self._running = False
        self._thread.join(timeout=5)
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        rclpy.shutdown(context=self.context)


def wait_for(condition: Callable[[], bool], timeout_s: float = 10.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.02)


def call(node: Node, client, request, timeout_s: float = 30.0):
    """A service call from a node spun by the harness's executor."""
    wait_for(client.service_is_ready, timeout_s, f"service {client.srv_name}")
    future = client.call_async(request)
    wait_for(future.done, timeout_s, f"answer from {client.srv_name}")
    return future.result()


def executable(package: str, name: str) -> Path:
    path = Path(get_package_prefix(package)) / "lib" / package / name
    assert path.is_file() and os.access(path, os.X_OK), path
    return path


class Process:
    """One executable of the suite as a child process; its output lines are collected by a thread."""

    def __init__(self, package: str, name: str, *ros_args: str) -> None:
        self.name = name
        env = {**os.environ, "PYTHONUNBUFFERED": "1", "RCUTILS_LOGGING_BUFFERED_STREAM": "0"}
        command = [sys.executable, str(executable(package, name)), "--ros-args", *ros_args]
        self.process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.lines.append(line.rstrip("\n"))

    @property
    def output(self) -> str:
        return "\n".join(self.lines)

    @property
    def tail(self) -> str:
        """The last lines of the output, for failure messages."""
        return "\n".join(self.lines[-200:])

    def alive(self) -> bool:
        return self.process.poll() is None

    def wait_line(self, predicate: Callable[[str], bool], what: str, timeout_s: float = PROCESS_TIMEOUT_S) -> str:
        found: list[str] = []

        def seen() -> bool:
            found[:] = [line for line in list(self.lines) if predicate(line)]
            return bool(found) or not self.alive()

        wait_for(seen, timeout_s, f"{self.name}: {what}")
        assert found, f"{self.name} exited ({self.process.returncode}) before {what}:\n{self.tail}"
        return found[-1]

    def wait_exit(self, timeout_s: float = PROCESS_TIMEOUT_S) -> int | None:
        """The exit status once it exits by itself; None (and SIGKILLed) if it is still running after timeout_s."""
        try:
            code: int | None = self.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(timeout=timeout_s)
            code = None
        self._reader.join(timeout=timeout_s)
        return code

    def stop(self, how: signal.Signals = signal.SIGINT, timeout_s: float = 15.0) -> int:
        """Signal it and wait for the exit (SIGKILL after timeout_s); the exit status."""
        if self.alive():
            self.process.send_signal(how)
        try:
            code = self.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.process.kill()
            code = self.process.wait(timeout=timeout_s)
        self._reader.join(timeout=timeout_s)
        return code
