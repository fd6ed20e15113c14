"""numpy and mappings <-> tethersim messages (the sensor_msgs_py pattern: plain data in, messages out).

Mappings use the field names of tether_msgs/msg/TetherConfig, which are also the names of the node
parameters and of the scenario files.
"""

from __future__ import annotations

import array
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, WrenchStamped
from numpy.typing import ArrayLike, NDArray
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from tether_msgs.msg import ReelCommand, Spectrum, StabilityReport, TetherConfig, TetherState

from . import display

#: Frame of every tethersim message: the rotating orbital frame, x down the local vertical,
#: y opposite to the orbital velocity, z = x cross y along the orbit normal, origin at the Shuttle.
FRAME_ID = "tether_orbit"

_STATE_ARRAYS = ("s0", "x", "y", "u", "v", "tension", "strain")
#: The out-of-plane arrays of a state (m, m/s): one entry per node, or both empty (a planar state).
OUT_OF_PLANE = ("z", "w")
#: Most nodes a tether state carries (the largest grid of the model, TetherConfig.nodes <= 400).
MAX_STATE_NODES = 400
#: Largest magnitude of a state value (m, m/s, N, 1): beyond any tether, yet small enough that a
#: spectrum's sums of squares over a window stay finite.
MAX_STATE_MAGNITUDE = 1e15
#: The ReelCommand modes, by name.
REEL_MODES = {
    ReelCommand.MODE_RATE: "rate", ReelCommand.MODE_TENSION: "tension", ReelCommand.MODE_HOLD: "hold",
}  # fmt: skip
#: The reel's scalars of a state (m, m/s, N).
REEL_STATE_FIELDS = ("length_m", "reel_rate_m_s", "reel_tension_n")
#: The limits of a ReelCommand (0: the receiver's configured limit).
REEL_COMMAND_LIMITS = ("max_rate_m_s", "max_acceleration_m_s2", "min_tension_n", "max_tension_n")
#: Fields of the published messages that may be NaN by contract (TetherState: no exact integral).
NAN_ALLOWED = frozenset({"jacobi_integral"})


class MessageError(ValueError):
    """A message its type allows but the contract refuses; `field` names what is wrong, `kind` sorts the
    reasons for counting (array sizes, nodes, non-finite, out of range, stamp)."""

    def __init__(self, field: str, kind: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.kind = kind


def to_time(seconds: float) -> Time:
    nanoseconds = round(seconds * 1e9)
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def from_time(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def header(seconds: float, frame_id: str = FRAME_ID) -> Header:
    return Header(stamp=to_time(seconds), frame_id=frame_id)


def state_to_msg(
    sim_time_s: float,
    arrays: Mapping[str, ArrayLike],
    jacobi_integral: float = math.nan,
    step_count: int = 0,
    frame_id: str = FRAME_ID,
    *,
    length_m: float | None = None,
    reel_rate_m_s: float = 0.0,
    reel_tension_n: float | None = None,
    reel_mode: int = ReelCommand.MODE_HOLD,
) -> TetherState:
    """arrays: s0, x, y (m), u, v (m/s), tension (N), strain, one entry per node; optionally z (m) and w
    (m/s), both or neither (left empty when absent: a planar state), and slack (booleans per node; left
    empty when absent).  The reel's fields default to a fixed length: length_m the last node's s0,
    reel_rate_m_s 0, reel_tension_n the tension at node 1, reel_mode MODE_HOLD."""
    msg = TetherState(header=header(sim_time_s, frame_id), jacobi_integral=float(jacobi_integral))
    msg.step_count = int(step_count)
    given = [key for key in OUT_OF_PLANE if key in arrays]
    if given and len(given) != len(OUT_OF_PLANE):
        raise ValueError(f"state arrays: z and w go together, got only {given[0]}")
    present = [*_STATE_ARRAYS, *given, *(["slack"] if "slack" in arrays else [])]
    sizes = {np.size(arrays[k]) for k in present}
    if len(sizes) != 1:
        raise ValueError(f"state arrays: every array needs one entry per node, got sizes {sorted(sizes)}")
    for key in (*_STATE_ARRAYS, *given):
        setattr(msg, key, np.asarray(arrays[key], dtype=np.float64))
    if "slack" in arrays:
        msg.slack = [bool(b) for b in np.asarray(arrays["slack"], dtype=bool)]
    if reel_mode not in REEL_MODES:
        raise ValueError(f"reel_mode: {reel_mode} is not a ReelCommand MODE_* ({sorted(REEL_MODES)})")
    msg.length_m = float(msg.s0[-1]) if length_m is None else float(length_m)
    msg.reel_rate_m_s = float(reel_rate_m_s)
    msg.reel_tension_n = float(msg.tension[0]) if reel_tension_n is None else float(reel_tension_n)
    msg.reel_mode = int(reel_mode)
    return msg


def state_from_msg(msg: TetherState) -> dict[str, NDArray[Any]]:
    """The arrays of state_to_msg; z and w as zeros per node when the publisher left both empty (a planar
    state), otherwise as they came; slack as booleans (empty when the publisher left it out)."""
    out: dict[str, NDArray[Any]] = {key: np.asarray(getattr(msg, key), dtype=np.float64) for key in _STATE_ARRAYS}
    planar = all(len(getattr(msg, key)) == 0 for key in OUT_OF_PLANE)
    for key in OUT_OF_PLANE:
        out[key] = np.zeros(out["x"].size) if planar else np.asarray(getattr(msg, key), dtype=np.float64)
    out["slack"] = np.asarray(msg.slack, dtype=bool)
    return out


def checked_stamp(stamp: Time) -> float:
    """The stamp in seconds; MessageError when nanosec is not below 1e9 (the type allows up to 2^32 - 1)."""
    if not 0 <= stamp.nanosec < 1_000_000_000:
        raise MessageError("header.stamp", "stamp", f"nanosec must be below 1e9, got {stamp.nanosec}")
    return from_time(stamp)


def checked_state(msg: TetherState) -> tuple[float, dict[str, NDArray[np.float64]]]:
    """The stamp (s) and the arrays of a state, or MessageError naming the field: every array one entry per
    node (slack: one per node or none; z and w: both one per node, or both empty, which reads as zeros,
    the planar state), 2 to MAX_STATE_NODES nodes, every value finite and within MAX_STATE_MAGNITUDE.
    Sizes are checked before any array is converted, so a huge message costs no more than its length."""
    t = checked_stamp(msg.header.stamp)
    sizes = {key: len(getattr(msg, key)) for key in _STATE_ARRAYS}
    n = sizes["x"]
    if not 2 <= n <= MAX_STATE_NODES:
        raise MessageError("x", "nodes", f"{n} nodes, a state has 2 to {MAX_STATE_NODES}")
    for key, size in sizes.items():
        if size != n:
            raise MessageError(key, "array sizes", f"{size} entries, x has {n} (one entry per node)")
    if len(msg.slack) not in (0, n):
        raise MessageError("slack", "array sizes", f"{len(msg.slack)} entries, x has {n} (one per node, or none)")
    z_size, w_size = (len(getattr(msg, key)) for key in OUT_OF_PLANE)
    for key, size in zip(OUT_OF_PLANE, (z_size, w_size), strict=True):
        if size not in (0, n):
            raise MessageError(key, "array sizes", f"{size} entries, x has {n} (one per node, or none)")
    if z_size != w_size:
        raise MessageError("w" if z_size else "z", "array sizes", f"z has {z_size} entries and w {w_size} "
                           "(both one per node, or both empty: a planar state)")  # fmt: skip
    arrays = state_from_msg(msg)
    for key in (*_STATE_ARRAYS, *OUT_OF_PLANE):
        values = arrays[key]
        if not np.all(np.isfinite(values)):
            raise MessageError(key, "non-finite", f"non-finite value at node {int(np.argmin(np.isfinite(values)))}")
        if np.max(np.abs(values)) > MAX_STATE_MAGNITUDE:
            raise MessageError(key, "out of range", f"a value beyond +-{MAX_STATE_MAGNITUDE:g}")
    for key in REEL_STATE_FIELDS:
        _check_scalar(key, getattr(msg, key))
    if msg.reel_mode not in REEL_MODES:
        reason = f"{msg.reel_mode} is not a ReelCommand MODE_* {sorted(REEL_MODES)}"
        raise MessageError("reel_mode", "out of range", reason)
    return t, arrays


def _check_scalar(key: str, value: float) -> None:
    if not math.isfinite(value):
        raise MessageError(key, "non-finite", f"non-finite value {value}")
    if abs(value) > MAX_STATE_MAGNITUDE:
        raise MessageError(key, "out of range", f"a value beyond +-{MAX_STATE_MAGNITUDE:g}")


def checked_reel_command(msg: ReelCommand) -> ReelCommand:
    """The command as it came, or MessageError naming the field: a known mode, the stamp's nanosec below
    1e9, value and limits finite (within MAX_STATE_MAGNITUDE), limits >= 0, min_tension_n <= max_tension_n
    where both are given (0: the receiver's limit), a tension command's value >= 0."""
    checked_stamp(msg.header.stamp)
    if msg.mode not in REEL_MODES:
        raise MessageError("mode", "out of range", f"{msg.mode} is not a ReelCommand MODE_* {sorted(REEL_MODES)}")
    _check_scalar("value", msg.value)
    for key in REEL_COMMAND_LIMITS:
        value = getattr(msg, key)
        _check_scalar(key, value)
        if value < 0:
            raise MessageError(key, "out of range", f"must be >= 0 (0: the receiver's limit), got {value:g}")
    if msg.mode == ReelCommand.MODE_TENSION and msg.value < 0:
        raise MessageError("value", "out of range", f"a tether cannot push: tension must be >= 0 N, got {msg.value:g}")
    if msg.min_tension_n and msg.max_tension_n and msg.min_tension_n > msg.max_tension_n:
        raise MessageError("min_tension_n", "out of range",
                           f"{msg.min_tension_n:g} N is above max_tension_n {msg.max_tension_n:g} N")  # fmt: skip
    return msg


def non_finite_fields(msg: Any, prefix: str = "") -> list[str]:
    """The float fields of a message (nested messages and arrays included) that are NaN or infinite, by
    dotted name, except those NAN_ALLOWED says may be NaN."""
    found: list[str] = []
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        path = f"{prefix}{name}"
        if hasattr(value, "get_fields_and_field_types"):
            found += non_finite_fields(value, f"{path}.")
        elif isinstance(value, float):
            if not math.isfinite(value) and not (name in NAN_ALLOWED and math.isnan(value)):
                found.append(path)
        elif isinstance(value, (list, tuple)) and value and hasattr(value[0], "get_fields_and_field_types"):
            for k, item in enumerate(value):
                found += non_finite_fields(item, f"{path}[{k}].")
        elif isinstance(value, np.ndarray | array.array) and np.asarray(value).dtype.kind == "f":
            if not np.all(np.isfinite(np.asarray(value))):
                found.append(path)
    return found


def config_to_msg(values: Mapping[str, Any]) -> TetherConfig:
    """A TetherConfig from a mapping that holds (at least) every field of the message."""
    msg = TetherConfig()
    for name in msg.get_fields_and_field_types():
        setattr(msg, name, values[name])
    return msg


def config_from_msg(msg: TetherConfig) -> dict[str, Any]:
    return {name: getattr(msg, name) for name in msg.get_fields_and_field_types()}


def spectrum_to_msg(
    sim_time_s: float,
    signal: str,
    unit: str,
    frequencies_rad_s: ArrayLike,
    amplitudes: ArrayLike,
    peaks: Sequence[tuple[float, float]],
    samples: int,
    window_s: float,
    frame_id: str = FRAME_ID,
) -> Spectrum:
    return Spectrum(
        header=header(sim_time_s, frame_id),
        signal=signal,
        unit=unit,
        frequencies_rad_s=np.asarray(frequencies_rad_s, dtype=np.float64),
        amplitudes=np.asarray(amplitudes, dtype=np.float64),
        peak_frequencies_rad_s=[float(f) for f, _ in peaks],
        peak_amplitudes=[float(a) for _, a in peaks],
        samples=int(samples),
        window_s=float(window_s),
    )


def report_to_msg(
    stamp_s: float,
    summary: Mapping[str, Any],
    config: Mapping[str, Any],
    compute_time_s: float,
    frame_id: str = FRAME_ID,
) -> StabilityReport:
    """summary: the `tether eigen --json` object (verdict, reason, nodes, modes with "real" (1/s), "imag"
    (rad/s), "kind", "plane" ("in" when absent: a planar analysis) and "resolved", equilibrium,
    max_real_unresolved_1_s)."""
    modes = summary["modes"]
    equilibrium = summary["equilibrium"]
    verdict = str(summary["verdict"])
    return StabilityReport(
        header=header(stamp_s, frame_id),
        stable=verdict == "stable",
        verdict=VERDICT_CODES[verdict],
        reason=str(summary["reason"]),
        nodes=int(summary["nodes"]),
        real_1_s=[float(m["real"]) for m in modes],
        imag_rad_s=[float(m["imag"]) for m in modes],
        kinds=[str(m["kind"]) for m in modes],
        planes=[str(m.get("plane", "in")) for m in modes],
        resolved=[bool(m["resolved"]) for m in modes],
        max_real_unresolved_1_s=float(summary["max_real_unresolved_1_s"]),
        x_l_m=float(equilibrium["x_l_m"]),
        y_l_m=float(equilibrium["y_l_m"]),
        tension_shuttle_n=float(equilibrium["tension_shuttle_N"]),
        tension_subsatellite_n=float(equilibrium["tension_subsatellite_N"]),
        config=config_to_msg(config),
        compute_time_s=float(compute_time_s),
    )


#: StabilityReport's VERDICT_* constant of each verdict.
VERDICT_CODES = {
    "stable": StabilityReport.VERDICT_STABLE,
    "unstable": StabilityReport.VERDICT_UNSTABLE,
    "unresolved": StabilityReport.VERDICT_UNRESOLVED,
}


def report_verdict(msg: StabilityReport) -> str:
    """The verdict of a report as `tether eigen --json` names it; ValueError for a code no version defines."""
    for name, code in VERDICT_CODES.items():
        if msg.verdict == code:
            return name
    raise ValueError(f"verdict: unknown code {msg.verdict}")


def report_modes(msg: StabilityReport) -> list[dict[str, Any]]:
    """The modes of report_to_msg, as `tether eigen --json` lists them."""
    fields = zip(msg.real_1_s, msg.imag_rad_s, msg.kinds, msg.planes, msg.resolved, strict=True)
    return [{"real": r, "imag": i, "kind": k, "plane": p, "resolved": bool(v)} for r, i, k, p, v in fields]


def tether_markers(
    sim_time_s: float,
    x: ArrayLike,
    y: ArrayLike,
    tension: ArrayLike,
    frame_id: str = FRAME_ID,
    z: ArrayLike | None = None,
) -> MarkerArray:
    """Line strip through the nodes coloured by tension, and a sphere for the subsatellite, drawn as the
    Foxglove scene draws them (tether_msgs_py.display): points (x, y, z) in the orbital frame (z None or
    empty: zeros), the line's pose rotating them so that the tether hangs down the screen, the sphere at
    the rotated tip."""
    head = header(sim_time_s, frame_id)
    points = display.node_points(x, y, z)
    qx, qy, qz, qw = display.DISPLAY_ROTATION
    line = Marker(header=head, ns="tether", id=0, type=Marker.LINE_STRIP, action=Marker.ADD)
    line.pose.orientation.x, line.pose.orientation.y, line.pose.orientation.z, line.pose.orientation.w = qx, qy, qz, qw
    line.scale.x = 200.0  # line width, m (visible at a scale of 100 km)
    line.points = [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in points]
    line.colors = [ColorRGBA(r=r, g=g, b=b, a=a) for r, g, b, a in display.colormap(tension)]
    sphere = Marker(header=head, ns="subsatellite", id=1, type=Marker.SPHERE, action=Marker.ADD)
    px, py, pz = display.display_point(*(float(c) for c in points[-1]))
    sphere.pose.position = Point(x=px, y=py, z=pz)
    sphere.pose.orientation.w = 1.0
    sphere.scale.x = sphere.scale.y = sphere.scale.z = 1500.0
    r, g, b, a = display.SUBSATELLITE_COLOR
    sphere.color = ColorRGBA(r=r, g=g, b=b, a=a)
    return MarkerArray(markers=[line, sphere])


def shuttle_wrench(
    sim_time_s: float,
    x: ArrayLike,
    y: ArrayLike,
    tension_shuttle_n: float,
    frame_id: str = FRAME_ID,
    z: ArrayLike | None = None,
) -> WrenchStamped:
    """The tether's pull on the Shuttle: the tension at the attachment along the first segment (in 3-D; z
    None or empty: zeros), or, where nodes coincide with the first one (a segment of zero length),
    towards the first node that does not. ValueError when every node lies on the first: the tether then
    has no direction."""
    points = display.node_points(x, y, z)
    with np.errstate(over="ignore"):  # an overflow is refused below
        offsets = points[1:] - points[0]
        lengths = np.hypot(np.hypot(offsets[:, 0], offsets[:, 1]), offsets[:, 2])
    apart = np.flatnonzero(lengths > 0)
    if not apart.size:
        raise ValueError("x, y, z: every node lies on the Shuttle's, the tether force has no direction")
    k = int(apart[0]) + 1
    if not math.isfinite(lengths[k - 1]):
        raise ValueError("x, y, z: the first segment's length overflows")
    direction = offsets[k - 1] / lengths[k - 1]
    msg = WrenchStamped(header=header(sim_time_s, frame_id))
    msg.wrench.force.x = float(tension_shuttle_n * direction[0])
    msg.wrench.force.y = float(tension_shuttle_n * direction[1])
    msg.wrench.force.z = float(tension_shuttle_n * direction[2])
    return msg
