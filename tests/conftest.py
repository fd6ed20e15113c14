"""Shared fixtures.  `report` collects measured numbers, printed in a summary section at the end."""

from __future__ import annotations

from collections.abc import Callable

import pytest

_REPORTED: list[str] = []


@pytest.fixture
def report(request: pytest.FixtureRequest) -> Callable[[str], None]:
    def add(line: str) -> None:
        _REPORTED.append(f"{request.node.nodeid.split('::')[-1]}: {line}")

    return add


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    if _REPORTED:
        terminalreporter.section("measured numbers")
        for line in _REPORTED:
            terminalreporter.write_line(line)
