"""`tether simulate --reel`, the reel specification of RunConfig and a reeled SimulationRunner."""

import json

import numpy as np
import pytest

from tether_analysis.cli import main as tether_main
from tether_sim.config import DEFAULT_MAX_REEL_RATE_M_S, ConfigError, RunConfig
from tether_sim.runner import SimulationRunner

SMALL = ["--nodes", "5", "--planar", "--length-km", "20"]


def simulate(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = tether_main(["simulate", *SMALL, *args])
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_reel_rate_reports_the_final_length(capsys, tmp_path):
    out_file = tmp_path / "history.csv"
    code, out, err = simulate(capsys, "--duration-s", "300", "--sample-s", "60", "--reel", "rate=2", "--json",
                              "--out", str(out_file))  # fmt: skip
    assert code == 0, err
    data = json.loads(out)
    final = data["final"]
    assert {"t_s", "length_m", "x_l_m", "y_l_m", "tension_min_N", "slack_nodes"} <= set(final)
    assert final["t_s"] == 300.0 and final["unstretched_length_m"] == pytest.approx(20600.0, rel=1e-9)
    assert final["reel_rate_m_s"] == pytest.approx(2.0) and 20600.0 < final["length_m"] < 20800.0
    assert data["integrator"] == "rosw3" and data["reel"] == "constant rate 2 m/s"
    assert data["equilibrium"]["stretched_length_m"] < 20200.0  # the equilibrium at the starting length
    history = np.genfromtxt(out_file, delimiter=",", names=True)
    assert history["unstretched_length_m"][0] == 20000.0
    assert history["length_m"][-1] == pytest.approx(final["length_m"], rel=1e-9)


@pytest.mark.parametrize(
    ("spec", "reason"),
    [
        ("rate=20", "beyond the deployer's limit 10 m/s"),
        ("rate=", "unknown spec"),
        ("rate=x", "expected rate=V"),
        ("spin=1", "unknown spec"),
        ("to=300,1", "outside (0, altitude = 200 km)"),
        ("to=0,1", "outside (0, altitude"),
        ("to=10,-1", "the profile's rate must be > 0"),
        ("tension=1,2,3", "expected tension=T_N,K_L,K_D,L_KM"),
        ("tension=-1,0,0,5", "must be >= 0"),
        ("exponential=0.01", "the starting rate k l0 = 200 m/s is beyond"),
        ("exponential=nan", "finite numbers"),
    ],
)
def test_bad_reel_specs_exit_2_with_one_line(capsys, spec, reason):
    code, _, err = simulate(capsys, "--duration-s", "10", "--reel", spec)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("tether: error: --reel: ")
    assert reason in lines[0]


def test_the_reel_needs_a_model_it_covers(capsys):
    code, _, err = simulate(capsys, "--duration-s", "10", "--reel", "rate=1", "--reading", "consistent")
    assert code == 2 and "the paper's reading (collocation) or the massless tether" in err
    code, _, err = simulate(capsys, "--duration-s", "10", "--reel", "rate=1", "--integrator", "etd2")
    assert code == 2 and "etd2 freezes the Jacobian" in err


def test_run_config_validates_the_reel():
    config = RunConfig().with_values({"nodes": 5})
    assert config.reel is None and config.max_reel_rate_m_s == DEFAULT_MAX_REEL_RATE_M_S
    reeled = config.with_reel("tension=30,0.01,4,10")
    assert reeled.reel.kind == "tension" and reeled.reel.rate_m_s == DEFAULT_MAX_REEL_RATE_M_S
    assert reeled.reel.target_length_m == 10000.0
    assert config.with_reel("to=90,3").reel.target_length_m == 90000.0
    assert config.with_reel("rate=12", max_reel_rate_m_s=15.0).reel.rate_m_s == 12.0
    assert config.with_reel("rate=1").with_reel(None).reel is None
    with pytest.raises(ConfigError, match="max_reel_rate_m_s: must be finite and > 0"):
        config.with_reel("rate=1", max_reel_rate_m_s=0.0)
    with pytest.raises(ConfigError, match="reel: rate=0 holds the length"):
        config.with_reel("rate=0")
    with pytest.raises(ConfigError, match="reel: a reeled tether takes no damping"):
        config.with_values({"damping_kg_s": 1.0}).with_reel("rate=1")


def test_a_reeled_runner_steps_and_reports_the_length():
    # paced (20 s a tick), not as fast as the budget allows: on the compiled kernel one unpaced tick retrieves the
    # whole tether
    config = RunConfig().with_values({"nodes": 5, "planar": True, "rate_factor": 200.0, "integrator": "dopri5"})
    runner = SimulationRunner(config.with_reel("rate=-3"))
    assert runner.fixed_model.reel is None and runner.model.reel is not None
    for _ in range(1000):  # a few ticks; a failure pauses the run and ends the loop
        if runner.sim_time_s >= 100.0 or runner.paused:
            break
        runner.advance(0.1, 0.5)
    assert runner.failure == "" and runner.sim_time_s >= 100.0
    snapshot = runner.snapshot()
    assert snapshot.unstretched_length_m == pytest.approx(80000.0 - 3.0 * snapshot.sim_time_s, rel=1e-9)
    assert snapshot.reel_rate_m_s == pytest.approx(-3.0)
    assert snapshot.s0_m[-1] == pytest.approx(snapshot.unstretched_length_m)
    fixed = SimulationRunner(config).snapshot()
    assert fixed.unstretched_length_m == 80000.0 and fixed.reel_rate_m_s == 0.0


@pytest.mark.parametrize(
    ("length_km", "spec", "reason"),
    [
        ("1", "to=20,5", "the profile pays out at up to 0.05 m/s^2, but the gravity gradient pulls the subsatellite "
                         "out at 3 omega^2 l = 0.0042 m/s^2 at l = 1 km: the tether would go slack at once"),
        ("1", "exponential=0.0025", "the exponential law pays out at l-dd = k^2 l = 0.00625 m/s^2"),
    ],
)
def test_a_payout_faster_than_the_gravity_gradient_pulls_is_refused_before_the_first_step(capsys, length_km, spec,
                                                                                          reason):  # fmt: skip
    """M (3 omega^2 l - a) would be the tension: negative from the start, a slack tether, not a run; the
    refusal names the physics and the shortest start that works (11.9 km for the profile's 0.05 m/s^2)."""
    code, out, err = simulate(capsys, "--length-km", length_km, "--duration-s", "10", "--reel", spec)
    assert code == 2 and out == "" and reason in err and "or longer" in err
    code, _, err = simulate(capsys, "--length-km", "12", "--duration-s", "10", "--reel", "to=20,5")
    assert code == 0, err
