"""Helpers of the robustness tests: the executables as child processes, found the way `ros2 run`
finds them, and tallies of the inputs tried."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ament_index_python.packages import get_package_prefix

from ..ros.harness import wait_for

#: Longest wait for anything across processes (start-up, discovery, a first message), s.
TIMEOUT_S = 60.0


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
        return "\n".join(self.lines[-200:])

    def alive(self) -> bool:
        return self.process.poll() is None

    def wait_line(self, predicate: Callable[[str], bool], what: str, timeout_s: float = TIMEOUT_S) -> str:
        found: list[str] = []

        def seen() -> bool:
            found[:] = [line for line in list(self.lines) if predicate(line)]
            return bool(found) or not self.alive()

        wait_for(seen, timeout_s, f"{self.name}: {what}")
        assert found, f"{self.name} exited ({self.process.returncode}) before {what}:\n{self.output}"
        return found[-1]

    def wait_exit(self, timeout_s: float = TIMEOUT_S) -> int | None:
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


@dataclass
class Tally:
    """Inputs tried, rejected with a reason naming the offending key, accepted, and crashes."""

    what: str
    tried: int = 0
    rejected: int = 0
    accepted: int = 0
    crashes: int = 0
    notes: list[str] = field(default_factory=list)

    def line(self) -> str:
        extra = f"; {'; '.join(self.notes)}" if self.notes else ""
        return (
            f"{self.what}: {self.tried} inputs tried, {self.rejected} rejected with a reason naming the key, "
            f"{self.accepted} accepted, {self.crashes} crashes{extra}"
        )


def assert_names(message: str, keys: set[str] | list[str] | tuple[str, ...]) -> None:
    """The message names at least one of the keys."""
    assert any(str(k) in message for k in keys), f"{message!r} names none of {sorted(map(str, keys))}"


def alive_or_fail(process: Process) -> None:
    assert process.alive(), f"{process.name} exited with {process.process.returncode}:\n{process.output}"
