"""numpy / mappings <-> messages, and the topic contract."""

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from tether_msgs.msg import ReelCommand, StabilityReport, TetherConfig, TetherState
from tether_msgs_py import conversions, display, names
from tether_msgs_py.topics import TOPICS
from tether_sim.config import RunConfig

STATE_KEYS = ("s0", "x", "y", "u", "v", "z", "w", "tension", "strain")


def test_state_round_trip_through_cdr():
    arrays = {k: np.linspace(0, 1, 7) * (i + 1) for i, k in enumerate(STATE_KEYS)}
    arrays["slack"] = np.array([False, False, True, True, False, False, False])
    msg = conversions.state_to_msg(1234.5, arrays, jacobi_integral=2.5, step_count=42)
    back = deserialize_message(serialize_message(msg), TetherState)
    for key, value in conversions.state_from_msg(back).items():
        np.testing.assert_array_equal(value, arrays[key])
    assert conversions.state_from_msg(back)["slack"].dtype == bool
    unknown = conversions.state_to_msg(0.0, {k: v for k, v in arrays.items() if k != "slack"})
    assert conversions.state_from_msg(unknown)["slack"].size == 0  # a publisher that does not know
    with pytest.raises(ValueError, match="one entry per node"):
        conversions.state_to_msg(0.0, {**arrays, "slack": np.zeros(3, dtype=bool)})
    assert conversions.from_time(back.header.stamp) == pytest.approx(1234.5)
    assert back.step_count == 42 and back.jacobi_integral == 2.5
    with pytest.raises(ValueError, match="one entry per node"):
        conversions.state_to_msg(0.0, {**arrays, "x": np.zeros(3)})
    with pytest.raises(ValueError, match="one entry per node"):
        conversions.state_to_msg(0.0, {**arrays, "z": np.zeros(3)})
    with pytest.raises(ValueError, match="z and w go together"):
        conversions.state_to_msg(0.0, {k: v for k, v in arrays.items() if k != "w"})


def test_a_state_without_z_and_w_is_the_planar_state():
    """A publisher that leaves z and w out (empty) sends the planar state: both read as zeros per node."""
    arrays = {k: np.linspace(1, 2, 5) * (i + 1) for i, k in enumerate(STATE_KEYS) if k not in ("z", "w")}
    msg = deserialize_message(serialize_message(conversions.state_to_msg(3.0, arrays)), TetherState)
    assert len(msg.z) == len(msg.w) == 0
    for read in (conversions.state_from_msg(msg), conversions.checked_state(msg)[1]):
        np.testing.assert_array_equal(read["z"], np.zeros(5))
        np.testing.assert_array_equal(read["w"], np.zeros(5))
        np.testing.assert_array_equal(read["x"], arrays["x"])


def _state(n: int = 6) -> TetherState:
    arrays = {k: np.linspace(1, 2, n) * (i + 1) for i, k in enumerate(STATE_KEYS)}
    return conversions.state_to_msg(1.0, arrays)


@pytest.mark.parametrize(
    ("field", "value", "kind", "reason"),
    [
        ("z", [0.0] * 5, "array sizes", "z: 5 entries, x has 6 (one per node, or none)"),
        ("w", [0.0] * 7, "array sizes", "w: 7 entries, x has 6 (one per node, or none)"),
        ("w", [], "array sizes", "w: z has 6 entries and w 0 (both one per node, or both empty"),
        ("z", [], "array sizes", "z: z has 0 entries and w 6 (both one per node, or both empty"),
        ("z", [0.0, 0.0, math.nan, 0.0, 0.0, 0.0], "non-finite", "z: non-finite value at node 2"),
        ("w", [0.0, 0.0, 0.0, 0.0, 0.0, -math.inf], "non-finite", "w: non-finite value at node 5"),
        ("z", [0.0, 0.0, 0.0, 1.7e308, 0.0, 0.0], "out of range", "z: a value beyond"),
    ],
)
def test_checked_state_checks_z_and_w_as_the_other_arrays(field, value, kind, reason):
    msg = _state()
    conversions.checked_state(msg)  # the state itself is good
    setattr(msg, field, value)
    with pytest.raises(conversions.MessageError) as error:
        conversions.checked_state(msg)
    assert error.value.kind == kind and error.value.field == field and str(error.value).startswith(reason), str(
        error.value
    )


NRLMSIS = {"atmosphere": "nrlmsis", "f107": 250.0, "f107a": 240.0, "ap": 45.0, "time_utc": "2003-10-29T06:00:00",
           "longitude_deg": -30.0}  # fmt: skip


@pytest.mark.parametrize("atmosphere", [{}, NRLMSIS], ids=["ussa1976", "nrlmsis"])
def test_config_round_trip_keeps_every_field(atmosphere):
    values = {"length_m": 40e3, "damping_kg_s": 2.0, "stencil": 5, "nodes": 30, **atmosphere}
    config = RunConfig().with_values(values)
    msg = conversions.config_to_msg(config.to_mapping())
    back = deserialize_message(serialize_message(msg), TetherConfig)
    values = conversions.config_from_msg(back)
    assert RunConfig().with_values(values) == config.with_values({"tip_velocity_m_s": [0.0, 0.1]})


@pytest.mark.parametrize("verdict", ["stable", "unstable", "unresolved"])
def test_report_carries_the_verdict_and_the_plane_and_resolution_of_every_mode(verdict):
    modes = [
        {"real": -1e-6, "imag": 2.0e-3, "kind": "pendular", "plane": "in", "resolved": True},
        {"real": -2e-6, "imag": 2.4e-3, "kind": "pendular", "plane": "out", "resolved": True},
        {"real": -3e-6, "imag": 4.1e-2, "kind": "transverse", "resolved": False},  # planar analysis: in the plane
    ]
    summary = {
        "verdict": verdict, "reason": "why", "nodes": 21, "modes": modes, "max_real_unresolved_1_s": -3e-6,
        "equilibrium": {"x_l_m": 79e3, "y_l_m": 1.2e3, "tension_shuttle_N": 420.0, "tension_subsatellite_N": 380.0},
    }  # fmt: skip
    msg = conversions.report_to_msg(5.0, summary, RunConfig().to_mapping(), 0.01)
    back = deserialize_message(serialize_message(msg), StabilityReport)
    assert list(back.planes) == ["in", "out", "in"]
    assert conversions.report_modes(back) == [{**modes[0]}, {**modes[1]}, {**modes[2], "plane": "in"}]
    assert conversions.report_verdict(back) == verdict and back.stable == (verdict == "stable")
    assert (back.reason, back.nodes, back.max_real_unresolved_1_s) == ("why", 21, -3e-6)
    assert back.verdict == getattr(StabilityReport, f"VERDICT_{verdict.upper()}")


def test_markers_and_wrench():
    x, y, tension = np.array([0.0, 40e3, 80e3]), np.array([0.0, 500.0, 1800.0]), np.array([420.0, 380.0, 340.0])
    markers = conversions.tether_markers(1.0, x, y, tension)
    line, sphere = markers.markers
    assert len(line.points) == 3 and len(line.colors) == 3
    assert (line.colors[0].r, line.colors[0].g) == pytest.approx((0.993, 0.906))  # highest tension: yellow
    assert (line.colors[-1].r, line.colors[-1].b) == pytest.approx((0.267, 0.329))  # lowest: dark violet
    # the tip hangs below the Shuttle (-z on screen) and trails behind (-x)
    p = sphere.pose.position
    assert (p.x, p.y, p.z) == (-1800.0, 0.0, -80e3)
    wrench = conversions.shuttle_wrench(1.0, x, y, tension[0])
    assert np.hypot(wrench.wrench.force.x, wrench.wrench.force.y) == pytest.approx(420.0)
    assert wrench.wrench.force.x > 0 and wrench.wrench.force.y > 0 and wrench.wrench.force.z == 0.0
    # out of the orbit plane: the pull along the 3-D first segment; z = 0 is the planar answer, bit for bit
    z = np.array([0.0, 3e3, 5e3])
    tilted = conversions.shuttle_wrench(1.0, x, y, tension[0], z=z).wrench.force
    segment = np.array([x[1], y[1], z[1]])
    np.testing.assert_allclose([tilted.x, tilted.y, tilted.z], 420.0 * segment / np.linalg.norm(segment), rtol=1e-15)
    flat = conversions.shuttle_wrench(1.0, x, y, tension[0], z=np.zeros(3)).wrench.force
    assert (flat.x, flat.y, flat.z) == (wrench.wrench.force.x, wrench.wrench.force.y, 0.0)
    markers = conversions.tether_markers(1.0, x, y, tension, z=z)
    line, sphere = markers.markers
    assert [(q.x, q.y, q.z) for q in line.points] == list(zip(x, y, z, strict=True))  # orbital frame
    p = sphere.pose.position
    assert (p.x, p.y, p.z) == (-1800.0, 5e3, -80e3)  # the orbit normal: +y on screen
    with pytest.raises(ValueError, match="one entry per node"):
        conversions.tether_markers(1.0, x, y, tension, z=z[:2])


def test_every_topic_is_named_once_in_the_contract():
    assert len({t.name for t in TOPICS}) == len(TOPICS)
    on_dds = {v for k, v in vars(names).items() if k.endswith("_TOPIC") and k != "SCENE_TOPIC"}
    assert on_dds == {t.name for t in TOPICS}
    assert names.SCENE_TOPIC not in on_dds  # the scene exists in the recording only


def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


@pytest.mark.parametrize("out_of_plane", [False, True], ids=["planar", "3-D"])
def test_markers_and_the_foxglove_scene_draw_one_picture(out_of_plane):
    """What a viewer draws: each primitive's points through its pose, in the state's frame."""
    from tether_sim.recording.scene import tether_scene

    x = np.array([0.0, 20e3, 40e3, 60e3, 80e3])
    y = np.array([0.0, 200.0, 700.0, 1300.0, 1800.0])
    z = np.array([0.0, -150.0, -400.0, -800.0, -1200.0]) if out_of_plane else None
    tension = np.array([420.0, 410.0, 390.0, 365.0, 340.0])
    markers = conversions.tether_markers(1.0, x, y, tension, "f", z)
    line, sphere = markers.markers
    entity = tether_scene(x, y, tension, 1_000_000_000, "f", z).entities[0]

    def drawn(pose, points):
        q, t = pose.orientation, pose.position
        r = quaternion_matrix(q.x, q.y, q.z, q.w)
        return np.array([r @ [p.x, p.y, p.z] + [t.x, t.y, t.z] for p in points])

    marker_line = drawn(line.pose, line.points)
    np.testing.assert_allclose(marker_line, drawn(entity.lines[0].pose, entity.lines[0].points), atol=1e-9)
    assert np.all(np.diff(marker_line[:, 2]) < 0)  # hangs downward, as the scene does
    # the orbital frame through the one rotation of tether_msgs_py.display: z (orbit normal) is +y on screen
    np.testing.assert_allclose(marker_line, (display.DISPLAY_MATRIX @ display.node_points(x, y, z).T).T, atol=1e-9)
    np.testing.assert_allclose(marker_line[:, 1], 0.0 if z is None else z, atol=1e-9)
    s = entity.spheres[0].pose.position
    p = sphere.pose.position
    assert (p.x, p.y, p.z) == pytest.approx((s.x, s.y, s.z))
    scene_colors = [(c.r, c.g, c.b, c.a) for c in entity.lines[0].colors]
    np.testing.assert_allclose([(c.r, c.g, c.b, c.a) for c in line.colors], scene_colors, atol=1e-6)


def test_the_reel_fields_default_to_a_fixed_length_and_are_checked():
    arrays = {k: np.linspace(1, 2, 5) * (i + 1) for i, k in enumerate(STATE_KEYS)}
    fixed = deserialize_message(serialize_message(conversions.state_to_msg(3.0, arrays)), TetherState)
    assert (fixed.length_m, fixed.reel_rate_m_s, fixed.reel_tension_n) == (2.0, 0.0, arrays["tension"][0])
    assert fixed.reel_mode == ReelCommand.MODE_HOLD
    reeled = conversions.state_to_msg(3.0, arrays, length_m=1.5, reel_rate_m_s=-0.5, reel_tension_n=9.0,
                                      reel_mode=ReelCommand.MODE_RATE)  # fmt: skip
    assert (reeled.length_m, reeled.reel_rate_m_s, reeled.reel_tension_n, reeled.reel_mode) == (1.5, -0.5, 9.0, 0)
    conversions.checked_state(reeled)
    with pytest.raises(ValueError, match="reel_mode"):
        conversions.state_to_msg(3.0, arrays, reel_mode=7)
    for field, value, reason in [("length_m", math.nan, "non-finite"), ("reel_rate_m_s", 1e16, "beyond"),
                                 ("reel_mode", 3, "not a ReelCommand MODE_")]:  # fmt: skip
        bad = conversions.state_to_msg(3.0, arrays)
        setattr(bad, field, value)
        with pytest.raises(conversions.MessageError, match=reason) as caught:
            conversions.checked_state(bad)
        assert caught.value.field == field


@pytest.mark.parametrize(
    ("field", "value", "mode", "reason"),
    [
        ("mode", 3, None, "not a ReelCommand MODE_"),
        ("value", math.inf, None, "non-finite"),
        ("max_rate_m_s", -1.0, None, "must be >= 0"),
        ("max_acceleration_m_s2", math.nan, None, "non-finite"),
        ("min_tension_n", 5.0, None, "above max_tension_n"),
        ("value", -1.0, ReelCommand.MODE_TENSION, "cannot push"),
    ],
)
def test_a_bad_reel_command_names_its_field(field, value, mode, reason):
    good = ReelCommand(mode=ReelCommand.MODE_RATE if mode is None else mode, value=1.0, max_tension_n=2.0)
    assert conversions.checked_reel_command(good) is good
    setattr(good, field, value)
    with pytest.raises(conversions.MessageError, match=reason) as caught:
        conversions.checked_reel_command(good)
    assert caught.value.field == field
