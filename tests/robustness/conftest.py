"""Fixtures of the robustness tests: child processes, an in-process graph, tallies reported as measured numbers."""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterator

import pytest

from ..ros.harness import Graph
from .support import Process, Tally


@pytest.fixture
def processes() -> Iterator[Callable[..., Process]]:
    """start(package, name, *ros_args) -> Process; whatever still runs at the end gets SIGINT, then SIGKILL."""
    started: list[Process] = []

    def start(package: str, name: str, *ros_args: str) -> Process:
        started.append(Process(package, name, *ros_args))
        return started[-1]

    yield start
    for process in reversed(started):
        process.stop(signal.SIGINT, timeout_s=10.0)


@pytest.fixture
def graph() -> Iterator[Graph]:
    g = Graph()
    yield g
    g.close()


@pytest.fixture
def tally(report) -> Iterator[Callable[[str], Tally]]:
    """tally(what) -> a Tally, reported through `report` when the test ends (also when it fails)."""
    made: list[Tally] = []

    def make(what: str) -> Tally:
        made.append(Tally(what))
        return made[-1]

    yield make
    for t in made:
        report(t.line())
