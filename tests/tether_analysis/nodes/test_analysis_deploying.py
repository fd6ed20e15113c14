"""Across processes, through the kit: a mission node asks "is it stable here?" while the sim deploys, and is
answered at the current length."""

import re
from itertools import pairwise

from tether_msgs.msg import TetherState

#: 10 km / 1000 kg at rest in its equilibrium, planar, N = 8: a small, fast sim.
SIM = {"rate_factor": 200.0, "publish_rate_hz": 20.0, "nodes": 8, "planar": True, "length_m": 10000.0,
       "subsatellite_mass_kg": 1000.0, "tip_velocity_m_s": [0.0, 0.0]}  # fmt: skip
RATE_M_S = 2.0
TRAVEL_M = 20_000.0  # 10^4 s of simulated time at 2 m/s: deploying still when the test ends
TIMEOUT_S = 120.0


def stamp(msg: TetherState) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def test_a_query_while_deploying_answers_at_the_current_length(tether_suite):
    suite = tether_suite(sim=SIM)
    start = suite.wait_for_state()
    handle = suite.send_deploy_goal(start.length_m + TRAVEL_M, RATE_M_S)
    assert handle.accepted
    # under way: the rate follower reaches 2 m/s after 200 s at the deployer's 0.01 m/s^2
    suite.wait_for(lambda s: s.length_m > start.length_m + 20.0, "20 m deployed", timeout_s=TIMEOUT_S)
    before = suite.states[-1]
    answer = suite.query_stability(modes=4, timeout_s=TIMEOUT_S)
    after = suite.states[-1]
    assert answer.success, answer.message
    analysed = answer.report.config.length_m
    kilometres = float(re.search(r"at l = ([0-9.]+) km \(the current length\)", answer.message).group(1))
    assert abs(kilometres * 1e3 - analysed) <= 0.5, (answer.message, analysed)
    assert analysed > start.length_m + 20.0 and answer.report.config.nodes == 8
    assert answer.report.nodes >= 16  # the grid --nodes auto chose
    # the analysis node's latest state when it took the query: between the ones this client saw before and
    # after, give or take one state's travel (the two subscribers need not see a state at the same instant)
    recent = suite.states[-10:]  # a copy: the list grows meanwhile
    spacing_s = max(stamp(b) - stamp(a) for a, b in pairwise(recent))
    slack_m = RATE_M_S * spacing_s
    seen = (before.length_m, analysed, after.length_m)
    assert before.length_m - slack_m <= analysed <= after.length_m + slack_m, seen
    assert suite.states[-1].length_m < start.length_m + TRAVEL_M  # still deploying
