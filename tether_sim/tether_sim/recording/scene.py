"""The tether as a foxglove.SceneUpdate (protobuf) for Foxglove's 3D panel; no ROS imports.

One entity per update, ``id`` "tether", in the state's frame: a line strip through the nodes
coloured per vertex by tension (viridis, from the lowest to the highest tension of that instant)
and a sphere for the subsatellite.

Axes. The points are the nodes' (x, y, 0) in metres in the orbital frame (x down the local
vertical, y opposite to the orbital velocity). Foxglove's 3D panel has z up, so every primitive
carries the orientation :data:`DISPLAY_ROTATION`, which maps x (down) to -z and y (trailing) to -x,
the orbit normal to +y: the tether hangs down the screen from the Shuttle at the origin, and a
subsatellite trailing behind the local vertical (y > 0) lies at negative x, the orbital velocity
pointing to +x. The rotation is proper (a right-handed frame stays right-handed).
"""

from __future__ import annotations

import math

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from numpy.typing import ArrayLike, NDArray

#: Rotation matrix from the orbital frame to the display axes (columns: images of x, y, z).
DISPLAY_MATRIX = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])
#: The same rotation as a unit quaternion (x, y, z, w).
DISPLAY_ROTATION = (-0.5, 0.5, 0.5, 0.5)
#: Entity id of the tether in every update.
ENTITY_ID = "tether"
#: Line width on screen, pixels (scale invariant, so the tether shows at any zoom).
LINE_THICKNESS_PX = 4.0
#: Subsatellite sphere diameter as a fraction of the tether's extent (at least 1 m).
SPHERE_FRACTION = 0.02
#: Colour of nodes whose tension is not finite.
INVALID_COLOR = (0.5, 0.5, 0.5, 1.0)
SUBSATELLITE_COLOR = (1.0, 0.8, 0.1, 1.0)

# Viridis, sampled at 0, 1/8, ..., 1 (linear interpolation in between).
_VIRIDIS = np.array(
    [
        [0.267, 0.005, 0.329], [0.279, 0.175, 0.483], [0.230, 0.322, 0.546], [0.173, 0.449, 0.558],
        [0.128, 0.567, 0.551], [0.158, 0.684, 0.502], [0.369, 0.789, 0.383], [0.678, 0.864, 0.190],
        [0.993, 0.906, 0.144],
    ]
)  # fmt: skip


def colormap(values: ArrayLike) -> NDArray[np.float64]:
    """RGBA rows (viridis) for values scaled from their finite min (dark) to max (yellow)."""
    v = np.asarray(values, dtype=np.float64)
    out = np.tile(np.asarray(INVALID_COLOR), (v.size, 1))
    finite = np.isfinite(v)
    if not finite.any():
        return out
    low, high = float(v[finite].min()), float(v[finite].max())
    f = (v[finite] - low) / (high - low) if high > low else np.zeros(int(finite.sum()))
    stops = np.linspace(0.0, 1.0, len(_VIRIDIS))
    for k in range(3):
        out[finite, k] = np.interp(f, stops, _VIRIDIS[:, k])
    return out


def _pose(position: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Pose:
    qx, qy, qz, qw = DISPLAY_ROTATION
    return Pose(
        position=Vector3(x=position[0], y=position[1], z=position[2]),
        orientation=Quaternion(x=qx, y=qy, z=qz, w=qw),
    )


def tether_scene(x: ArrayLike, y: ArrayLike, tension: ArrayLike, stamp_ns: int, frame_id: str) -> SceneUpdate:
    """The scene of one tether state: node positions x, y (m), tension (N), stamp (ns)."""
    xs = np.asarray(x, dtype=np.float64).ravel()
    ys = np.asarray(y, dtype=np.float64).ravel()
    ts = np.asarray(tension, dtype=np.float64).ravel()
    if not (xs.size == ys.size == ts.size):
        raise ValueError(f"x, y and tension need one entry per node, got {xs.size}, {ys.size}, {ts.size}")
    entity = SceneEntity(id=ENTITY_ID, frame_id=frame_id)
    entity.timestamp.FromNanoseconds(int(stamp_ns))
    if xs.size:
        line = LinePrimitive(
            type=LinePrimitive.LINE_STRIP, pose=_pose(), thickness=LINE_THICKNESS_PX, scale_invariant=True
        )
        line.points.extend(Point3(x=float(a), y=float(b), z=0.0) for a, b in zip(xs, ys, strict=True))
        line.colors.extend(Color(r=r, g=g, b=b, a=a) for r, g, b, a in colormap(ts))
        entity.lines.append(line)
        extent = float(np.hypot(xs - xs[0], ys - ys[0]).max()) if xs.size > 1 else 0.0
        diameter = max(1.0, SPHERE_FRACTION * extent) if math.isfinite(extent) else 1.0
        tip = DISPLAY_MATRIX @ np.array([xs[-1], ys[-1], 0.0])
        sphere = SpherePrimitive(pose=_pose((float(tip[0]), float(tip[1]), float(tip[2]))))
        sphere.size.x = sphere.size.y = sphere.size.z = diameter
        r, g, b, a = SUBSATELLITE_COLOR
        sphere.color.CopyFrom(Color(r=r, g=g, b=b, a=a))
        entity.spheres.append(sphere)
    return SceneUpdate(entities=[entity])
