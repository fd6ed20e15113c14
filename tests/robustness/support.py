"""Helpers of the robustness tests: tallies of the inputs tried, and checks of the messages."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..ros.harness import PROCESS_TIMEOUT_S, Process

#: Longest wait for anything across processes (start-up, discovery, a first message), s.
TIMEOUT_S = PROCESS_TIMEOUT_S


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
    assert process.alive(), f"{process.name} exited with {process.process.returncode}:\n{process.tail}"
