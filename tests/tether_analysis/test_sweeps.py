"""Sweeps on Dask (tether_analysis.sweeps): the same records from every engine, nothing lost or computed
twice when a worker dies or a sweep is interrupted, failed points kept with their reasons.

Two clusters are shared by the module: a LocalCluster of two worker processes, and an external one
started as a user starts it (`dask scheduler` and two `dask worker` processes on loopback, free ports).
Grids are tiny and N small: the properties do not depend on the size.
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import distributed
import numpy as np
import pytest

from tether_analysis.cli import main as tether_main
from tether_analysis.core.stability import VERDICTS, analyse
from tether_analysis.core.sweep import CONVERGENCE_TOLERANCE, STATUSES, coarse_nodes
from tether_analysis.sweeps import Axis, Design, Range, SweepStore, Work, as_grid, run_sweep, stability_map
from tether_analysis.sweeps.design import BLOCK
from tether_analysis.sweeps.engine import LOCAL_CLUSTER_CONFIG, DaskEngine, InProcess, local_cluster
from tether_analysis.sweeps.output import write_map_csv, write_sweep_csv
from tether_analysis.sweeps.tasks import tune_allocator
from tether_sim.config import RunConfig
from tether_sim.core import Discretization, ModelOptions, TetherModel, TetherParameters

NODES = 8
LENGTHS_KM = (30.0, 60.0, 90.0)
MASSES_KG = (250.0, 1000.0)

#: A map point's Newton starts from its neighbour's equilibrium: its real parts agree with a lone analysis's
#: to this fraction of |lambda|.
ROUND_OFF = 1e-10


def base(**values) -> dict:
    return RunConfig().with_values({"nodes": NODES, "stencil": 0, **values}).to_mapping()


def map_work() -> tuple[Work, Design]:
    design = Design("grid", axes=(Axis("length_km", LENGTHS_KM), Axis("mass_kg", MASSES_KG)))
    return Work("stability", base(), ("length_km", "mass_kg")), design


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.fixture(scope="module")
def local_client() -> Iterator[object]:
    cluster = local_cluster(2)  # as `tether map --jobs 2` starts it
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


@pytest.fixture(scope="module")
def external() -> Iterator[tuple[object, list[subprocess.Popen]]]:
    """`dask scheduler` and two `dask worker` processes (each with its nanny) on loopback."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "dask"]
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    started = [subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                 "--dashboard-address", ":0"], **quiet)]  # fmt: skip
    try:
        for k in range(2):
            started.append(subprocess.Popen([*dask, "worker", address, "--nthreads", "1", "--nworkers", "1",
                                             "--name", f"w{k}", "--dashboard-address", ":0"], **quiet))  # fmt: skip
        client = distributed.Client(address, timeout=60)
        client.wait_for_workers(2, timeout=120)
        yield client, started
        client.shutdown()  # the scheduler and its workers
    finally:
        for process in reversed(started):
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
        for process in reversed(started):
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def csv_bytes(store: SweepStore, tmp_path: Path, name: str) -> bytes:
    path = tmp_path / name
    write_map_csv(store, path)
    return path.read_bytes()


def computed(store: SweepStore, engine, stop_after: int | None = None) -> list[int]:
    """Run the store's pending chunks; the indices of the chunks computed, in arrival order (a
    KeyboardInterrupt after `stop_after` of them, as Ctrl-C would)."""
    seen: list[int] = []
    run = engine.run

    def counted(work, chunks):
        for result in run(work, chunks):
            seen.append(result.index)
            yield result
            if stop_after is not None and len(seen) >= stop_after:
                raise KeyboardInterrupt

    engine.run = counted
    with contextlib.suppress(KeyboardInterrupt):
        run_sweep(store, engine)
    return seen


def test_engines_agree_bit_for_bit(tmp_path, local_client, external):
    """In-process loop, LocalCluster and external cluster: the same bits in every field, the same CSV
    bytes, and the CSV the map wrote before it ran on Dask (its columns, rows in grid order)."""
    work, design = map_work()
    stores = {}
    for name, engine in (("in-process", InProcess()), ("local", DaskEngine(local_client, "local")),
                         ("external", DaskEngine(external[0], "external"))):  # fmt: skip
        store = SweepStore(work, design, chunk=1)
        assert sorted(computed(store, engine)) == list(range(store.points))
        stores[name] = store
    reference = stores["in-process"]
    assert np.all(reference.status == 0)
    for name, store in stores.items():
        for field, values in reference.columns.items():
            assert np.array_equal(store.columns[field], values, equal_nan=True), (name, field)
    texts = {name: csv_bytes(store, tmp_path, f"{name}.csv") for name, store in stores.items()}
    assert texts["local"] == texts["in-process"] == texts["external"]
    # the rows as `tether map` computed and wrote them before: stability_map and its own formatting
    previous = stability_map(LENGTHS_KM, MASSES_KG, discretization=Discretization(NODES), jobs=1)
    p = previous.parameters
    rows = [(l0, m, l0 / p.orbit_radius_m, p.linear_density_kg_m * p.orbit_radius_m / m, previous.first_real_1_s[i, j],
             previous.first_imag_rad_s[i, j], previous.max_real_1_s[i, j], previous.verdict[i, j])
            for i, l0 in enumerate(np.array(LENGTHS_KM) * 1e3) for j, m in enumerate(MASSES_KG)]  # fmt: skip
    stream = io.BytesIO()
    header = "length_m,mass_kg,inv_Pi_l,Pi_M_Pi_l,first_real_1_s,first_imag_rad_s,max_real_1_s,verdict"
    np.savetxt(stream, np.array(rows), delimiter=",", header=header, comments="", fmt="%.8g")
    assert texts["in-process"] == stream.getvalue()


@pytest.mark.parametrize("planar", [True, False])
def test_stability_map_is_the_same_in_process_and_on_a_local_cluster(planar, local_client):
    """Figs. 4-6's map (tether paper, bench map30) on the sweep engine: jobs 1 and 2 (3-D; planar: the
    module's LocalCluster passed in) give the same bits, and they are each point's own analysis, the
    first in-plane mode (3-D: of the first four modes), to the equilibrium's tolerance: a map point's
    Newton starts from its neighbour's equilibrium, a lone analysis from the straight guess, and the two
    roots differ within Newton's residual tolerance.  That moves a frequency by about 1e-8 of itself and
    a real part by about 1e-12 |lambda|; the bounds are 1e-7 and ROUND_OFF |lambda|.  The verdicts are the
    same."""
    options = ModelOptions(planar=planar)
    cluster = {"engine": DaskEngine(local_client, "local")} if planar else {"jobs": 2}
    maps = [stability_map(LENGTHS_KM, MASSES_KG, discretization=Discretization(NODES), options=options, **engine)
            for engine in ({"jobs": 1}, cluster)]  # fmt: skip
    for field in ("first_real_1_s", "first_imag_rad_s", "max_real_1_s"):
        assert np.array_equal(getattr(maps[0], field), getattr(maps[1], field)), field
    for i, length in enumerate(LENGTHS_KM):
        for j, mass in enumerate(MASSES_KG):
            p = TetherParameters().with_changes(length_m=length * 1e3, subsatellite_mass_kg=mass)
            result = analyse(TetherModel(p, Discretization(NODES), options), modes=1 if planar else 4)
            first = next(mode for mode in result.modes if mode.plane == "in")
            size = abs(complex(first.real_1_s, first.imag_rad_s))
            assert maps[0].first_imag_rad_s[i, j] == pytest.approx(first.imag_rad_s, rel=1e-7)
            assert abs(maps[0].first_real_1_s[i, j] - first.real_1_s) <= ROUND_OFF * size
            assert abs(maps[0].max_real_1_s[i, j] - result.max_real_1_s) <= ROUND_OFF * size
            assert VERDICTS[maps[0].verdict[i, j]] == result.verdict
    assert np.array_equal(maps[0].lengths_m, np.array(LENGTHS_KM) * 1e3)
    with pytest.raises(ValueError, match="length_m"):
        stability_map([-1.0], [1000.0], jobs=1)


@pytest.mark.skipif(not sys.platform.startswith("linux") or os.confstr("CS_GNU_LIBC_VERSION") is None,
                    reason="the allocator's thresholds are glibc's")  # fmt: skip
def test_workers_keep_freed_memory_for_reuse(local_client):
    """Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536; prepare_process, which every chunk
    runs first, sets glibc's thresholds back up in the worker (tune_allocator)."""
    environments = local_client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_"))
    assert set(environments.values()) == {"65536"}  # what the thresholds are tuned against
    assert set(local_client.run(tune_allocator).values()) == {True}


def test_the_local_workers_run_with_the_cluster_settings(local_client):
    """The workers of the local cluster take LOCAL_CLUSTER_CONFIG (Dask's statistical profiler off, its
    monitors sampled less often) from the process that starts them; this process keeps its own."""
    import dask

    settings = local_client.run(lambda: {key: dask.config.get(key) for key in LOCAL_CLUSTER_CONFIG})
    assert len(settings) == 2 and all(found == LOCAL_CLUSTER_CONFIG for found in settings.values())
    assert dask.config.get("distributed.worker.profile.enabled") is True


def test_cli_map_on_an_external_scheduler_writes_the_same_csv(tmp_path, external):
    address = external[0].scheduler.address
    grid = ["map", "--length-km", "30:90:3", "--mass-kg", "250:1000:2", "--nodes", str(NODES)]
    assert run_cli([*grid, "--jobs", "1", "--out", str(tmp_path / "loop.csv")])[0] == 0
    code, err = run_cli([*grid, "--scheduler", address, "--out", str(tmp_path / "cluster.csv")])
    assert code == 0, err
    assert f"the Dask cluster at {address}" in err and "computed 6 points" in err
    assert (tmp_path / "cluster.csv").read_bytes() == (tmp_path / "loop.csv").read_bytes()
    assert not (tmp_path / "cluster.csv.partial.zarr").exists()  # removed once the CSV is written


def run_cli(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = tether_main(argv)
    return code, err.getvalue()


def test_a_killed_worker_loses_nothing_and_recomputes_nothing_done(tmp_path, external):
    """SIGKILL to a worker process while the sweep runs: its task goes to the other worker (the nanny
    starts a new one); every chunk arrives and is written exactly once, the records are the loop's."""
    client, _ = external
    work = Work("stability", base(nodes=12), ("length_km", "mass_kg"))
    design = Design("grid", axes=(Axis("length_km", (30.0, 50.0, 70.0, 90.0)), Axis("mass_kg", (250.0, 500.0, 1000.0))))
    store = SweepStore(work, design, tmp_path / "killed.zarr", chunk=1)
    engine = DaskEngine(client, "external")
    victim = next(iter(client.run(os.getpid).values()))
    killed_after: list[int] = []
    seen: list[int] = []
    run = engine.run

    def kill_after_first(work_, chunks):
        for result in run(work_, chunks):
            seen.append(result.index)
            if not killed_after:
                os.kill(victim, signal.SIGKILL)
                killed_after.append(len(seen))
            yield result

    engine.run = kill_after_first
    report = run_sweep(store, engine)
    assert killed_after == [1] and len(seen) > 1  # the kill came mid-sweep
    assert sorted(seen) == list(range(store.points)) and report.computed == store.points  # each chunk once
    reference = SweepStore(work, design, chunk=1)
    run_sweep(reference, InProcess())
    for field, values in reference.columns.items():
        assert np.array_equal(store.columns[field], values, equal_nan=True), field


@pytest.mark.parametrize("engine_name", ["in-process", "local"])
def test_an_interrupted_sweep_resumes_without_recomputing(tmp_path, engine_name, request):
    """Ctrl-C after two chunks: the store keeps them; the same sweep again computes only the rest, and
    the records (and CSV) are those of an uninterrupted sweep."""
    work, design = map_work()
    engine = InProcess() if engine_name == "in-process" else DaskEngine(request.getfixturevalue("local_client"), "l")
    path = tmp_path / "map.zarr"
    first = computed(SweepStore(work, design, path, chunk=2), engine, stop_after=2)
    assert len(first) == 2
    resumed = SweepStore(work, design, path, chunk=2)
    assert resumed.done == 4 and len(resumed.pending()) == 1
    second = computed(resumed, InProcess())
    assert sorted(first + second) == [0, 1, 2]  # together: every chunk, none twice
    again = SweepStore(work, design, path, chunk=2)
    assert again.pending() == [] and computed(again, InProcess()) == []
    whole = SweepStore(work, design, chunk=1)
    run_sweep(whole, InProcess())
    assert csv_bytes(again, tmp_path, "resumed.csv") == csv_bytes(whole, tmp_path, "whole.csv")
    with pytest.raises(ValueError, match="differs in chunk"):  # the chunks are part of the sweep
        SweepStore(work, design, path, chunk=3)


def test_a_store_is_only_resumed_by_its_own_sweep(tmp_path):
    work, design = map_work()
    path = tmp_path / "map.zarr"
    SweepStore(work, design, path)
    other = Work("stability", base(nodes=NODES + 2), work.names)
    with pytest.raises(ValueError, match=r"holds a different sweep .*work.base"):
        SweepStore(other, design, path)
    (tmp_path / "plain").mkdir()
    with pytest.raises(ValueError, match="is not a sweep store"):
        SweepStore(work, design, tmp_path / "plain")


def test_failed_points_are_recorded_with_their_reasons(tmp_path):
    """A tether reaching below 80 km (refused configuration) and a drag that leaves it slack (no
    equilibrium) are failed points with their reasons; the other points are computed."""
    work = Work("stability", base(), ("altitude_km", "tether_cd"), modes=2)
    design = Design("grid", axes=(Axis("altitude_km", (100.0, 200.0)), Axis("tether_cd", (2.0, 5000.0))))
    store = SweepStore(work, design)
    run_sweep(store, InProcess())
    status = [STATUSES[s] for s in store.status]
    assert status == ["invalid", "invalid", "ok", "no_equilibrium"]
    assert "reaches below 80 km" in store.reasons[0] and "slack" in store.reasons[3]
    assert np.isfinite(store.columns["first_real_1_s"][2]) and np.isnan(store.columns["first_real_1_s"][3])
    assert store.columns["mode_kind"][2, 0] == 0 and np.all(store.columns["mode_kind"][3] == -1)  # pendular; none
    write_sweep_csv(store, tmp_path / "sweep.csv")
    lines = (tmp_path / "sweep.csv").read_text().splitlines()
    assert lines[0].startswith("point,altitude_km,tether_cd,status,first_real_1_s")
    assert lines[0].endswith("mode2_real_1_s,mode2_imag_rad_s,mode2_kind,reason")
    assert ",no_equilibrium," in lines[4] and "slack" in lines[4]


def test_montecarlo_runs_extend_and_record_refused_integrations(tmp_path):
    """Draws depend on (seed, run) only: three runs after two compute one more. A kick that breaks the
    tether is a refused run with the integrator's reason."""
    work = Work("montecarlo", base(nodes=6), ("tip_velocity_y_m_s",), duration_s=300.0, sample_s=100.0,
                integrator="rk4")  # fmt: skip
    draws = (Range("tip_velocity_y_m_s", 0.0, 100.0, "uniform"),)
    path = tmp_path / "mc.zarr"
    two = SweepStore(work, Design("montecarlo", ranges=draws, count=2, seed=56), path)
    assert len(computed(two, InProcess())) == 2
    three = SweepStore(work, Design("montecarlo", ranges=draws, count=3, seed=56), path)
    assert three.done == 2 and np.array_equal(three.parameters[:2], two.parameters)
    assert len(computed(three, InProcess())) == 1
    kicks = three.parameters[:, 0]
    for k, status in enumerate(three.status):
        if kicks[k] > 40:  # well past the elongation at break (3.6 %) within five minutes
            assert STATUSES[status] == "refused" and "elongation at break" in three.reasons[k], three.reasons[k]
        elif kicks[k] < 5:
            assert status == 0 and three.columns["peak_pitch_deg"][k] > 0
            assert three.columns["tension_max_N"][k] >= three.columns["tension_min_N"][k] > 0
    assert np.any(kicks > 40) and np.any(kicks <= 40)
    with pytest.raises(ValueError, match="a sweep only grows"):
        SweepStore(work, Design("montecarlo", ranges=draws, count=1, seed=56), path)


def test_samples_cover_their_ranges():
    """Latin hypercube: one sample per stratum of each range; random samples: point i the same for any
    count (blocks of BLOCK rows)."""
    ranges = (Range("length_km", 20.0, 100.0), Range("mass_kg", 100.0, 3000.0, "log"))
    lhs = Design("lhs", ranges=ranges, count=8, seed=1).table()
    assert sorted(np.floor((lhs[:, 0] - 20.0) / 10.0).astype(int)) == list(range(8))
    strata = np.floor(8 * np.log(lhs[:, 1] / 100.0) / np.log(30.0)).astype(int)
    assert sorted(strata) == list(range(8))
    small = Design("random", ranges=ranges, count=5, seed=2).table()
    large = Design("random", ranges=ranges, count=BLOCK + 5, seed=2).table()
    assert np.array_equal(small, large[:5]) and np.all((large[:, 1] >= 100.0) & (large[:, 1] <= 3000.0))


def test_converged_points_meet_the_resolution_check():
    """The N chosen per point is the first whose first-mode real part agrees with 3N/4's to 1 % and whose
    verdict is resolved."""
    work = Work("converged", base(nodes=8), ("length_km",), max_nodes=40)
    store = SweepStore(work, Design("grid", axes=(Axis("length_km", (40.0, 95.0)),)))
    run_sweep(store, InProcess())
    assert np.all(store.status == 0)
    for k, nodes in enumerate(store.columns["nodes_used"]):
        check = Work("stability", base(nodes=int(nodes), length_m=store.parameters[k, 0] * 1e3), ())
        coarse = Work("stability", base(nodes=coarse_nodes(int(nodes)), length_m=store.parameters[k, 0] * 1e3), ())
        fine_n = _first_real(check)  # Newton started from another grid's root: the same to ROUND_OFF |lambda|
        size = abs(complex(fine_n, store.columns["first_imag_rad_s"][k]))
        assert abs(fine_n - store.columns["first_real_1_s"][k]) <= ROUND_OFF * size
        assert abs(fine_n - _first_real(coarse)) <= CONVERGENCE_TOLERANCE * abs(fine_n)
        assert VERDICTS[store.columns["verdict"][k]] != "unresolved"
    assert "N per point" in store.resolution()


def _first_real(work: Work) -> float:
    store = SweepStore(work, Design("grid"))
    run_sweep(store, InProcess())
    return float(store.columns["first_real_1_s"][0])


def test_as_grid_and_the_cli_zarr_store(tmp_path):
    """`tether map --out X.zarr`: xarray opens it; as_grid gives the (length, mass) grid; a rerun computes
    nothing."""
    import xarray as xr

    out = tmp_path / "map.zarr"
    argv = ["map", "--length-km", "30:90:3", "--mass-kg", "250:1000:2", "--nodes", str(NODES), "--jobs", "1",
            "--out", str(out)]  # fmt: skip
    assert run_cli(argv)[0] == 0
    code, err = run_cli(argv)
    assert code == 0 and "computed 0 points" in err and "6 points already computed" in err
    grid = as_grid(xr.open_zarr(out))
    assert grid["first_real_1_s"].dims == ("length_km", "mass_kg")
    assert dict(grid.sizes) == {"length_km": 3, "mass_kg": 2, "mode": 1}
    assert list(grid["length_km"].values) == list(LENGTHS_KM)
    assert grid.attrs["resolution"] == f"N = {NODES} global chebyshev"


def test_ctrl_c_on_the_command_line_keeps_what_is_written(tmp_path):
    """SIGINT to `tether map --out X.zarr` once its first chunks are in: status 130, a line saying how
    many points are written, and the same command afterwards computes exactly the others."""
    import re

    out = tmp_path / "map.zarr"
    argv = ["map", "--length-km", "20:100:30", "--mass-kg", "100:3000:20", "--nodes", "16", "--jobs", "1",
            "--out", str(out)]  # fmt: skip
    tether = str(Path(sys.executable).with_name("tether"))
    process = subprocess.Popen([tether, *argv], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seen = ""
    try:
        while "points/s" not in seen:  # the progress line: a chunk is written
            character = process.stderr.read(1)
            assert character, f"the sweep ended before it could be interrupted: {seen[-300:]}"
            seen += character
        process.send_signal(signal.SIGINT)
        seen += process.stderr.read()
        code = process.wait(timeout=60)
    finally:  # never left running
        process.kill()
        process.wait()
    assert code == 130, seen[-500:]
    written = int(re.search(r"(\d+) of 600 points written to .*: the same command resumes", seen).group(1))
    assert seen.rstrip().endswith("tether: interrupted") and 0 < written < 600
    code, err = run_cli(argv)
    assert code == 0 and f"{written} of 600 points already computed" in err
    assert f"computed {600 - written} points" in err


def test_solar_indices_sweep_with_the_nrlmsis_atmosphere_only():
    """An nrlmsis input set on a point of another atmosphere would change nothing: refused, naming it."""
    from tether_analysis.sweeps.parameters import point_config
    from tether_sim.config import ConfigError

    with pytest.raises(ConfigError, match="f107a: an nrlmsis input, and the atmosphere is ussa1976"):
        point_config(RunConfig(), {"f107a": 100.0})
    nrlmsis = RunConfig().with_values({"atmosphere": "nrlmsis"})
    point = point_config(nrlmsis, {"f107": 80.0, "ap": 30.0, "length_km": 40.0})
    assert (point.options.atmosphere.f107, point.options.atmosphere.ap, point.parameters.length_m) == (80.0, 30.0, 40e3)
    assert point.options == nrlmsis.with_values({"f107": 80.0, "ap": 30.0}).options
    with pytest.raises(ConfigError, match="ap: must be in"):
        point_config(nrlmsis, {"ap": -1.0})
