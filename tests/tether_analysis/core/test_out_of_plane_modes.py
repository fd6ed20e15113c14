"""Eigenanalysis of the 3-D model: two decoupled half-size problems, modes labelled by plane."""

import numpy as np
import pytest

from tether_analysis.core import analyse
from tether_analysis.core.stability import stability_summary
from tether_sim.core import Discretization, ModelOptions, TetherModel, TetherParameters

NO_DRAG = {"tether_aerodynamics": False, "subsatellite_aerodynamics": False}


def pair(grid=None, **options):
    p = TetherParameters()
    grid = grid or Discretization(14)
    return TetherModel(p, grid, ModelOptions(**options)), TetherModel(p, grid, ModelOptions(planar=True, **options))


def test_modes_of_both_planes_the_in_plane_ones_those_of_the_planar_model():
    spatial, planar = pair(reading="consistent", damping=False, **NO_DRAG)
    result = analyse(spatial, modes=12)
    assert len(result.modes) == 12
    outside = [m for m in result.modes if m.plane == "out"]
    inside = [m for m in result.modes if m.plane == "in"]
    assert outside and inside
    assert outside[0].kind == "pendular" and outside[0].eigenvalue.imag == pytest.approx(2.0, abs=1e-10)
    assert all(m.kind in ("pendular", "transverse") for m in outside)
    reference = analyse(planar, modes=len(inside))
    np.testing.assert_allclose([m.eigenvalue for m in inside], [m.eigenvalue for m in reference.modes], rtol=1e-11)
    assert [m.kind for m in inside] == [m.kind for m in reference.modes]
    # out-of-plane vectors move z, w only; in-plane ones x, y, u, v only
    for mode in result.modes:
        away = spatial.layout.in_plane if mode.plane == "out" else spatial.layout.out_of_plane
        assert not np.any(mode.vector[away])
    summary = stability_summary(result)
    assert all(set(m) == {"real", "imag", "kind", "plane", "resolved"} for m in summary["modes"])
    assert result.first("pendular", "out") is outside[0]


@pytest.mark.parametrize("plane", ["in", "out"])
def test_the_modes_of_one_plane_with_the_verdict_of_both(plane):
    """analyse(plane=...): the lowest modes of that plane, as the full analysis lists them, and the
    verdict and largest growth rate over both blocks (with drag, the paper's case)."""
    spatial, _ = pair()
    everything = analyse(spatial, modes=16)
    only = analyse(spatial, modes=3, plane=plane)
    mine = [m for m in everything.modes if m.plane == plane][:3]
    assert [m.plane for m in only.modes] == [plane] * 3
    assert [m.eigenvalue for m in only.modes] == [m.eigenvalue for m in mine]
    assert [m.kind for m in only.modes] == [m.kind for m in mine]
    assert (only.stable, only.max_real_1_s) == (everything.stable, everything.max_real_1_s)


def test_drag_damps_every_out_of_plane_mode(report):
    """With drag (80 km / 1000 kg, no tether damping) every resolved out-of-plane mode decays; the rigid
    rotation keeps its frequency 2 omega to O((n / omega)^2) = 1e-7."""
    spatial, _ = pair(Discretization(16), damping=False)
    result = analyse(spatial, modes=20)
    outside = [m for m in result.modes if m.plane == "out" and m.resolved]
    report("out-of-plane decay with drag, 80 km / 1000 kg: " + ", ".join(
        f"{m.kind} {m.imag_rad_s:.4e} rad/s: {m.real_1_s:+.2e} 1/s" for m in outside[:3]))  # fmt: skip
    assert outside and all(m.real_1_s < 0 for m in outside)
    assert outside[0].imag_rad_s == pytest.approx(2 * spatial.parameters.orbit_rate_rad_s, rel=1e-7)
