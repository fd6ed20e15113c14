"""The sim serves tether/deploy (in process, through the `graph` fixture): a goal reels to its target with
feedback and succeeds; invalid goals are rejected, each with its reason; a goal is cancelled (hold) and a
reel command aborts one; goals that end differently one after the other each get their result, and the sim goes
on, also when the bookkeeping of a goal fails.  Assertions are on simulated time and states."""

import math

import pytest
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient
from rclpy.parameter import Parameter

from tether_msgs.action import Deploy
from tether_msgs.msg import ReelCommand
from tether_msgs_py import names
from tether_sim.nodes.sim import DEPLOY_TOLERANCE_M
from tether_sim.testing import reel_command, wait_for

from .reel_sims import BASE, TIMEOUT_S, ReelSim, stamp


class Deployer(ReelSim):
    """The reel tests' sim with a client of its tether/deploy action."""

    def __init__(self, graph, **overrides) -> None:
        super().__init__(graph, "deploy_client", **overrides)
        self.client = ActionClient(self.node, Deploy, names.DEPLOY_ACTION)
        assert self.client.wait_for_server(timeout_sec=10.0)

    def send(self, target_m: float, rate_m_s: float, feedback: list | None = None):
        """The goal handle once the server answered."""
        callback = feedback.append if feedback is not None else None
        future = self.client.send_goal_async(Deploy.Goal(target_length_m=target_m, max_rate_m_s=rate_m_s),
                                             feedback_callback=callback)  # fmt: skip
        wait_for(future.done, what="the goal's answer")
        return future.result()

    def result(self, handle):
        future = handle.get_result_async()
        wait_for(future.done, timeout_s=TIMEOUT_S, what="the goal's result")
        return future.result()


def test_a_goal_reels_to_its_target_with_feedback(graph):
    deployer = Deployer(graph)
    start = deployer.states[-1]
    target = start.length_m + 50.0
    feedback: list = []
    handle = deployer.send(target, 0.5, feedback)
    assert handle.accepted
    answer = deployer.result(handle)
    result = answer.result
    assert answer.status == GoalStatus.STATUS_SUCCEEDED, result.message
    assert abs(result.final_length_m - target) <= DEPLOY_TOLERANCE_M and result.message.startswith("reached")
    # 50 m at <= 0.5 m/s: at least 100 s; the smooth profile's approach (V / a = 50 s) ends it within 600 s
    assert 100.0 < result.duration_s < 600.0
    lengths = [f.feedback.length_m for f in feedback]
    assert len(lengths) > 5 and lengths == sorted(lengths) and lengths[-1] <= target + DEPLOY_TOLERANCE_M
    assert all(0.0 <= f.feedback.rate_m_s <= 0.5 + 1e-9 for f in feedback)
    assert max(f.feedback.tension_n for f in feedback) > 0.0
    pitches = [abs(f.feedback.pitch_rad) for f in feedback]
    assert result.peak_pitch_rad >= max(pitches) > 0.0  # the subsatellite leads while deploying
    print(f"deploy goal: 50 m in {result.duration_s:.0f} s, peak pitch {math.degrees(result.peak_pitch_rad):.3f} deg")
    wait_for(lambda: any(stamp(s) > stamp(start) + result.duration_s + 80.0 for s in deployer.states),
             timeout_s=TIMEOUT_S, what="80 s after the goal")  # fmt: skip
    after = [s for s in list(deployer.states) if stamp(s) > stamp(start) + result.duration_s + 60.0]
    assert after and all(s.reel_mode == ReelCommand.MODE_HOLD and abs(s.reel_rate_m_s) < 1e-3 for s in after)


def test_invalid_goals_are_rejected_with_the_reason(graph):
    deployer = Deployer(graph)
    altitude = deployer.sim.runner.config.parameters.altitude_m
    for target, rate, reason in [(0.0, 0.5, "outside (0, altitude"), (altitude, 0.5, "outside (0, altitude"),
                                 (math.nan, 0.5, "outside"), (11000.0, 20.0, "the deployer's limit"),
                                 (11000.0, -1.0, "max_rate_m_s")]:  # fmt: skip
        assert not deployer.send(target, rate).accepted, (target, rate)
        assert reason in deployer.log(f"{reason}"), reason
    deployer.sim.set_parameters([Parameter("reel_brake", value=True)])
    assert not deployer.send(11000.0, 0.5).accepted
    deployer.log("the brake is on")
    deployer.sim.set_parameters([Parameter("reel_brake", value=False), Parameter("damping_kg_s", value=2.0)])
    assert not deployer.send(11000.0, 0.5).accepted
    assert "takes no damping" in deployer.log("cannot reel")


def test_a_second_goal_is_rejected_and_a_goal_is_cancelled_to_hold(graph):
    deployer = Deployer(graph)
    first = deployer.send(10500.0, 0.5)
    assert first.accepted
    assert not deployer.send(10200.0, 0.5).accepted
    deployer.log("another deploy goal is running")
    t0 = stamp(deployer.states[-1])
    wait_for(lambda: stamp(deployer.states[-1]) > t0 + 100.0, timeout_s=TIMEOUT_S, what="100 s of the goal")
    cancelling = first.cancel_goal_async()
    wait_for(cancelling.done, what="the cancel's answer")
    answer = deployer.result(first)
    assert answer.status == GoalStatus.STATUS_CANCELED and answer.result.message.startswith("cancelled: holding")
    assert 10000.0 < answer.result.final_length_m < 10500.0 and answer.result.duration_s > 100.0
    t1 = stamp(deployer.states[-1])
    wait_for(lambda: stamp(deployer.states[-1]) > t1 + 150.0, timeout_s=TIMEOUT_S, what="150 s of holding")
    late = [s for s in list(deployer.states) if stamp(s) > t1 + 100.0]
    assert all(s.reel_mode == ReelCommand.MODE_HOLD and abs(s.reel_rate_m_s) < 1e-3 for s in late)
    again = deployer.send(10100.0, 0.5)  # the server takes goals again
    assert again.accepted
    deployer.command(reel_command("hold"))
    answer = deployer.result(again)
    assert answer.status == GoalStatus.STATUS_ABORTED
    assert answer.result.message == "aborted: a reel command (hold 0) took over the reel"


def test_a_deploy_goal_across_processes_through_the_kit(tether_suite):
    suite = tether_suite(sim={**BASE, "rate_factor": 100.0}, analysis=False, record=False)
    start = suite.wait_for_state()
    feedback: list = []
    handle = suite.send_deploy_goal(start.length_m - 20.0, 0.5, feedback=feedback)  # a retrieval
    assert handle.accepted
    answer = suite.deploy_result(handle, timeout_s=TIMEOUT_S)
    assert answer.status == GoalStatus.STATUS_SUCCEEDED, answer.result.message
    assert abs(answer.result.final_length_m - (start.length_m - 20.0)) <= DEPLOY_TOLERANCE_M
    assert feedback and all(f.feedback.rate_m_s <= 1e-9 for f in feedback)


def end_goal(deployer: Deployer, outcome: str) -> float:
    """A goal of the sim ended as `outcome` ("succeed": 5 m out; "cancel" or "abort", by a reel command: once
    it reels, of a goal 500 m out), its result checked; the simulated time of the last state after it."""
    start = deployer.states[-1]
    target = start.length_m + (5.0 if outcome == "succeed" else 500.0)
    handle = deployer.send(target, 0.5)
    assert handle.accepted, outcome
    if outcome != "succeed":
        deployer.applied(ReelCommand.MODE_RATE, stamp(start))
        if outcome == "cancel":
            wait_for(handle.cancel_goal_async().done, what="the cancel's answer")
        else:
            deployer.command(reel_command("hold"))
    answer = deployer.result(handle)
    status, message = {"succeed": (GoalStatus.STATUS_SUCCEEDED, "reached"),
                       "cancel": (GoalStatus.STATUS_CANCELED, "cancelled: holding"),
                       "abort": (GoalStatus.STATUS_ABORTED, "aborted: a reel command")}[outcome]  # fmt: skip
    assert answer.status == status and answer.result.message.startswith(message), (outcome, answer.result.message)
    if outcome == "succeed":
        assert abs(answer.result.final_length_m - target) <= DEPLOY_TOLERANCE_M
    return stamp(deployer.states[-1])


@pytest.mark.parametrize("first, second", [("succeed", "cancel"), ("cancel", "succeed"), ("abort", "succeed")])
def test_goals_ending_differently_one_after_the_other(graph, first, second):
    # a goal's end was logged by one call site at INFO or WARN, which rclpy refuses: the second outcome raised in
    # the tick, which paused the sim and left that goal without a result and the server rejecting every goal
    deployer = Deployer(graph, rate_factor=400.0)
    end_goal(deployer, first)
    t = end_goal(deployer, second)
    wait_for(lambda: stamp(deployer.states[-1]) > t + 50.0, timeout_s=TIMEOUT_S, what="states after the goals")
    assert not deployer.sim.runner.failure and not deployer.sim.runner.paused
    end_goal(deployer, "succeed")  # the server takes goals again, and they end
    assert not any("internal error" in line or "paused" in line for line in deployer.logs)


def test_a_failure_of_the_goals_bookkeeping_aborts_the_goal_not_the_tick(graph):
    deployer = Deployer(graph, rate_factor=400.0)

    def lost(_snap) -> None:
        raise RuntimeError("feedback lost")

    deployer.sim._deploy_feedback = lost  # raises in the tick, at the goal's first state
    handle = deployer.send(deployer.states[-1].length_m + 500.0, 0.5)
    assert handle.accepted
    answer = deployer.result(handle)
    assert answer.status == GoalStatus.STATUS_ABORTED
    assert answer.result.message == ("aborted: internal error in the deploy goal's bookkeeping: "
                                     "RuntimeError('feedback lost')")  # fmt: skip
    deployer.log("internal error in the deploy goal's bookkeeping")
    del deployer.sim._deploy_feedback
    t = stamp(deployer.states[-1])
    states = [s for s in deployer.until(t + 100.0) if stamp(s) > t + 60.0]  # the reel holds
    assert all(s.reel_mode == ReelCommand.MODE_HOLD and abs(s.reel_rate_m_s) < 1e-3 for s in states)
    assert not deployer.sim.runner.paused
    end_goal(deployer, "succeed")
