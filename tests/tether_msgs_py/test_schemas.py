"""The ros2msg schema text of every recorded type against rosbag2's algorithm, written here anew.

rosbag2 (``rosbag2_cpp``'s local message-definition source, what ``ros2 bag record`` embeds in an
MCAP bag) builds the text as follows: take the .msg file of the type verbatim; find its field types
(the first word at the start of a line, before an optional ``[...]`` and whitespace; comments and
bounded strings ``string<=N`` give none); drop the primitives; qualify a short name with the
package of the text being read, keep a qualified one as spelled; sort them as strings; and for each
one not yet seen (by spelling) append a newline, 80 ``=``, a newline, ``MSG: <spelling>``, a newline
and the expansion of that type, depth first. The reference below follows that description with
regular expressions over the whole text; ``tether_msgs_py.schemas`` parses line by line.
"""

from __future__ import annotations

import re
from collections.abc import Callable

import numpy as np
import pytest

from tether_msgs_py import schemas
from tether_msgs_py.topics import TOPICS

BAR = "=" * 80
_ROSBAG2_PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
    "int64", "uint64", "string",
}  # fmt: skip
# The first word of a line, an optional array suffix, then whitespace (a bounded string fails here).
_LEADING_TYPE = re.compile(r"^[ \t]*([A-Za-z0-9_/]+)(?:\[[^\]\n]*\])?[ \t]", re.MULTILINE)
_TYPE_NAME = re.compile(r"^([A-Za-z0-9_]+)/(?:msg/)?([A-Za-z0-9_]+)$")


def installed_text(name: str) -> str:
    match = _TYPE_NAME.match(name)
    assert match, name
    return (schemas.package_share(match[1]) / "msg" / f"{match[2]}.msg").read_bytes().decode("utf-8")


def rosbag2_definition(root: str, load: Callable[[str], str] = installed_text) -> str:
    """The complete ros2msg definition of ``root``, the way rosbag2 writes it."""
    seen: set[str] = set()

    def full_text(name: str) -> str:
        text = load(name)
        package = name.split("/")[0]
        deps = set()
        for match in _LEADING_TYPE.finditer(text):
            word = match.group(1)
            if word not in _ROSBAG2_PRIMITIVES:
                deps.add(word if "/" in word else package + "/" + word)
        out = [text]
        for dep in sorted(deps):
            if dep in seen:
                continue
            seen.add(dep)
            out.append("\n" + BAR + "\nMSG: " + dep + "\n" + full_text(dep))
        return "".join(out)

    return full_text(root)


def headers(text: str) -> list[str]:
    return [line for line in text.split("\n") if line.startswith("MSG: ")]


RECORDED = sorted({t.type_name for t in TOPICS})


@pytest.mark.parametrize("type_name", RECORDED)
def test_every_recorded_type_matches_rosbag2(type_name):
    ours = schemas.message_definition(type_name)
    assert ours == rosbag2_definition(type_name)
    assert ours.startswith(installed_text(type_name))
    assert all("/msg/" not in h for h in headers(ours)), headers(ours)
    # every separator is exactly: end of the previous text, newline, 80 '=', newline, MSG line
    assert ours.count(BAR) == len(headers(ours))
    assert all(block.startswith("MSG: ") for block in ours.split("\n" + BAR + "\n")[1:])


def test_the_specific_spellings():
    assert headers(schemas.message_definition("tether_msgs/msg/TetherState")) == [
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]
    # a same-package short name (TetherConfig) is qualified with the package, without /msg/
    assert headers(schemas.message_definition("tether_msgs/msg/StabilityReport")) == [
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
        "MSG: tether_msgs/TetherConfig",
    ]
    # constants (uint8 MODE_RATE=0) name no type; the header's types follow the command's own text
    reel = schemas.message_definition("tether_msgs/msg/ReelCommand")
    assert headers(reel) == ["MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]
    assert reel.startswith(schemas.message_text("tether_msgs/msg/ReelCommand") + f"\n{BAR}\nMSG: std_msgs/Header\n")
    assert "tether_msgs/msg/ReelCommand" in RECORDED  # the recorder's default topics include the commands
    assert headers(schemas.message_definition("rosgraph_msgs/msg/Clock")) == ["MSG: builtin_interfaces/Time"]
    assert headers(schemas.message_definition("std_msgs/msg/String")) == []
    markers = headers(schemas.message_definition("visualization_msgs/msg/MarkerArray"))
    assert markers[0] == "MSG: visualization_msgs/Marker"  # `Marker[] markers`: short name, array
    assert "MSG: builtin_interfaces/Duration" in markers and "MSG: std_msgs/ColorRGBA" in markers
    assert len(markers) == len(set(markers))
    diagnostics = headers(schemas.message_definition("diagnostic_msgs/msg/DiagnosticArray"))
    assert diagnostics == [
        "MSG: diagnostic_msgs/DiagnosticStatus",
        "MSG: diagnostic_msgs/KeyValue",
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]
    text = schemas.message_definition("tether_msgs/msg/TetherState")
    header = schemas.message_text("std_msgs/msg/Header")
    assert f"{schemas.message_text('tether_msgs/msg/TetherState')}\n{BAR}\nMSG: std_msgs/Header\n{header}" in text
    # either spelling of the root gives the same text
    assert schemas.message_definition("tether_msgs/StabilityReport") == schemas.message_definition(
        "tether_msgs/msg/StabilityReport"
    )


SYNTHETIC = {
    "pkg/msg/Top": (
        "# Top: comments name no type, Other here is not a field\n"
        "# a line ends at a newline only:\u2028Other neither\n"
        "int32 LIMIT=3\n"
        "string NAME=\"a b\"\n"
        "string<=8 bounded\n"
        "string<=8[<=2] bounded_list\n"
        "Leaf[] leaves\n"
        "Leaf[<=3] some_leaves\n"
        "pkg/Mid[4] mids\n"
        "other_pkg/Far far   # trailing comment\n"
        "  float64[] values\n"
        "uint8 flag 1\n"
    ),
    "pkg/Leaf": "float32 value\n",
    "pkg/Mid": "Leaf leaf\nother_pkg/msg/Far far\n",
    "other_pkg/Far": "builtin_interfaces/Time stamp\nFarther f\n",
    "other_pkg/msg/Far": "builtin_interfaces/Time stamp\nFarther f\n",
    "other_pkg/Farther": "bool ok",
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec\n",
}


def test_arrays_bounds_constants_short_names_and_spellings(monkeypatch):
    def load(name: str) -> str:
        return SYNTHETIC[name]

    monkeypatch.setattr(schemas, "message_text", load)
    ours = schemas.message_definition.__wrapped__("pkg/msg/Top")
    assert ours == rosbag2_definition("pkg/msg/Top", load)
    assert headers(ours) == [
        "MSG: other_pkg/Far",
        "MSG: builtin_interfaces/Time",
        "MSG: other_pkg/Farther",
        "MSG: pkg/Leaf",
        "MSG: pkg/Mid",
        "MSG: other_pkg/msg/Far",  # rosbag2 keys by spelling: a second spelling is a second block
    ]
    assert ours.endswith(f"\n{BAR}\nMSG: other_pkg/msg/Far\n{SYNTHETIC['other_pkg/msg/Far']}")
    assert "\nbool ok\n" + BAR in ours  # a text without a final newline is kept as it is
    assert schemas.dependencies(SYNTHETIC["pkg/msg/Top"], "pkg") == ["other_pkg/Far", "pkg/Leaf", "pkg/Mid"]



#: RIHS01 type hashes of the previous versions of the types that gained fields (TetherState: z and w, then the
#: reel's length_m, reel_rate_m_s, reel_tension_n, reel_mode; StabilityReport: planes, then the verdict's
#: verdict, reason, nodes, resolved, max_real_unresolved_1_s; TetherConfig: the atmosphere, which
#: StabilityReport carries), and of the current versions. A change of either message changes its hash:
#: update these, and the README's account of the message change, deliberately.
FIXED_LENGTH_HASHES = {
    "tether_msgs/msg/TetherState": "RIHS01_f8b94b2290f56cacf0adef50600ff6f8ea7fc4d306c08e63add899ea7ee3b9c1",
    "tether_msgs/msg/StabilityReport": "RIHS01_7d50d8e7e00f09a7358dae5ac959c28e71f806de5a5e07599ca96e9d3c7bf7a0",
}
PLANAR_HASHES = {
    "tether_msgs/msg/TetherState": "RIHS01_c46391f1a3b7bd3d7fc1d742db50372fc875e83a50c6bcc5a0f38bf8c7eb2d4f",
    "tether_msgs/msg/StabilityReport": "RIHS01_949e355208e8a2dcff659ee4ba44359fdfc66983b92ba0d5a53dfaa99c070ec8",
    "tether_msgs/msg/TetherConfig": "RIHS01_77dfe611b1b2c68790f27f18f1294b6c4295458ecf7be5257ce52c154a8d974a",
}
HASHES = {
    "tether_msgs/msg/TetherState": "RIHS01_9e296c7425be092d269ad1c762c9472ae5e9d99e2dcb3bc5fa97c4de6513ca34",
    "tether_msgs/msg/StabilityReport": "RIHS01_ac4b9addbedab517288d1fd51ce9dc421748799cbdcce482845cfbb8d19a8ae5",
    "tether_msgs/msg/TetherConfig": "RIHS01_677f30cc0c6fd3cc6d9fd5d0c842ee4dfbc5c34c0bf66ea1d93fcb036615e60c",
    # comments changed only (the z_l signal): a type hash covers the fields, not the comments
    "tether_msgs/msg/Spectrum": "RIHS01_ea490b71664f4c5c046ac50300524055b3bee0065863ff574d6dff62c14fc6d0",
}


@pytest.mark.parametrize("type_name", sorted(HASHES))
def test_type_hashes_are_those_of_this_version(type_name):
    assert schemas.type_hash(type_name) == HASHES[type_name] != PLANAR_HASHES.get(type_name)
    assert HASHES[type_name] != FIXED_LENGTH_HASHES.get(type_name)


REEL_FIELDS = ("float64 length_m", "float64 reel_rate_m_s", "float64 reel_tension_n", "uint8 reel_mode")


@pytest.mark.parametrize("version", ["planar", "fixed_length"])
def test_the_earlier_fields_keep_their_layout_and_an_earlier_message_is_refused_not_misread(version):
    """z and w, then the reel's fields, are appended: an earlier version's fields are a prefix of the new
    CDR, which a reader of that definition decodes unchanged; the new type refuses an earlier message (too
    short) instead of reading empty or shifted fields."""
    from rclpy.serialization import deserialize_message, serialize_message
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from tether_msgs.msg import TetherState
    from tether_msgs_py import conversions

    text = schemas.message_text("tether_msgs/msg/TetherState")
    fields = [line for line in text.splitlines() if line.strip() and not line.startswith("#")]
    assert fields[-6:] == ["float64[] z", "float64[] w", *REEL_FIELDS]  # appended, after step_count, then w
    left_out = (*REEL_FIELDS, *(("float64[] z", "float64[] w") if version == "planar" else ()))
    earlier = "\n".join(line for line in text.splitlines() if line not in left_out)
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(earlier, "tether_msgs/msg/TetherState"))
    keys = ("s0", "x", "y", "u", "v", "z", "w", "tension", "strain")
    arrays = {key: np.arange(5.0) * (i + 1) - 2.0 for i, key in enumerate(keys)}
    arrays["slack"] = np.array([False, True, False, False, True])
    raw = serialize_message(conversions.state_to_msg(12.5, arrays, 3.0, 7, length_m=4.0, reel_rate_m_s=1.5))
    reel = 3 * 8 + 1  # three doubles (w's end is 8-aligned) and a uint8
    z_and_w = 2 * (4 + 4 + 5 * 8)  # each: a uint32 length, 4 bytes to align the doubles to 8, five doubles
    tail = reel + (z_and_w if version == "planar" else 0)
    old = store.deserialize_cdr(raw[:-tail], "tether_msgs/msg/TetherState")
    for key in ("s0", "x", "y", "u", "v", "tension", "strain", "slack", *(("z", "w") if version != "planar" else ())):
        np.testing.assert_array_equal(getattr(old, key), arrays[key], err_msg=key)
    assert (old.jacobi_integral, old.step_count, old.header.frame_id) == (3.0, 7, "tether_orbit")
    new = deserialize_message(raw, TetherState)
    assert (new.length_m, new.reel_rate_m_s, new.reel_tension_n, new.reel_mode) == (4.0, 1.5, -2.0, 2)  # tension[0]
    with pytest.raises(Exception, match="deserializ"):
        deserialize_message(raw[:-tail], TetherState)
