"""The `tether` console script, run as a user runs it (and in process, where only the flags' handling is tested)."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tether_analysis.cli import main as tether_main

#: A map point's Newton starts from its neighbour's equilibrium, `tether eigen`'s from the straight guess: the
#: same root to Newton's tolerance, the first mode's real part to this fraction of |lambda|.
ROUND_OFF = 1e-10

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


def test_eigen_json_contract():
    result = run("eigen", "--length-km", "80", "--mass-kg", "1000", "--modes", "5", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert isinstance(data["stable"], bool) and data["stable"] is False  # Table 3: 80 km / 1000 kg grows
    assert data["verdict"] == "unstable" and data["nodes"] == 16  # --nodes auto: resolved on its first grid
    assert len(data["modes"]) == 5
    for mode in data["modes"]:
        assert set(mode) == {"real", "imag", "kind", "plane", "resolved"}
        assert mode["kind"] in ("pendular", "longitudinal", "transverse") and mode["plane"] in ("in", "out")
    imags = [m["imag"] for m in data["modes"]]
    assert imags == sorted(imags) and imags[0] >= 0
    assert data["modes"][0]["imag"] == pytest.approx(2.03e-3, rel=0.01)
    assert set(data["equilibrium"]) == {"x_l_m", "y_l_m", "tension_shuttle_N", "tension_subsatellite_N"}


def test_eigen_human_output_and_bad_modes(tmp_path):
    result = run("eigen", "--length-km", "40", "--mass-kg", "250", "--damping", "2", "--modes", "20")
    assert result.returncode == 0 and "stable" in result.stdout and "longitudinal" in result.stdout
    assert " out " in result.stdout and " in " in result.stdout  # the plane column
    bad = run("eigen", "--modes", "0")
    assert bad.returncode == 2 and bad.stderr.startswith("tether: error: --modes")


def test_eigen_says_when_it_lists_fewer_modes_than_asked():
    absurd = run("eigen", "--modes", "100000", "--json", "--nodes", "20")
    assert absurd.returncode == 2 and absurd.stdout == ""
    assert absurd.stderr.strip() == "tether: error: --modes: this model has at most 114 modes (N = 20), got 100000"
    auto = run("eigen", "--modes", "100000", "--json")
    assert auto.returncode == 2 and auto.stderr.strip() == (
        "tether: error: --modes: this model has at most 690 modes (N = 116, the most --nodes auto takes), got 100000")
    fewer = run("eigen", "--modes", "100", "--json", "--nodes", "20")
    assert fewer.returncode == 0, fewer.stderr
    listed = len(json.loads(fewer.stdout)["modes"])  # stdout stays the JSON contract
    assert listed < 100
    assert (
        fewer.stderr.strip() == f"tether eigen: note: --modes 100: the model has {listed} modes (N = 20; more "
        "nodes give more), all listed"
    )
    exact = run("eigen", "--modes", str(listed), "--json", "--nodes", "20")
    assert exact.returncode == 0 and exact.stderr == ""


def test_a_blow_up_is_reported_in_seconds():
    """Uniform nodes with L = 5 carry a spurious growing mode (README): rk4 stops on the material's bounds
    (core.guards) or a non-finite state, whichever comes first."""
    result = run("simulate", "--nodes", "30", "--stencil", "5", "--distribution", "uniform", "--duration-s", "2e5")
    assert result.returncode == 2
    reason = result.stderr.strip()
    assert re.fullmatch(
        r"tether: error: rk4: (non-finite state|implausible state: .*) at t = [0-9.e+]+ s( after \d+ steps "
        r"\(step too large\?\))?",
        reason,
    )
    t = float(reason.split("t = ")[1].split(" s")[0])
    assert 500 < t < 2e5  # seconds of simulated time, not the solver's dimensionless time (~1e-3 of it)


def test_map_writes_csv_and_plot(tmp_path):
    out, plot = tmp_path / "map.csv", tmp_path / "map.png"
    result = run(
        "map",
        "--length-km",
        "30:90:3",
        "--mass-kg",
        "250:1000:3",
        "--jobs",
        "1",
        "--out",
        str(out),
        "--plot",
        str(plot),
    )
    assert result.returncode == 0, result.stderr
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert data.size == 9 and np.all(np.isfinite(data["first_real_1_s"]))
    assert plot.stat().st_size > 10_000
    assert run("map", "--length-km", "0:1:x", "--mass-kg", "100").returncode == 2


def test_paper_quick_writes_tables_and_figures(tmp_path):
    result = run("paper", "--out", str(tmp_path), "--quick", "--jobs", "2")
    assert result.returncode == 0, result.stderr
    for name in ("table3.md", "table3.csv", "table4.md", "table4.csv", "deviations.md"):
        assert (tmp_path / name).stat().st_size > 100
    for k in range(2, 9):  # each figure as vector PDF and 200-dpi PNG
        (png,) = tmp_path.glob(f"fig{k}_*.png")
        assert png.with_suffix(".pdf").read_bytes().startswith(b"%PDF"), k
        with Image.open(png) as image:
            assert image.info["dpi"] == pytest.approx((200, 200), abs=0.01), k
    assert "Table 3" in result.stdout and "Fig. 8" in result.stdout
    # every finding comes with a sentence on its cause or on what is open, not only its number
    findings = [line for line in (tmp_path / "deviations.md").read_text().splitlines() if line.startswith("- ")]
    assert len(findings) >= 9
    for line in findings[:-1]:
        assert len(line.split(". ")) >= 2 and len(line) > 150, line


def test_ctrl_c_stops_a_run_with_one_line():
    """SIGINT during a long simulation: exit status 130 and one line, no traceback (the interrupt may
    land inside a compiled loop, where it surfaces wrapped by numba's dispatcher)."""
    import signal
    import time

    # without drag nor damping the run is neutral: it neither ends nor blows up before the signal, however
    # slow the machine (with drag this case grows and stops at the tether's elongation at break)
    process = subprocess.Popen(
        [TETHER, "simulate", "--length-km", "80", "--mass-kg", "1000", "--no-tether-drag", "--no-sat-drag",
         "--damping", "0", "--duration-s", "1e9", "--sample-s", "1e3", "--nodes", "30", "--stencil", "3",
         "--distribution", "uniform"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        time.sleep(4.0)  # past start-up, into the integration
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=60)
    finally:  # never left running (it would not end by itself)
        process.kill()
        process.wait()
    assert process.returncode == 130, stderr
    assert stderr.strip() == "tether: interrupted"


def test_damping_model_on_every_model_command():
    """--damping-model reaches the model: with c s-dot the unresolved top of the spectrum grows, with
    Kelvin-Voigt nothing does (eigen --json keeps max_real_1_s and max_real_unresolved_1_s).  Without drag
    the out-of-plane modes are neutral (their strain rate is of second order in z): round-off, 1e-17 1/s."""
    common = ("--damping", "2", "--nodes", "16", "--no-tether-drag", "--no-sat-drag", "--json")
    eigen = {m: json.loads(run("eigen", *common, "--damping-model", m).stdout) for m in ("paper", "kelvin_voigt")}
    assert eigen["paper"]["max_real_unresolved_1_s"] > 0 and eigen["kelvin_voigt"]["max_real_unresolved_1_s"] < 1e-15
    assert all(isinstance(e["max_real_1_s"], float) for e in eigen.values())
    for command in ("equilibrium", "simulate"):
        extra = ("--duration-s", "20") if command == "simulate" else ()
        data = json.loads(run(command, *common, *extra, "--damping-model", "paper").stdout)
        assert data["options"]["damping_model"] == "paper"
        default = json.loads(run(command, *common, *extra).stdout)
        assert default["options"]["damping_model"] == "kelvin_voigt"
    grid = ("--length-km", "80", "--mass-kg", "1000", "--damping", "2", "--nodes", "8", "--jobs", "1")
    assert run("map", *grid, "--damping-model", "paper").returncode == 0
    bad = run("map", *grid, "--damping-model", "maxwell")
    assert bad.returncode == 2 and "invalid choice" in bad.stderr


def test_simulate_json_reports_the_end_state_the_smallest_tension_and_slack():
    taut = json.loads(run("simulate", "--duration-s", "100", "--sample-s", "10", "--json").stdout)
    assert set(taut["final"]) >= {"t_s", "length_m", "x_l_m", "y_l_m", "tension_min_N", "slack_nodes"}
    assert taut["final"]["t_s"] == 100.0 and 81e3 < taut["final"]["length_m"] < 82e3
    history = taut["history"]
    assert 0 < history["tension_min_N"] <= history["tension_shuttle_min_N"]
    assert history["slack_node_samples"] == 0 and taut["integrator"] == "rk4"
    kicked = ("--length-km", "10", "--mass-kg", "200", "--perturb", "velocity=-1,0", "--no-tether-drag")
    kicked = (*kicked, "--no-sat-drag")
    slack = json.loads(run("simulate", *kicked, "--reading", "consistent", "--duration-s", "40", "--json").stdout)
    assert slack["history"]["slack_node_samples"] > 0 and slack["history"]["tension_min_N"] == 0.0


def _refused_or_plausible(result: subprocess.CompletedProcess, length_m: float = 80e3) -> str:
    """Exit 2 with one line naming the reason, or exit 0 with a physically plausible history."""
    if result.returncode == 0:
        history = json.loads(result.stdout)["history"]
        assert history["y_l_excursion_m"] < length_m and history["tension_shuttle_max_N"] < 826.0, history
        assert history["tension_shuttle_min_N"] > -826.0, history
        return "ran"
    assert result.returncode == 2 and result.stdout == "", result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("tether: error: "), result.stderr
    return lines[0]


# local stencils with the paper's damping term, c s-dot (13-21 km excursions and +-17 kN, with exit 0)
LOCAL_DAMPED = ("--damping", "2", "--damping-model", "paper", "--stencil", "3")


@pytest.mark.parametrize(
    ("flags", "reason", "must_refuse"),
    [
        # the rational RK at its default step diverges (y_l reached 8.7e7 m over an orbit, with exit 0): its
        # error estimate refuses it first
        (("--integrator", "rational_rk", "--perturb", "velocity=0.2,0.5"), "rational_rk: estimated position error",
         True),
        ((*LOCAL_DAMPED, "--distribution", "uniform", "--integrator", "radau"), "radau: ", True),
        ((*LOCAL_DAMPED, "--distribution", "uniform", "--integrator", "dopri5"), "dopri5: ", True),
        ((*LOCAL_DAMPED, "--integrator", "rk4"), "rk4: ", True),
        # the dissipative (default) damping on the same grid: refused or physical, never garbage
        (("--damping", "2", "--stencil", "3", "--integrator", "rk4"), "rk4: ", False),
    ],
)
def test_simulate_refuses_what_it_cannot_integrate(flags, reason, must_refuse):
    result = run("simulate", "--length-km", "80", "--mass-kg", "1000", "--duration-s", "5310", "--json", *flags)
    outcome = _refused_or_plausible(result)
    assert outcome != "ran" or not must_refuse
    assert outcome == "ran" or outcome.startswith(f"tether: error: {reason}"), outcome


def in_process(capsys, *args: str) -> tuple[int, str, str]:
    """`tether ARGS` in this process (the flag handling and the model are the installed command's)."""
    try:
        code = tether_main(list(args))
    except SystemExit as exit_:  # argparse
        code = exit_.code
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("args", "reason"),
    [
        (["eigen", "--atmosphere", "msis00"], "argument --atmosphere: invalid choice"),
        (["eigen", "--atmosphere", "nrlmsis", "--f107", "20"], "--f107: must be in [50, 400] sfu"),
        (["equilibrium", "--f107a", "100"], "--f107a: an nrlmsis input; give --atmosphere nrlmsis"),
        (["simulate", "--duration-s", "10", "--atmosphere", "nrlmsis", "--ap", "401"], "--ap: must be in [0, 400]"),
        (["map", "--length-km", "80", "--mass-kg", "1000", "--atmosphere", "nrlmsis", "--time-utc", "noon"],
         "--time-utc: not an ISO 8601"),
        (["eigen", "--atmosphere", "nrlmsis", "--longitude-deg", "nan"], "argument --longitude-deg: must be finite"),
        (["solar", "--longitude-deg", "200"], "--longitude-deg: must be in [-180, 180]"),
        (["solar", "--nodes", "2"], "--nodes: N must be an integer in [3, 400]"),
    ],
)
def test_bad_atmosphere_flags_exit_2_naming_the_flag(capsys, args, reason):
    code, out, err = in_process(capsys, *args)
    lines = err.strip().splitlines()
    assert code == 2 and not out and len(lines) == 1 and lines[0].startswith("tether: error: "), err
    assert reason in lines[0]


def test_atmosphere_flags_reach_the_model(capsys):
    flags = ["--atmosphere", "nrlmsis", "--f107", "250", "--f107a", "240", "--ap", "45", "--time-utc",
             "2003-10-29T07:00:00+01:00", "--longitude-deg", "-30", "--nodes", "10", "--json"]  # fmt: skip
    code, out, err = in_process(capsys, "equilibrium", *flags)
    assert code == 0, err
    result = json.loads(out)
    assert result["options"]["atmosphere"] == {"model": "nrlmsis", "f107": 250.0, "f107a": 240.0, "ap": 45.0,
                                               "time_utc": "2003-10-29T06:00:00", "longitude_deg": -30.0}  # fmt: skip
    paper = json.loads(in_process(capsys, "equilibrium", "--nodes", "10", "--json")[1])
    assert paper["options"]["atmosphere"]["model"] == "ussa1976"
    assert result["equilibrium"]["y_l_m"] != paper["equilibrium"]["y_l_m"]  # the drag differs


def test_solar_table_prints_every_case_in_every_atmosphere(capsys):
    code, out, err = in_process(capsys, "solar", "--nodes", "8", "--json")
    assert code == 0, err
    table = json.loads(out)
    assert list(table["atmospheres"]) == ["ussa1976", "minimum", "mean", "maximum"]
    assert [table["atmospheres"][k]["f107"] for k in ("minimum", "mean", "maximum")] == [65.0, 140.0, 250.0]
    assert len(table["rows"]) == 8
    for row in table["rows"]:
        assert set(row["first"]) == set(table["atmospheres"])
        assert all(isinstance(cell["stable"], bool) and cell["imag_rad_s"] > 0 for cell in row["first"].values())
    code, out, _ = in_process(capsys, "solar", "--nodes", "8")
    assert code == 0 and "F10.7 = 250" in out and len(out.splitlines()) == 4 + 1 + 8


def test_a_map_over_f107_is_the_single_nrlmsis_analyses(capsys, tmp_path):
    """tether map --f107 A,B with nrlmsis: each point's first in-plane mode is `tether eigen`'s there, to
    the equilibrium's tolerance (a map point's Newton starts from its neighbour's equilibrium: the real
    parts agree to ROUND_OFF |lambda|)."""
    import xarray as xr

    store = tmp_path / "map.zarr"
    grid = ["--length-km", "40,80", "--f107", "70,250", "--atmosphere", "nrlmsis", "--nodes", "8"]
    code, _, err = in_process(capsys, "map", *grid, "--jobs", "1", "--out", str(store))
    assert code == 0, err
    points = xr.open_zarr(store)
    assert points.attrs["parameters"] == ["length_km", "f107"] and points.sizes["point"] == 4
    for length, f107, real in zip(points["length_km"].values, points["f107"].values,
                                  points["first_real_1_s"].values, strict=True):  # fmt: skip
        point = ["--length-km", f"{length:g}", "--atmosphere", "nrlmsis", "--f107", f"{f107:g}", "--damping", "0"]
        code, out, err = in_process(capsys, "eigen", *point, "--nodes", "8", "--modes", "4", "--json")
        assert code == 0, err
        first = next(mode for mode in json.loads(out)["modes"] if mode["plane"] == "in")
        assert abs(real - first["real"]) <= ROUND_OFF * abs(complex(first["real"], first["imag"])), (
            length, f107)  # fmt: skip
    assert len(set(points["first_real_1_s"].values[:2])) == 2  # F10.7 changes the growth rate


@pytest.mark.parametrize(
    ("args", "reason"),
    [
        (["map", "--f107", "70:250:3", "--nodes", "8"], "--f107: f107 is an nrlmsis input; give --atmosphere nrlmsis"),
        (["map", "--ap", "500", "--atmosphere", "nrlmsis", "--nodes", "8"], "ap: must be in [0, 400]"),
        (["sweep", "--grid", "f107a=70:250:3", "--nodes", "8"], "--grid: f107a is an nrlmsis input"),
        (["sweep", "--grid", "f107=70:250:3", "--atmosphere", "nrlmsis", "--f107", "100"],
         "--grid: f107 is given by --f107 too"),
        (["montecarlo", "--runs", "2", "--duration-s", "10", "--draw", "ap=uniform:0:50"], "--draw: ap is an nrlmsis"),
    ],
)
def test_solar_indices_are_swept_with_nrlmsis_only(capsys, args, reason):
    code, out, err = in_process(capsys, *args)
    lines = err.strip().splitlines()
    assert code == 2 and not out and len(lines) == 1 and reason in lines[0], err


def test_demo_text_lists_each_mode_with_its_plane():
    """`tether demo`'s mode table has the plane column `tether eigen` has (the modes as --json gives them)."""
    from tether_analysis.cli import demo_mode_lines

    modes = [{"real": 3.3e-6, "imag": 2.0258e-3, "kind": "pendular", "plane": "in"},
             {"real": -1e-7, "imag": 2.3667e-3, "kind": "pendular", "plane": "out"}]  # fmt: skip
    header, inner, outer = demo_mode_lines(modes, [2.03e-3], 80000.0)
    assert header.split()[:6] == ["mode", "n", "[1/s]", "phi", "[rad/s]", "plane"]
    assert inner.split()[3:5] == ["in", "pendular"] and inner.endswith("2.0300e-03 rad/s")
    assert outer.split()[3:5] == ["out", "pendular"] and outer.endswith("none within 2 bins")


def test_every_output_of_a_map_gives_the_same_verdicts(capsys, tmp_path):
    """A map in a dense atmosphere at N = 16, where growing modes fail the resolution check (the former
    summary, store and first-mode sign disagreed: 361, 350 and 401 unstable points of one 25 x 25 map): the
    printed counts, the store's `verdict` (with its flag meanings), the CSV's verdict column, the plot's
    unresolved markers and `tether eigen --nodes 16` at each point say the same."""
    import matplotlib.pyplot as plt
    import xarray as xr

    from tether_analysis.core import VERDICTS
    from tether_analysis.paper import figures

    store, csv = tmp_path / "map.zarr", tmp_path / "map.csv"
    flags = ["--altitude-km", "220", "--atmosphere", "nrlmsis", "--f107", "65", "--f107a", "65", "--ap", "0",
             "--nodes", "16"]  # fmt: skip
    grid = ["--length-km", "60:130:3", "--mass-kg", "250,1000"]
    marked = []
    original = figures._mark_unresolved

    def spy(ax, x, y, verdict):
        marked.append(int(np.sum(verdict == VERDICTS.index("unresolved"))))
        original(ax, x, y, verdict)

    figures._mark_unresolved = spy
    try:
        code, out, err = in_process(capsys, "map", *grid, *flags, "--jobs", "1", "--out", str(store),
                                    "--plot", str(tmp_path / "map.png"))  # fmt: skip
    finally:
        figures._mark_unresolved = original
        plt.close("all")
    assert code == 0, err
    points = xr.open_zarr(store)
    verdicts = [VERDICTS[v] for v in points["verdict"].values]
    assert points["verdict"].attrs["flag_meanings"] == "stable unstable unresolved"
    assert points["verdict"].attrs["flag_values"] == [0, 1, 2]
    counts = {v: verdicts.count(v) for v in VERDICTS}
    assert f"6 points, {counts['unstable']} unstable, {counts['unresolved']} unresolved, 0 failed" in out, out
    assert counts["unresolved"] > 0 and marked == [counts["unresolved"]]
    assert list(points["stable"].values) == [int(v == "stable") for v in verdicts]
    assert np.all(points["nodes_used"].values == 16)
    code, _, err = in_process(capsys, "map", *grid, *flags, "--jobs", "1", "--out", str(csv))
    assert code == 0, err
    assert [VERDICTS[int(v)] for v in np.genfromtxt(csv, delimiter=",", names=True)["verdict"]] == verdicts
    for length, mass, verdict in zip(points["length_km"].values, points["mass_kg"].values, verdicts, strict=True):
        code, out, err = in_process(capsys, "eigen", "--length-km", f"{length:g}", "--mass-kg", f"{mass:g}", *flags,
                                    "--damping", "0", "--modes", "2", "--json")  # fmt: skip
        assert code == 0, err
        answer = json.loads(out)
        assert answer["verdict"] == verdict and answer["stable"] == (verdict == "stable"), (length, mass)
        if any(m["real"] > 0 for m in answer["modes"]):
            assert verdict != "stable"


def test_eigen_never_refuses_its_own_default_modes(capsys):
    """The massless tether has 3 modes with imag >= 0 (6 states): the default --modes lists them all,
    with no refusal and no note (a note is for a --modes the user gave)."""
    code, out, err = in_process(capsys, "eigen", "--massless", "--json")
    assert code == 0 and err == "", err
    answer = json.loads(out)
    assert len(answer["modes"]) == 3 and answer["verdict"] in ("stable", "unstable", "unresolved")
