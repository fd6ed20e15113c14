"""The example mission node beside the suite, through the launch-free kit only (tether_sim.testing): it deploys
the tether 100 m to its target, reports it, and the recorded bag shows the commands and the lengths."""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

from tether_msgs.msg import ReelCommand

EXAMPLE = Path(__file__).resolve().parents[1]
#: 10 km / 1000 kg at rest in its equilibrium, planar, N = 10: a small, fast sim.
SIM = {"rate_factor": 25.0, "publish_rate_hz": 20.0, "nodes": 10, "planar": True, "length_m": 10000.0,
       "subsatellite_mass_kg": 1000.0, "tip_velocity_m_s": [0.0, 0.0]}  # fmt: skip
TOLERANCE_M = 1.0  # the controller's tolerance_m: it holds once within it
OVERSHOOT_BOUND_M = 5.0  # none without delays (tau >= V_max / a); a late command passes a little
TIMEOUT_S = 180.0  # wall time for about 400 s of simulated time on a loaded machine


def stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def test_the_controller_deploys_to_its_target(tether_suite, processes, monkeypatch):
    suite = tether_suite(sim=SIM, analysis=False, record=True)
    start = suite.wait_for_state()
    target = start.length_m + 100.0
    # the node as `python -m` runs it from its source folder (`ros2 run deploy_controller deploy_controller` once
    # the package is installed)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(EXAMPLE), os.environ.get("PYTHONPATH")])))
    controller = processes.command(
        "deploy_controller",
        [sys.executable, "-m", "deploy_controller.controller", "--ros-args", "-p", f"target_length_m:={target}"],
    )
    line = controller.wait_line(lambda text: "target reached" in text, "the controller's report", timeout_s=TIMEOUT_S)
    reached_s = float(re.search(r"at t = ([0-9.]+) s", line).group(1))
    settled = suite.wait_for(lambda s: stamp(s) > reached_s + 60.0, "60 s after the report", timeout_s=TIMEOUT_S)
    assert settled.reel_mode == ReelCommand.MODE_HOLD and abs(settled.reel_rate_m_s) < 1e-3
    # the brake stops the reel within centimetres of where the hold arrived; the hold arrives once the controller
    # is within its tolerance, plus what a late command passes (OVERSHOOT_BOUND_M, asserted on the bag below)
    held = next(s for s in suite.states if s.reel_mode == ReelCommand.MODE_HOLD and stamp(s) >= reached_s)
    assert abs(settled.length_m - held.length_m) <= 0.1
    assert target - TOLERANCE_M - 0.1 <= settled.length_m <= target + OVERSHOOT_BOUND_M
    assert controller.stop() == 0
    bag = suite.bag()
    states = bag.messages("/tether/state")
    lengths = [s.length_m for s in states]
    # at most a little past the target: a controller that a loaded machine holds up for a moment acts late
    # (one wall second is 25 s of simulated time here)
    assert lengths[0] == start.length_m and max(lengths) <= target + OVERSHOOT_BOUND_M
    commands = bag.messages("/tether/reel_command")
    modes = [c.mode for c in commands]
    assert modes[0] == ReelCommand.MODE_RATE and modes[-1] == ReelCommand.MODE_HOLD
    # 0 -> 0.5 m/s at the deployer's 0.01 m/s^2 (50 s), then the proportional approach (tau = 60 s) from 30 m
    # timed from the first state that moved (the recorder may match the controller's publisher after its first
    # commands: a volatile topic is not replayed)
    moving = next(s for s in states if s.length_m > start.length_m + 1e-3)
    duration_s = reached_s - stamp(moving)
    print(f"deploy_controller: 100 m deployed in {duration_s:.0f} s of simulated time")
    assert 100.0 / 0.5 < duration_s < 600.0
    assert all(abs(c.value) <= 0.5 for c in commands if c.mode == ReelCommand.MODE_RATE)
    first_hold = modes.index(ReelCommand.MODE_HOLD)
    assert set(modes[first_hold:]) == {ReelCommand.MODE_HOLD}  # it holds once there
