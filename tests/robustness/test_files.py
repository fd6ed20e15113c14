"""Files: outputs stay inside the configured folder, an existing bag is never overwritten, and YAML
(scenarios and ROS 2 parameter files) is parsed safely; a file that does not parse stops a node with the
reason, not a traceback."""

from __future__ import annotations

import contextlib
import hashlib
import io
import signal
from pathlib import Path

import pytest
from mcap.reader import make_reader

from tether_analysis.cli import main as tether_main
from tether_msgs.msg import TetherConfig
from tether_msgs_py import names
from tether_msgs_py.qos import LATCHED_QOS
from tether_sim.config import ConfigError, load_scenario

SCENARIO = "tether_sim:\n  ros__parameters:\n    scenario: {name}\n    length_m: 80000.0\n    nodes: 8\n"


def run_cli(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        try:
            code = tether_main(argv)
        except SystemExit as exit_:
            code = exit_.code if isinstance(exit_.code, int) else 2
    return code, err.getvalue()


def tree(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


@pytest.mark.parametrize("name", ["../escape", "a/b", "{tmp}/absolute", "..", "x/../../y", "'..'", "a\\\\b"])
def test_demo_never_writes_outside_out_for_a_scenario_name_with_a_path(tmp_path, name):
    name = name.format(tmp=tmp_path)
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(SCENARIO.format(name=f'"{name}"'), encoding="utf-8")
    out = tmp_path / "work" / "out"
    code, err = run_cli(["demo", "--scenario", str(scenario), "--out", str(out), "--sim-duration-s", "100"])
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("tether: error: "), err
    assert "scenario: " in lines[0] and "plain name" in lines[0], lines[0]
    assert tree(tmp_path) == ["scenario.yaml"]  # nothing written anywhere, not even the --out folder


def test_python_tags_in_a_scenario_are_refused_and_never_executed(tmp_path):
    marker = tmp_path / "executed"
    tags = [
        f"!!python/object/apply:os.system ['touch {marker}']",
        f"!!python/object/new:os.system ['touch {marker}']",
        "!!python/name:os.system",
        "!!python/object:argparse.Namespace {a: 1}",
        "!!python/tuple [1, 2]",
    ]
    for k, tag in enumerate(tags):
        path = tmp_path / f"tagged{k}.yaml"
        path.write_text(f"tether_sim:\n  ros__parameters:\n    length_m: {tag}\n", encoding="utf-8")
        with pytest.raises(ConfigError, match="not valid YAML") as error:
            load_scenario(path)
        assert error.value.key == "scenario"
        code, err = run_cli(["demo", "--scenario", str(path), "--out", str(tmp_path / "out")])
        assert code == 2 and err.count("\n") == 1 and "not valid YAML" in err, err
    assert not marker.exists() and not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        ("tether_sim:\n  ros__parameters:\n    length_m: [unclosed\n", "params file"),
        ("tether_sim:\n  ros__parameters:\n    length_m: !!python/object/apply:os.system ['touch {marker}']\n",
         "length_m"),
        ("tether_sim:\n  ros__parameters:\n    length_m: 80000\n    nodes: 2\n", "nodes"),
        ("tether_sim:\n  ros__parameters:\n    frame_id: 3\n", "frame_id"),
        (None, "params file"),
    ],
    ids=["malformed", "python-tag", "out-of-range", "wrong-type", "missing"],
)  # fmt: skip
def test_a_bad_parameter_file_stops_the_sim_with_the_reason(processes, tmp_path, content, reason):
    marker = tmp_path / "executed"
    path = tmp_path / "params.yaml"
    if content is not None:
        path.write_text(content.format(marker=marker), encoding="utf-8")
    sim = processes("tether_sim", "sim", "--params-file", str(path))
    assert sim.wait_exit() == 2, sim.output
    assert "Traceback" not in sim.output
    errors = [line for line in sim.lines if line.startswith("tether_sim: error: ")]
    assert len(errors) == 1 and reason in errors[0], sim.output
    assert not marker.exists()


@pytest.mark.parametrize(
    ("parameter", "reason"),
    [("window_samples:=3", "window_samples"), ("sample_interval_s:=-1.0", "sample_interval_s"),
     ("spectrum_rate_hz:=0.0", "spectrum_rate_hz"), ("window_samples:=abc", "window_samples")],
)  # fmt: skip
def test_a_bad_parameter_stops_the_analysis_with_the_reason(processes, parameter, reason):
    analysis = processes("tether_analysis", "analysis", "-p", parameter)
    assert analysis.wait_exit() == 2, analysis.output
    assert "Traceback" not in analysis.output
    errors = [line for line in analysis.lines if line.startswith("tether_analysis: error: ")]
    assert len(errors) == 1 and reason in errors[0], analysis.output


def digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def test_an_existing_bag_is_never_overwritten_across_processes(processes, graph, tmp_path, report):
    feeder = graph.node("bag_feeder")
    publisher = feeder.create_publisher(TetherConfig, names.CONFIG_TOPIC, LATCHED_QOS)
    publisher.publish(TetherConfig(scenario="original", nodes=8))
    first = processes("tether_sim", "record", "-p", f"out_dir:={tmp_path}", "-p", "bag_name:=run",
                      "-p", "status_period_s:=0.1")  # fmt: skip
    first.wait_line(lambda line: f"/{names.CONFIG_TOPIC}=1" in line, "the latched config recorded")
    # a second recorder on the same bag while the first writes it, then a third once it is closed
    rival = processes("tether_sim", "record", "-p", f"out_dir:={tmp_path}", "-p", "bag_name:=run")
    assert rival.wait_exit() == 2, rival.output
    assert "refusing to overwrite the existing bag" in rival.output
    assert first.alive()
    assert first.stop(signal.SIGINT) == 0, first.output
    bag = tmp_path / "run"
    before = digest(bag)
    late = processes("tether_sim", "record", "-p", f"out_dir:={tmp_path}", "-p", "bag_name:=run")
    assert late.wait_exit() == 2, late.output
    errors = [line for line in late.lines if line.startswith("record: error: ")]
    assert len(errors) == 1 and f"refusing to overwrite the existing bag {bag}" in errors[0], late.output
    assert digest(bag) == before and tree(tmp_path) == ["run", *(f"run/{name}" for name in before)]
    with open(bag / "run_0.mcap", "rb") as f:
        configs = list(make_reader(f).iter_messages(topics=["/" + names.CONFIG_TOPIC]))
    assert len(configs) == 1
    report(f"existing bag {sorted(before)}: refused by a concurrent and by a later recorder, bytes unchanged")
