"""`tether demo`: the whole suite on one scenario, as separate processes over DDS on loopback.

Starts the sim (at a high rate factor), the analysis node and the recorder the way `ros2 run`
finds them (`<prefix>/lib/<pkg>/<exe>`), makes one stability query,
waits until the simulated duration has elapsed, stops the nodes with SIGINT (the recorder first,
so it closes its bag), and reports what a user wants to see.

Scenarios come from the installed ``share/tether_sim/config`` (found through the ament index, from
any folder) unless a config folder is given. The nodes run on the exported ``ROS_DOMAIN_ID``; without
one, on an id that no other process on the host holds, reserved the way ``domain_coordinator``
reserves it (a port per id, held for the run).
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from tether_sim.config import ConfigError, RunConfig, load_scenario
from tether_sim.recording.bag import BagNameError, validate_bag_name

DEFAULT_SCENARIO = "paper_80km_1000kg"
#: Wall-clock allowance beyond the nominal run time (start-up, discovery, a slow machine).
EXTRA_WALL_S = 60.0
#: The sim's publication rate in the demo, Hz.
PUBLISH_RATE_HZ = 20.0
#: How the analysis answers a live query before the latched configuration reached it, and the wait before
#: asking again, s.
NO_LIVE_CONFIG = "use_live_config: no configuration received"
QUERY_RETRY_S = 0.2
EXECUTABLES = {
    "sim": ("tether_sim", "sim"),
    "analysis": ("tether_analysis", "analysis"),
    "record": ("tether_sim", "record"),
}


class DemoError(RuntimeError):
    """The demo could not run; the message says why."""


@dataclass(frozen=True)
class DemoResult:
    bag: Path
    verdict: str  # stability.VERDICTS
    nodes: int  # N of the analysis (--nodes auto's)
    modes: list[dict[str, Any]]
    equilibrium: dict[str, float]
    peaks_rad_s: list[float]
    topics: dict[str, int]
    sim_time_s: float
    wall_time_s: float
    states_received: int

    @property
    def stable(self) -> bool:
        """True only when the verdict is stable."""
        return self.verdict == "stable"

    def to_json(self) -> dict[str, Any]:
        return {
            "bag": str(self.bag),
            "verdict": self.verdict,
            "stable": self.stable,
            "nodes": self.nodes,
            "modes": self.modes,
            "equilibrium": self.equilibrium,
            "peaks_rad_s": self.peaks_rad_s,
            "topics": self.topics,
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "states_received": self.states_received,
        }


def resolve_scenario(name_or_file: str, config_dir: Path) -> Path:
    """A scenario file: a path as given, or config_dir/scenarios/NAME.yaml for a bare name."""
    candidate = Path(name_or_file)
    if candidate.suffix in (".yaml", ".yml") or candidate.is_file():
        path = candidate
    else:
        if not name_or_file.replace("_", "").replace("-", "").isalnum():
            raise DemoError(f"--scenario: {name_or_file!r} is neither a file nor a scenario name")
        path = config_dir / "scenarios" / f"{name_or_file}.yaml"
    if not path.is_file():
        raise DemoError(f"--scenario: no such scenario file {path}")
    return path


def _package_prefix(package: str) -> Path:
    """The install prefix of a package, from the ament index as `ros2 run` finds it (the virtual
    environment itself when no workspace is sourced)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    try:
        return Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise DemoError(f"package {package} is not installed in {os.environ['AMENT_PREFIX_PATH']}") from None


def installed_config_dir() -> Path:
    """share/tether_sim/config of the installed tether_sim: scenarios, node parameters, layout."""
    path = _package_prefix("tether_sim") / "share" / "tether_sim" / "config"
    if not (path / "scenarios").is_dir():
        raise DemoError(f"tether_sim installs no scenarios at {path / 'scenarios'} (run scripts/setup.sh)")
    return path


def executable(key: str) -> Path:
    """<prefix>/lib/<pkg>/<exe>, where `ros2 run <pkg> <exe>` finds it."""
    package, name = EXECUTABLES[key]
    path = _package_prefix(package) / "lib" / package / name
    if not path.is_file():
        raise DemoError(f"{package} {name}: executable not found at {path} (run scripts/setup.sh)")
    return path


def run_demo(
    scenario: str = DEFAULT_SCENARIO,
    sim_duration_s: float = 16000.0,
    rate_factor: float = 1000.0,
    out_dir: Path = Path("out/demo"),
    config_dir: Path | None = None,
    log: Callable[[str], None] = print,
) -> DemoResult:
    """Runs the suite on a scenario (name or file; names are looked up in ``config_dir/scenarios``,
    by default the installed configuration)."""
    with contextlib.ExitStack() as stack:
        if not os.environ.get("ROS_DOMAIN_ID"):
            os.environ["ROS_DOMAIN_ID"] = str(stack.enter_context(free_domain_id()))
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        return _run(scenario, sim_duration_s, rate_factor, out_dir, config_dir, log)


@contextlib.contextmanager
def free_domain_id():
    """A ROS_DOMAIN_ID (1-100) that no other process on this host holds, reserved while the block runs."""
    from domain_coordinator import domain_id

    try:
        with domain_id() as value:
            yield value
    except RuntimeError as error:  # domain_coordinator found every id taken
        raise DemoError(f"no free ROS_DOMAIN_ID: {error}; export one") from None


def _run(
    scenario: str,
    sim_duration_s: float,
    rate_factor: float,
    out_dir: Path,
    config_dir: Path | None,
    log: Callable[[str], None],
) -> DemoResult:
    if not (math.isfinite(sim_duration_s) and sim_duration_s > 0):
        raise DemoError(f"--sim-duration-s: must be finite and > 0, got {sim_duration_s}")
    if not (math.isfinite(rate_factor) and rate_factor > 0):
        raise DemoError(f"--rate-factor: must be finite and > 0, got {rate_factor}")
    scenario_file = resolve_scenario(scenario, installed_config_dir() if config_dir is None else config_dir)
    config = sim_config(scenario_file, rate_factor)
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    try:  # the bag and the logs are named after the scenario: they must stay inside out_dir
        bag_name = validate_bag_name(f"{config.scenario or 'demo'}_{stamp}")
    except BagNameError as error:
        raise DemoError(
            f"{scenario_file}: scenario: {config.scenario!r} is not a plain name for the bag inside --out ({error})"
        ) from None
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise DemoError(f"--out: cannot create {out_dir}: {error.strerror or error}") from None
    env = dict(os.environ)
    window = max(64, int(sim_duration_s / 10.0))
    overrides = [item for key, value in sim_overrides(rate_factor).items() for item in ("-p", f"{key}:={value!r}")]
    commands = {
        "record": [str(executable("record")), "--ros-args", "-p", f"out_dir:={out_dir}", "-p", f"bag_name:={bag_name}"],
        "analysis": [str(executable("analysis")), "--ros-args", "-p", f"window_samples:={window}",
                     "-p", "sample_interval_s:=10.0", "-p", "spectrum_rate_hz:=2.0"],
        "sim": [str(executable("sim")), "--ros-args", "--params-file", str(scenario_file), *overrides,
                "-p", "start_after_subscribers:=3"],  # analysis, recorder and this process's client
    }  # fmt: skip
    log_paths = {key: out_dir / f"{bag_name}.{key}.log" for key in commands}
    logs: dict[str, Any] = {}
    try:
        for key, command in commands.items():
            logs[key] = log_paths[key].open("w")
            logs[key].write(f"# {' '.join(command)}\n")  # a first line, so that a full disk shows now
            logs[key].flush()
            os.fsync(logs[key].fileno())
    except OSError as error:  # a read-only or full --out: one line, nothing started
        for handle in logs.values():
            with contextlib.suppress(OSError):  # its buffer cannot reach the disk either
                handle.close()
            with contextlib.suppress(OSError):
                os.unlink(handle.name)
        raise DemoError(f"--out: cannot write {error.filename or out_dir}: {error.strerror or error}") from None
    processes: dict[str, subprocess.Popen] = {}
    start = time.monotonic()
    try:
        for key, command in commands.items():  # the recorder first, so it sees the latched topics
            processes[key] = subprocess.Popen(
                [sys.executable, *command], env=env, stdout=logs[key], stderr=subprocess.STDOUT
            )
        log(f"started sim, analysis and recorder on ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} (logs in {out_dir})")
        observed = _observe(
            config, sim_duration_s, sim_duration_s / rate_factor + EXTRA_WALL_S, processes, log_paths, log
        )
    finally:
        _stop(processes)
        for handle in logs.values():
            handle.close()
    bag = out_dir / bag_name
    return DemoResult(
        bag=bag,
        verdict=observed["verdict"],
        nodes=observed["nodes"],
        modes=observed["modes"],
        equilibrium=observed["equilibrium"],
        peaks_rad_s=observed["peaks"],
        topics=bag_message_counts(bag),
        sim_time_s=observed["sim_time_s"],
        wall_time_s=time.monotonic() - start,
        states_received=observed["states"],
    )


def sim_overrides(rate_factor: float) -> dict[str, float]:
    """The parameters the demo gives the sim on top of the scenario file."""
    return {"rate_factor": float(rate_factor), "publish_rate_hz": PUBLISH_RATE_HZ}


def sim_config(scenario_file: Path, rate_factor: float) -> RunConfig:
    """The configuration the sim will run, checked the way the sim checks it (the scenario's section for
    the sim node, the demo's overrides, a run that can start); DemoError with the reason."""
    from tether_sim.nodes.sim import start_run

    try:
        values = load_scenario(scenario_file)
        config = RunConfig().with_values({**values, **sim_overrides(rate_factor)})
        start_run(config, list(values))
    except ConfigError as error:
        raise DemoError(f"{scenario_file}: {error}") from None
    return config


def child_reason(log_path: Path, limit: int = 300) -> str:
    """The line of a child's log that says why it stopped: its last error line, else its last line."""
    try:
        with log_path.open("rb") as stream:
            stream.seek(max(0, log_path.stat().st_size - 64 * 1024))
            lines = [line.strip() for line in stream.read().decode("utf-8", "replace").splitlines() if line.strip()]
    except OSError as error:
        return f"(no log: {error.strerror})"
    errors = [line for line in lines if "error" in line.lower()]
    reason = (errors or lines or ["(nothing logged)"])[-1]
    return reason if len(reason) <= limit else reason[: limit - 3] + "..."


def _observe(
    config: RunConfig,
    duration_s: float,
    wall_limit_s: float,
    processes: dict[str, subprocess.Popen],
    log_paths: dict[str, Path],
    log: Callable[[str], None],
) -> dict[str, Any]:
    """Watch the run from a client node: one stability query, the spectra, the simulated time."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from tether_msgs.msg import Spectrum, TetherState
    from tether_msgs.srv import QueryStability
    from tether_msgs_py import conversions, names
    from tether_msgs_py.qos import STREAM_QOS

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("tether_demo", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    seen: dict[str, Any] = {"states": 0, "sim_time_s": 0.0, "spectrum": None}

    def on_state(msg: TetherState) -> None:
        seen["states"] += 1
        seen["sim_time_s"] = conversions.from_time(msg.header.stamp)

    def on_spectrum(msg: Spectrum) -> None:
        if msg.signal == "y_l":
            seen["spectrum"] = msg

    node.create_subscription(TetherState, names.STATE_TOPIC, on_state, STREAM_QOS)
    node.create_subscription(Spectrum, names.SPECTRUM_TOPIC, on_spectrum, STREAM_QOS)
    client = node.create_client(QueryStability, names.STABILITY_SERVICE)
    deadline = time.monotonic() + wall_limit_s

    def spin_until(condition: Callable[[], bool], what: str) -> None:
        while not condition():
            for key, process in processes.items():
                if process.poll() is not None:
                    raise DemoError(
                        f"{key} exited with status {process.returncode} while waiting for {what}: "
                        f"{child_reason(log_paths[key])} (log: {log_paths[key]})"
                    )
            if time.monotonic() > deadline:
                raise DemoError(f"timed out after {wall_limit_s:.0f} s waiting for {what}")
            executor.spin_once(timeout_sec=0.05)

    try:
        spin_until(lambda: client.service_is_ready() and seen["states"] > 0, "the stability service and the state")
        while True:  # the analysis may not have the latched configuration yet: ask again until it has
            future = client.call_async(QueryStability.Request(use_live_config=True, modes=10))
            spin_until(future.done, "the stability answer")
            answer = future.result()
            if answer.success or not answer.message.startswith(NO_LIVE_CONFIG):
                break
            retry_at = time.monotonic() + QUERY_RETRY_S
            spin_until(lambda at=retry_at: time.monotonic() >= at, "the analysis to receive the configuration")
        if not answer.success:
            raise DemoError(f"stability query failed: {answer.message}")
        log(f"stability: {answer.message}")
        spin_until(lambda: seen["sim_time_s"] >= duration_s, f"{duration_s:g} s of simulated time")
        t_end = time.monotonic() + 2.0  # one more spectrum of the full window
        while time.monotonic() < t_end:
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    report = answer.report
    spectrum = seen["spectrum"]
    peaks = sorted(spectrum.peak_frequencies_rad_s) if spectrum is not None else []
    return {
        "verdict": conversions.report_verdict(report),
        "nodes": int(report.nodes),
        "modes": conversions.report_modes(report),
        "equilibrium": {
            "x_l_m": report.x_l_m,
            "y_l_m": report.y_l_m,
            "tension_shuttle_N": report.tension_shuttle_n,
            "tension_subsatellite_N": report.tension_subsatellite_n,
        },
        "peaks": [float(p) for p in peaks],
        "sim_time_s": seen["sim_time_s"],
        "states": seen["states"],
    }


def _stop(processes: dict[str, subprocess.Popen], timeout_s: float = 15.0) -> None:
    """SIGINT, the recorder first so that it closes its bag; SIGKILL what does not exit."""
    for key in ("record", "analysis", "sim"):
        process = processes.get(key)
        if process is not None and process.poll() is None:
            process.send_signal(signal.SIGINT)
            try:
                process.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def bag_message_counts(bag: Path) -> dict[str, int]:
    """Messages per topic in a bag's MCAP file(s), from the summary (or a scan if it has none)."""
    from mcap.reader import make_reader

    counts: dict[str, int] = {}
    for path in sorted(bag.glob("*.mcap")):
        with path.open("rb") as stream:
            reader = make_reader(stream)
            summary = reader.get_summary()
            if summary is not None and summary.statistics is not None:
                for channel_id, count in summary.statistics.channel_message_counts.items():
                    topic = summary.channels[channel_id].topic
                    counts[topic] = counts.get(topic, 0) + count
                continue
        with path.open("rb") as stream:
            for _, channel, _ in make_reader(stream).iter_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
    if not counts:
        raise DemoError(f"no recording found in {bag}")
    return dict(sorted(counts.items()))
