"""The `tether` console script, run as a user runs it."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

TETHER = str(Path(sys.executable).with_name("tether"))


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([TETHER, *args], capture_output=True, text=True, timeout=120)


def test_equilibrium_json_contract():
    result = run("equilibrium", "--length-km", "80", "--mass-kg", "1000", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    eq = data["equilibrium"]
    for key in ("x_l_m", "y_l_m", "tension_shuttle_N", "tension_subsatellite_N"):
        assert isinstance(eq[key], float)
    assert set(data["products"]) == {"Pi_M", "Pi_S", "Pi_R", "Pi_l", "Pi_A", "Pi_C", "Pi_omega", "Pi_d"}
    assert 81e3 < eq["x_l_m"] < 82e3 and eq["y_l_m"] > 0
    assert data["products"]["Pi_M"] == pytest.approx(0.4608)


def test_equilibrium_flags_reach_the_model():
    bare = json.loads(run("equilibrium", "--tether-cd", "0", "--sat-cd", "0", "--json").stdout)
    assert bare["equilibrium"]["y_l_m"] == pytest.approx(0.0, abs=1e-6)
    local = json.loads(
        run("equilibrium", "--nodes", "30", "--stencil", "3", "--distribution", "uniform", "--json").stdout
    )
    assert local["discretization"] == {"nodes": 30, "stencil": 3, "distribution": "uniform"}
    damped = json.loads(run("equilibrium", "--damping", "2", "--area", "2", "--json").stdout)
    assert damped["parameters"]["damping_kg_s"] == 2.0 and damped["parameters"]["subsatellite_area_m2"] == 2.0


def test_equilibrium_human_output():
    result = run("equilibrium", "--length-km", "40", "--mass-kg", "250")
    assert result.returncode == 0
    assert "tension_shuttle_N" in result.stdout and "Pi_S" in result.stdout


@pytest.mark.parametrize(
    ("args", "reason"),
    [
        (["equilibrium", "--mass-kg", "-5"], "subsatellite_mass_kg: must be > 0"),
        (["equilibrium", "--length-km", "0"], "length_m: must be > 0"),
        (["equilibrium", "--length-km", "nan"], "must be finite"),
        (["equilibrium", "--length-km", "150"], "reaches below 80 km"),
        (["equilibrium", "--unknown-flag"], "unrecognized arguments"),
        (["equilibrium", "--nodes", "2"], "nodes"),
        (["equilibrium", "--reading", "consistent", "--stencil", "3"], "global stencil"),
        (["simulate", "--duration-s", "-1"], "--duration-s: must be > 0"),
        (["simulate", "--duration-s", "10", "--perturb", "spin=1,2"], "unknown kind"),
        (["simulate", "--duration-s", "10", "--out", "history.txt"], "unknown format"),
        (["bogus"], "invalid choice"),
    ],
)
def test_bad_arguments_exit_non_zero_with_one_line(args, reason, tmp_path):
    result = subprocess.run([TETHER, *args], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tether: error: ")
    assert reason in lines[0]


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_simulate_writes_the_time_history(tmp_path, suffix):
    out = tmp_path / f"history{suffix}"
    result = run(
        "simulate",
        "--duration-s",
        "300",
        "--sample-s",
        "30",
        "--perturb",
        "velocity=0,0.2",
        "--out",
        str(out),
        "--json",
    )
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["history"]["samples"] == 11
    assert summary["history"]["y_l_excursion_m"] > 1.0
    if suffix == ".csv":
        data = np.genfromtxt(out, delimiter=",", names=True)
        assert data["time_s"][-1] == pytest.approx(300.0)
        assert data["y_l_m"][0] == pytest.approx(summary["equilibrium"]["y_l_m"])
    else:
        data = np.load(out)
        assert data["states"].shape[0] == 11


def test_help_everywhere():
    for args in ([], ["equilibrium"], ["simulate"]):
        result = run(*args, "--help")
        assert result.returncode == 0 and "usage: tether" in result.stdout
