"""The rosidl interface package tether_msgs: its sources, the generated types installed in the venv,
their type hashes, CDR serialization, and a topic and a service exchanged through the middleware in
one process (the deploy action across processes: test_deploy_action.py)."""

from __future__ import annotations

import json
import math
import os
import re
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from tether_msgs.action import Deploy
from tether_msgs.msg import ReelCommand, Spectrum, StabilityReport, TetherConfig, TetherState
from tether_msgs.srv import QueryStability

SOURCE = Path(__file__).resolve().parents[2] / "tether_msgs"
MESSAGES = ["TetherConfig", "TetherState", "Spectrum", "StabilityReport", "ReelCommand"]
SERVICES = ["QueryStability"]
ACTIONS = ["Deploy"]
INTERFACES = {"msg": MESSAGES, "srv": SERVICES, "action": ACTIONS}
TIMEOUT_S = 10.0

PHYSICAL = [
    "altitude_m",
    "length_m",
    "youngs_modulus_pa",
    "diameter_m",
    "linear_density_kg_m",
    "tether_drag_coefficient",
    "damping_kg_s",
    "subsatellite_mass_kg",
    "subsatellite_drag_coefficient",
    "subsatellite_area_m2",
    "earth_radius_m",
    "gravitational_parameter_m3_s2",
    "earth_rotation_rate_rad_s",
    "sea_level_density_kg_m3",
]

#: The contract: field names and rosidl types, in order.
FIELDS = {
    TetherConfig: {
        "scenario": "string",
        **dict.fromkeys(PHYSICAL, "double"),
        "nodes": "uint32",
        "stencil": "uint32",
        "distribution": "string",
        "reading": "string",
        "tether_aerodynamics": "boolean",
        "subsatellite_aerodynamics": "boolean",
        "damping": "boolean",
        "massless_tether": "boolean",
        "planar": "boolean",
        "damping_model": "string",
        "atmosphere": "string",
        **dict.fromkeys(["f107", "f107a", "ap"], "double"),
        "time_utc": "string",
        "longitude_deg": "double",
        "integrator": "string",
        "rate_factor": "double",
        "publish_rate_hz": "double",
    },
    TetherState: {
        "header": "std_msgs/Header",
        **dict.fromkeys(["s0", "x", "y", "u", "v", "tension", "strain"], "sequence<double>"),
        "slack": "sequence<boolean>",
        "jacobi_integral": "double",
        "step_count": "uint64",
        # out of the orbit plane, appended after the planar version's fields
        "z": "sequence<double>",
        "w": "sequence<double>",
        # the reel, appended after the out-of-plane fields
        **dict.fromkeys(["length_m", "reel_rate_m_s", "reel_tension_n"], "double"),
        "reel_mode": "uint8",
    },
    Spectrum: {
        "header": "std_msgs/Header",
        "signal": "string",
        "unit": "string",
        "frequencies_rad_s": "sequence<double>",
        "amplitudes": "sequence<double>",
        "peak_frequencies_rad_s": "sequence<double>",
        "peak_amplitudes": "sequence<double>",
        "samples": "uint32",
        "window_s": "double",
    },
    StabilityReport: {
        "header": "std_msgs/Header",
        "stable": "boolean",
        "real_1_s": "sequence<double>",
        "imag_rad_s": "sequence<double>",
        "kinds": "sequence<string>",
        "x_l_m": "double",
        "y_l_m": "double",
        "tension_shuttle_n": "double",
        "tension_subsatellite_n": "double",
        "config": "tether_msgs/TetherConfig",
        "compute_time_s": "double",
        "planes": "sequence<string>",
        "verdict": "uint8",
        "reason": "string",
        "nodes": "uint32",
        "resolved": "sequence<boolean>",
        "max_real_unresolved_1_s": "double",
    },
    QueryStability.Request: {
        "use_live_config": "boolean",
        "override_names": "sequence<string>",
        "override_values": "sequence<double>",
        "reading": "string",
        "variant": "string",
        "modes": "uint32",
    },
    QueryStability.Response: {
        "success": "boolean",
        "message": "string",
        "report": "tether_msgs/StabilityReport",
    },
    ReelCommand: {
        "header": "std_msgs/Header",
        "mode": "uint8",
        "value": "double",
        "max_rate_m_s": "double",
        "max_acceleration_m_s2": "double",
        "min_tension_n": "double",
        "max_tension_n": "double",
    },
    Deploy.Goal: {"target_length_m": "double", "max_rate_m_s": "double"},
    Deploy.Result: {
        "final_length_m": "double",
        "duration_s": "double",
        "peak_pitch_rad": "double",
        "message": "string",
    },
    Deploy.Feedback: {"length_m": "double", "rate_m_s": "double", "pitch_rad": "double", "tension_n": "double"},
}


# --- sources -----------------------------------------------------------------------------------


def test_package_is_an_ament_cmake_rosidl_package():
    manifest = ET.parse(SOURCE / "package.xml").getroot()
    assert manifest.get("format") == "3"
    assert manifest.findtext("name") == "tether_msgs"
    assert manifest.findtext("export/build_type") == "ament_cmake"
    assert manifest.findtext("member_of_group") == "rosidl_interface_packages"
    assert "rosidl_default_generators" in [e.text for e in manifest.findall("buildtool_depend")]
    assert "rosidl_default_runtime" in [e.text for e in manifest.findall("exec_depend")]
    depends = [e.text for e in manifest.findall("depend")]
    assert {"std_msgs", "builtin_interfaces", "action_msgs"} <= set(depends)  # action_msgs: rosidl actions
    cmake = (SOURCE / "CMakeLists.txt").read_text(encoding="utf-8")
    listed = set(re.findall(r'"((?:msg|srv|action)/\w+\.(?:msg|srv|action))"', cmake))
    on_disk = {p.relative_to(SOURCE).as_posix() for kind in INTERFACES for p in SOURCE.glob(f"{kind}/*.{kind}")}
    assert listed == on_disk == {f"{kind}/{name}.{kind}" for kind, names in INTERFACES.items() for name in names}
    assert re.search(r"DEPENDENCIES[^)]*\baction_msgs\b", cmake)


@pytest.mark.parametrize("path", [f"{kind}/{name}.{kind}" for kind, names in INTERFACES.items() for name in names])
def test_every_field_is_documented(path):
    lines = (SOURCE / path).read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):
        stripped = line.strip()
        if not stripped or stripped.startswith("#") or stripped == "---":
            continue
        assert "#" in stripped or lines[i - 1].lstrip().startswith("#"), f"{path}:{i + 1}: {stripped}"


# --- generated types -----------------------------------------------------------------------------


@pytest.mark.parametrize("cls", list(FIELDS), ids=lambda c: c.__qualname__)
def test_generated_fields(cls):
    assert cls.get_fields_and_field_types() == FIELDS[cls]


def test_installed_definitions_are_the_sources():
    share = Path(sys.prefix) / "share" / "tether_msgs"
    for kind, names in INTERFACES.items():
        for name in names:
            for suffix in (kind, "idl", "json"):
                assert (share / kind / f"{name}.{suffix}").is_file(), f"{kind}/{name}.{suffix}"
            installed = (share / kind / f"{name}.{kind}").read_text(encoding="utf-8")
            assert installed == (SOURCE / kind / f"{name}.{kind}").read_text(encoding="utf-8"), (
                f"installed {kind}/{name}.{kind} is stale: run scripts/setup.sh"
            )
    index = Path(sys.prefix) / "share" / "ament_index" / "resource_index"
    assert (index / "packages" / "tether_msgs").is_file()
    assert (index / "rosidl_interfaces" / "tether_msgs").is_file()
    assert (share / "package.xml").is_file()


def test_reel_command_modes():
    modes = {ReelCommand.MODE_RATE: "rate", ReelCommand.MODE_TENSION: "tension", ReelCommand.MODE_HOLD: "hold"}
    assert sorted(modes) == [0, 1, 2]  # distinct, and a default-constructed command is a rate command
    assert ReelCommand().mode == ReelCommand.MODE_RATE


# --- type hashes ---------------------------------------------------------------------------------


def installed_hashes(kind: str, name: str) -> dict[str, str]:
    """The RIHS01 hashes the rosidl build wrote (<share>/tether_msgs/<kind>/<name>.json), by type name."""
    description = json.loads((Path(sys.prefix) / "share" / "tether_msgs" / kind / f"{name}.json").read_text())
    return {entry["type_name"]: entry["hash_string"] for entry in description["type_hashes"]}


def jazzy_store():
    """rosbags' type store of ROS 2 Jazzy's standard interfaces, with one correction: rosidl maps a .msg
    ``char`` to uint8 (service_msgs/ServiceEventInfo's ``char[16] client_gid``), which rosbags hashes as
    a type of its own."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    jazzy = get_typestore(Stores.ROS2_JAZZY)
    store = get_typestore(Stores.EMPTY)
    event_info = "service_msgs/msg/ServiceEventInfo"
    store.register({k: v for k, v in jazzy.fielddefs.items() if k != event_info})
    store.register(get_types_from_msg(
        "uint8 event_type\nbuiltin_interfaces/Time stamp\nuint8[16] client_gid\nint64 sequence_number", event_info
    ))  # fmt: skip
    return store


def action_definitions(package: str, name: str, text: str) -> dict[str, str]:
    """The types a rosidl build derives from an action, as .msg texts (ROS 2's action design: goal,
    result and feedback; the send_goal and get_result services with their service events; the
    feedback message; the action type itself with one field per part)."""
    goal, result, feedback = text.split("\n---\n")
    base = f"{package}/action/{name}"
    parts = {f"{base}_Goal": goal, f"{base}_Result": result, f"{base}_Feedback": feedback}
    uuid = "unique_identifier_msgs/UUID goal_id"
    services = {
        "SendGoal": (f"{uuid}\n{base}_Goal goal", "bool accepted\nbuiltin_interfaces/Time stamp"),
        "GetResult": (uuid, f"int8 status\n{base}_Result result"),
    }
    parts[f"{base}_FeedbackMessage"] = f"{uuid}\n{base}_Feedback feedback"
    for service, (request, response) in services.items():
        s = f"{base}_{service}"
        parts |= {f"{s}_Request": request, f"{s}_Response": response}
        event = f"service_msgs/ServiceEventInfo info\n{s}_Request[<=1] request\n{s}_Response[<=1] response"
        parts[f"{s}_Event"] = event
        parts[s] = f"{s}_Request request_message\n{s}_Response response_message\n{s}_Event event_message"
    parts[base] = "\n".join(
        f"{base}_{part} {field}" for part, field in (("Goal", "goal"), ("Result", "result"), ("Feedback", "feedback"),
        ("SendGoal", "send_goal_service"), ("GetResult", "get_result_service"), ("FeedbackMessage", "feedback_message"))
    )  # fmt: skip
    return parts


def test_type_hashes_are_those_of_a_jazzy_build(report):
    """The RIHS01 hashes of the new interfaces, computed anew with rosbags from the sources and Jazzy's
    standard interfaces, equal those of the build; the standard interfaces they use are Jazzy's."""
    from rosbags.typesys import get_types_from_msg

    store = jazzy_store()
    text = (SOURCE / "action" / "Deploy.action").read_text(encoding="utf-8")
    derived = action_definitions("tether_msgs", "Deploy", text)
    for type_name, definition in derived.items():
        store.register(get_types_from_msg(definition, type_name))
    store.register(get_types_from_msg((SOURCE / "msg" / "ReelCommand.msg").read_text(), "tether_msgs/msg/ReelCommand"))
    built = installed_hashes("action", "Deploy") | installed_hashes("msg", "ReelCommand")
    ours = {name for name in built if name.startswith("tether_msgs/")}
    assert ours == set(derived) | {"tether_msgs/msg/ReelCommand"}  # 13 types of the action, and the message
    for type_name in sorted(built):
        assert store.hash_rihs01(type_name) == built[type_name], type_name
    standard = sorted(set(built) - ours)  # Header, Time, UUID, ServiceEventInfo
    assert {"std_msgs/msg/Header", "unique_identifier_msgs/msg/UUID", "service_msgs/msg/ServiceEventInfo"} <= set(
        standard
    )
    report(f"{len(built)} type hashes equal rosbags' recomputation on Jazzy's interfaces ({', '.join(standard)})")


def test_reel_command_round_trips_through_cdr():
    command = ReelCommand(mode=ReelCommand.MODE_TENSION, value=350.0, max_rate_m_s=2.5, max_tension_n=800.0)
    command.header.stamp.sec = 5310
    back = deserialize_message(serialize_message(command), ReelCommand)
    assert back == command


def _state(nodes: int = 7) -> TetherState:
    s0 = 40_000.0 * (1.0 - np.cos(np.linspace(0.0, np.pi, nodes)))
    msg = TetherState()
    msg.header.stamp.sec = 5310
    msg.header.stamp.nanosec = 250_000_000
    msg.header.frame_id = "orbital"
    msg.s0 = s0
    msg.x = s0 * 1.001
    msg.y = 1e-3 * s0**2 / s0[-1]
    msg.u = np.zeros(nodes)
    msg.v = np.full(nodes, 0.1)
    tension = np.linspace(2.1e3, 1.9e3, nodes)
    msg.tension = tension
    msg.strain = tension / 1.98e4
    msg.jacobi_integral = math.nan
    msg.step_count = 2**40 + 3
    msg.z = -2e-4 * s0**2 / s0[-1]
    msg.w = np.full(nodes, -0.05)
    return msg


def test_state_round_trips_through_cdr():
    msg = _state()
    data = serialize_message(msg)
    assert isinstance(data, bytes)
    back = deserialize_message(data, TetherState)
    for name in ("s0", "x", "y", "u", "v", "tension", "strain", "z", "w"):
        np.testing.assert_array_equal(np.asarray(getattr(back, name)), np.asarray(getattr(msg, name)), err_msg=name)
    assert back.header == msg.header
    assert math.isnan(back.jacobi_integral)
    assert back.step_count == 2**40 + 3


def test_report_with_config_round_trips_through_cdr():
    config = TetherConfig(
        scenario="paper_80km",
        length_m=80e3,
        altitude_m=200e3,
        subsatellite_mass_kg=1000.0,
        nodes=20,
        stencil=0,
        distribution="chebyshev",
        reading="consistent",
        tether_aerodynamics=True,
        integrator="rk4",
    )
    report = StabilityReport(
        stable=True,
        real_1_s=[-1e-6, -2e-6, 0.0],
        imag_rad_s=[1.9e-3, 0.41, 0.83],
        kinds=["pendular", "longitudinal", "transverse"],
        planes=["in", "out", "in"],
        x_l_m=79_900.0,
        y_l_m=1_234.5,
        tension_shuttle_n=3.6,
        tension_subsatellite_n=3.1,
        config=config,
        compute_time_s=0.02,
    )
    back = deserialize_message(serialize_message(report), StabilityReport)
    assert back == report
    assert list(back.kinds) == ["pendular", "longitudinal", "transverse"]
    assert list(back.planes) == ["in", "out", "in"]
    assert back.config.reading == "consistent"
    assert back.config.nodes == 20


# --- the middleware, in one process ------------------------------------------------------------


@pytest.fixture(scope="module")
def ros_context():
    """An rclpy context of its own on the session's domain (the kit's ros_domain_id), discovery on this host."""
    domain_id = int(os.environ["ROS_DOMAIN_ID"])
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROS_DOMAIN_ID", str(domain_id))
        mp.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        mp.delenv("ROS_STATIC_PEERS", raising=False)
        context = rclpy.context.Context()
        rclpy.init(context=context, domain_id=domain_id)
        assert context.get_domain_id() == domain_id
        try:
            yield context
        finally:
            rclpy.shutdown(context=context)


@pytest.fixture
def executor(ros_context):
    executor = SingleThreadedExecutor(context=ros_context)
    nodes = []

    def add(name: str):
        node = rclpy.create_node(name, context=ros_context)
        nodes.append(node)
        executor.add_node(node)
        return node

    executor.make_node = add
    try:
        yield executor
    finally:
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()


def _spin_until(executor, done, timeout_s: float = TIMEOUT_S) -> float:
    start = time.monotonic()
    while not done():
        if time.monotonic() - start > timeout_s:
            return math.inf
        executor.spin_once(timeout_sec=0.05)
    return time.monotonic() - start


def test_state_publisher_and_subscriber_exchange_a_message(executor, report):
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    talker = executor.make_node("tether_state_talker")
    listener = executor.make_node("tether_state_listener")
    received: list[TetherState] = []
    listener.create_subscription(TetherState, "tether/state", received.append, qos)
    publisher = talker.create_publisher(TetherState, "tether/state", qos)

    matched_s = _spin_until(executor, lambda: publisher.get_subscription_count() >= 1)
    assert math.isfinite(matched_s), "subscriber never matched"
    sent = _state()

    def delivered() -> bool:
        if not received:
            publisher.publish(sent)
        return bool(received)

    delivered_s = _spin_until(executor, delivered)
    assert math.isfinite(delivered_s), "no TetherState delivered"
    got = received[0]
    np.testing.assert_array_equal(np.asarray(got.tension), np.asarray(sent.tension))
    assert got.header.frame_id == "orbital"
    assert got.step_count == sent.step_count
    report(f"matched after {matched_s * 1e3:.0f} ms, delivered {delivered_s * 1e3:.0f} ms later")


def test_query_stability_service_answers(executor, report):
    server = executor.make_node("tether_stability_server")
    caller = executor.make_node("tether_stability_caller")
    requests: list[QueryStability.Request] = []

    def handle(request: QueryStability.Request, response: QueryStability.Response) -> QueryStability.Response:
        requests.append(request)
        overrides = dict(zip(request.override_names, request.override_values, strict=True))
        response.success = True
        response.message = f"{len(overrides)} override(s), reading {request.reading or 'unchanged'}"
        response.report.stable = True
        response.report.kinds = ["pendular", "transverse"]
        response.report.real_1_s = [0.0, -1e-5]
        response.report.imag_rad_s = [1.96e-3, 4.1e-2]
        response.report.config.length_m = overrides.get("length_m", 80e3)
        response.report.config.nodes = int(overrides.get("nodes", 20))
        response.report.config.reading = request.reading or "paper"
        return response

    server.create_service(QueryStability, "tether/query_stability", handle)
    client = caller.create_client(QueryStability, "tether/query_stability")
    ready_s = _spin_until(executor, lambda: client.service_is_ready())
    assert math.isfinite(ready_s), "service never became available"

    request = QueryStability.Request(
        use_live_config=False,
        override_names=["length_m", "nodes"],
        override_values=[50e3, 24.0],
        reading="consistent",
        variant="no_tether_drag",
        modes=4,
    )
    future = client.call_async(request)
    answered_s = _spin_until(executor, future.done)
    assert math.isfinite(answered_s), "no response"
    response = future.result()
    assert response.success, response.message
    assert response.message == "2 override(s), reading consistent"
    assert response.report.config.length_m == 50e3
    assert response.report.config.nodes == 24
    assert response.report.config.reading == "consistent"
    assert list(response.report.kinds) == ["pendular", "transverse"]
    assert requests[0].variant == "no_tether_drag" and requests[0].modes == 4
    caller.destroy_client(client)
    report(f"service ready after {ready_s * 1e3:.0f} ms, answered {answered_s * 1e3:.0f} ms later")
