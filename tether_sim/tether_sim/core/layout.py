"""Where each coordinate of the moving nodes sits in a state vector (eq. 24, extended out of plane).

The 3-D state holds the N - 1 moving nodes (or the subsatellite alone, for the massless tether) in
blocks of positions then velocities,

    xi = (x, y, z, u, v, w),        6(N-1) unknowns,

with z along the orbit normal (z = x cross y) and w its rate; the planar model keeps the paper's
(x, y, u, v), 4(N-1) unknowns.  Every index into a state is computed here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

PLANAR_POSITIONS = ("x", "y")
SPATIAL_POSITIONS = ("x", "y", "z")
VELOCITY_OF = {"x": "u", "y": "v", "z": "w"}
PLANAR_VELOCITIES = tuple(VELOCITY_OF[c] for c in PLANAR_POSITIONS)
SPATIAL_VELOCITIES = tuple(VELOCITY_OF[c] for c in SPATIAL_POSITIONS)
#: The coordinates in the orbit plane, and out of it (the orbit normal and its rate).
IN_PLANE = ("x", "y", "u", "v")
OUT_OF_PLANE = ("z", "w")


@dataclass(frozen=True)
class StateLayout:
    """Blocks of `nodes` components each: positions (x, y[, z]) then velocities (u, v[, w])."""

    nodes: int
    planar: bool

    @property
    def positions(self) -> tuple[str, ...]:
        return PLANAR_POSITIONS if self.planar else SPATIAL_POSITIONS

    @property
    def velocities(self) -> tuple[str, ...]:
        return PLANAR_VELOCITIES if self.planar else SPATIAL_VELOCITIES

    @property
    def names(self) -> tuple[str, ...]:
        """The blocks in state order."""
        return self.positions + self.velocities

    @property
    def dimensions(self) -> int:
        return len(self.positions)

    @property
    def size(self) -> int:
        return 2 * self.dimensions * self.nodes

    @property
    def position_slice(self) -> slice:
        return slice(0, self.dimensions * self.nodes)

    @property
    def velocity_slice(self) -> slice:
        return slice(self.dimensions * self.nodes, self.size)

    def block(self, name: str) -> slice:
        """The slice of one coordinate over the moving nodes."""
        k = self.names.index(name)
        return slice(k * self.nodes, (k + 1) * self.nodes)

    def has(self, name: str) -> bool:
        return name in self.names

    def tip(self, name: str) -> int:
        """Index of the subsatellite's (the last moving node's) component `name`."""
        return self.block(name).stop - 1

    def split(self, state: NDArray) -> tuple[NDArray, ...]:
        """The blocks of a state (or of a batch, as columns), in state order."""
        n = self.nodes
        return tuple(state[k * n : (k + 1) * n] for k in range(2 * self.dimensions))

    def indices(self, names: tuple[str, ...]) -> NDArray[np.int64]:
        """State indices of the named blocks that this layout has, in state order."""
        kept = [self.block(name) for name in self.names if name in names]
        return np.concatenate([np.arange(s.start, s.stop) for s in kept]) if kept else np.zeros(0, dtype=np.int64)

    @property
    def in_plane(self) -> NDArray[np.int64]:
        """Indices of (x, y, u, v): the planar layout's state, in its order."""
        return self.indices(IN_PLANE)

    @property
    def out_of_plane(self) -> NDArray[np.int64]:
        """Indices of (z, w); empty for the planar layout."""
        return self.indices(OUT_OF_PLANE)
