"""Which points a sweep computes: a grid over the parameters, random or Latin-hypercube samples from
stated ranges, or Monte Carlo draws from stated distributions.

A design is a table of parameter values, one row per point, in the parameters' user units
(SWEEP_PARAMETERS).  Grid points are in C order (the last parameter varies fastest).  Random samples
and Monte Carlo draws of point i depend only on the seed and i (blocks of BLOCK rows, each from a
generator seeded by (seed, block)), so a larger count extends a sweep without changing its points; a
Latin hypercube depends on its count and does not extend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .parameters import parameter

#: Rows drawn per generator (random samples and Monte Carlo draws).
BLOCK = 1024
#: Most points a sweep takes.
MAX_POINTS = 10_000_000
DISTRIBUTIONS = ("normal", "uniform")


@dataclass(frozen=True)
class Axis:
    """A grid axis: a parameter and its values."""

    name: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class Range:
    """A sampled parameter: from low to high, evenly or in log scale (random and Latin hypercube);
    or a distribution (Monte Carlo): normal (a = mean, b = standard deviation) or uniform (a to b)."""

    name: str
    a: float
    b: float
    scale: str = "linear"  # linear, log; or the distribution: normal, uniform

    def map_unit(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """Uniform [0, 1) samples to the range."""
        if self.scale == "log":
            return np.exp(np.log(self.a) + u * (np.log(self.b) - np.log(self.a)))
        return self.a + u * (self.b - self.a)


@dataclass(frozen=True)
class Design:
    """The points of a sweep: method grid (axes), random or lhs (ranges, count), montecarlo (ranges as
    distributions, count), with the seed of the random ones."""

    method: str
    axes: tuple[Axis, ...] = ()
    ranges: tuple[Range, ...] = ()
    count: int = 0
    seed: int = 0

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes) if self.method == "grid" else tuple(r.name for r in self.ranges)

    @property
    def shape(self) -> tuple[int, ...]:
        """The grid's shape, or (count,)."""
        return tuple(len(a.values) for a in self.axes) if self.method == "grid" else (self.count,)

    @property
    def points(self) -> int:
        return math.prod(self.shape)

    @property
    def extensible(self) -> bool:
        """Whether a larger count keeps the first points (random samples and Monte Carlo draws)."""
        return self.method in ("random", "montecarlo")

    def identity(self) -> dict[str, Any]:
        """What the points depend on (the count left out where a larger one only adds points)."""
        out: dict[str, Any] = {"method": self.method, "seed": self.seed}
        out["axes"] = [[a.name, list(a.values)] for a in self.axes]
        out["ranges"] = [[r.name, r.a, r.b, r.scale] for r in self.ranges]
        if not self.extensible:
            out["count"] = self.count
        return out

    def table(self) -> NDArray[np.float64]:
        """(points, parameters) values in the parameters' user units."""
        if self.method == "grid":
            mesh = np.meshgrid(*[np.asarray(a.values, dtype=float) for a in self.axes], indexing="ij")
            return np.stack([m.ravel() for m in mesh], axis=1) if mesh else np.zeros((1, 0))
        k = len(self.ranges)
        if self.method == "lhs":
            import scipy.stats.qmc  # here: its import costs every process a third of a second

            unit = scipy.stats.qmc.LatinHypercube(d=k, seed=np.random.default_rng(self.seed)).random(self.count)
            return np.stack([r.map_unit(unit[:, j]) for j, r in enumerate(self.ranges)], axis=1)
        blocks = []
        for b in range(-(-self.count // BLOCK)):
            rng = np.random.default_rng([self.seed, b])
            if self.method == "random":
                blocks.append(rng.random((BLOCK, k)))
            else:
                uniform, normal = rng.random((BLOCK, k)), rng.standard_normal((BLOCK, k))
                blocks.append(np.stack([
                    r.a + normal[:, j] * r.b if r.scale == "normal" else r.a + uniform[:, j] * (r.b - r.a)
                    for j, r in enumerate(self.ranges)
                ], axis=1) if k else np.zeros((BLOCK, 0)))  # fmt: skip
        unit = np.concatenate(blocks)[: self.count] if blocks else np.zeros((0, k))
        if self.method == "random":
            return np.stack([r.map_unit(unit[:, j]) for j, r in enumerate(self.ranges)], axis=1)
        return unit


def parse_axis(text: str) -> Axis:
    """NAME=A:B:K (K evenly spaced values from A to B), NAME=A:B:K:log (geometric) or NAME=V1,V2,..."""
    name, values = _named(text)
    return Axis(name, tuple(float(v) for v in axis_values(values, name)))


def axis_values(text: str, name: str) -> NDArray[np.float64]:
    """A:B:K, A:B:K:log, V1,V2,... or one value; ValueError naming `name`."""
    parts = text.split(":")
    try:
        if len(parts) == 1:
            values = np.array([float(v) for v in text.split(",")])
        elif len(parts) in (3, 4) and (len(parts) == 3 or parts[3] == "log"):
            a, b, k = float(parts[0]), float(parts[1]), float(parts[2])
            if not (math.isfinite(k) and k == int(k) and 2 <= k <= 1000):
                raise ValueError
            spacing = np.geomspace if len(parts) == 4 else np.linspace
            if len(parts) == 4 and not (a > 0 and b > 0):
                raise ValueError
            values = spacing(a, b, int(k))
        else:
            raise ValueError
    except ValueError:
        raise ValueError(f"{name}: expected A:B:K, A:B:K:log (K an integer in [2, 1000]), V1,V2,... or a number, "
                         f"got {text!r}") from None  # fmt: skip
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{name}: values must be finite, got {text!r}")
    return values


def parse_range(text: str) -> Range:
    """NAME=LOW:HIGH or NAME=LOW:HIGH:log."""
    name, spec = _named(text)
    parts = spec.split(":")
    try:
        if len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] != "log"):
            raise ValueError
        a, b = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"{name}: expected LOW:HIGH or LOW:HIGH:log, got {spec!r}") from None
    scale = "log" if len(parts) == 3 else "linear"
    if not (math.isfinite(a) and math.isfinite(b) and a < b) or (scale == "log" and a <= 0):
        raise ValueError(f"{name}: expected finite LOW < HIGH (> 0 for log), got {spec!r}")
    return Range(name, a, b, scale)


def parse_distribution(text: str) -> Range:
    """NAME=normal:MEAN:SD or NAME=uniform:LOW:HIGH."""
    name, spec = _named(text)
    parts = spec.split(":")
    try:
        if len(parts) != 3 or parts[0] not in DISTRIBUTIONS:
            raise ValueError
        a, b = float(parts[1]), float(parts[2])
    except ValueError:
        raise ValueError(f"{name}: expected normal:MEAN:SD or uniform:LOW:HIGH, got {spec!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)) or (parts[0] == "normal" and b < 0) or (
        parts[0] == "uniform" and not a <= b
    ):
        raise ValueError(f"{name}: expected SD >= 0 or LOW <= HIGH, finite, got {spec!r}")
    return Range(name, a, b, parts[0])


def _named(text: str) -> tuple[str, str]:
    name, sep, spec = text.partition("=")
    if not sep:
        raise ValueError(f"expected NAME=..., got {text!r}")
    parameter(name)
    return name, spec
