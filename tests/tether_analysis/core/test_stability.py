"""Linearization and eigenanalysis (eqs. 23-24) against the paper, closed forms and Table 2."""

import numpy as np
import pytest
import scipy.sparse

from tether_analysis.core import analyse, stability, stability_summary
from tether_analysis.core.table2 import table2_matrix
from tether_sim.core import Discretization, ModelOptions, TetherModel, TetherParameters, solve_equilibrium


def model(length_km=80.0, mass_kg=1000.0, damping=0.0, grid=None, **options):
    p = TetherParameters(length_m=length_km * 1e3, subsatellite_mass_kg=mass_kg, damping_kg_s=damping)
    return TetherModel(p, grid or Discretization(), ModelOptions(**{"planar": True, **options}))  # the paper's


@pytest.mark.parametrize("nodes", [12, 16, 24, 40])
def test_mode_kinds_as_the_paper_finds_them_at_any_n(nodes):
    """Section III: the third mode is predominantly longitudinal, the second, fourth and fifth transverse."""
    kinds = [m.kind for m in analyse(model(grid=Discretization(nodes)), modes=5).modes]
    assert kinds == ["pendular", "transverse", "longitudinal", "transverse", "transverse"]


def test_shift_invert_finds_the_dense_modes():
    m = model(damping=2.0)
    dense = analyse(m, modes=5)
    sparse = analyse(m, modes=5, method="shift-invert", shifts=(0.0,))
    np.testing.assert_allclose(
        [x.eigenvalue for x in sparse.modes], [x.eigenvalue for x in dense.modes], rtol=1e-9, atol=1e-12
    )
    assert [x.kind for x in sparse.modes] == [x.kind for x in dense.modes]


def test_eigenvectors_are_unit_norm_with_a_real_largest_component():
    for mode in analyse(model(), modes=3).modes:
        assert np.linalg.norm(mode.vector) == pytest.approx(1.0)
        big = mode.vector[np.argmax(np.abs(mode.vector))]
        assert abs(big.imag) < 1e-12 and big.real > 0


def test_dimensional_units():
    result = analyse(model(), modes=1)
    mode = result.modes[0]
    w = result.equilibrium and TetherParameters().orbit_rate_rad_s
    assert mode.imag_rad_s == pytest.approx(mode.eigenvalue.imag * w)
    assert mode.real_1_s == pytest.approx(mode.eigenvalue.real * w)


def test_undamped_drag_free_spectrum_is_neutral():
    result = analyse(model(tether_aerodynamics=False, subsatellite_aerodynamics=False))
    assert result.stable
    assert all(m.resolved for m in result.modes[:10])


def test_a_growing_unresolved_top_makes_the_verdict_unresolved_never_stable():
    """With c s-dot collocated, the highest modes grow (a discretization artefact, rising with N); they
    fail the resolution check, and the verdict is unresolved at any N, up to the bound of --nodes auto,
    though every resolved mode decays."""
    m = model(40.0, 250.0, damping=2.0, grid=Discretization(24), damping_model="paper")
    result = analyse(m)
    assert result.max_real_unresolved_1_s > 0 > result.max_real_1_s
    assert result.verdict == "unresolved" and not result.stable
    assert not result.modes[-1].resolved
    auto = stability.analyse_auto(m, modes=3)
    assert auto.verdict == "unresolved" and auto.nodes == 116 and "up to N = 116" in auto.reason


def test_table2_linearization_matches_the_exact_jacobian(report):
    """The paper's Table 2, discretized with the same D and C, is the exact Jacobian; it differs
    only where it expands d/ds(c s-dot dx/ds) by the product rule (damping), by discretization error."""
    for damping, bound in ((0.0, 1e-12), (2.0, 1e-5)):
        m = model(80.0, 250.0, damping=damping, grid=Discretization(16), damping_model="paper")
        eq = solve_equilibrium(m)
        jac = m.jacobian(eq.state)
        diff = np.max(np.abs(table2_matrix(m, eq) - jac)) / np.max(np.abs(jac))
        report(f"c = {damping:g} kg/s: max |A_Table2 - J| / max |J| = {diff:.2e}")
        assert diff <= bound


def test_json_summary_contract():
    summary = stability_summary(analyse(model(), modes=4))
    assert set(summary) >= {"stable", "modes", "equilibrium"}
    assert set(summary["equilibrium"]) == {"x_l_m", "y_l_m", "tension_shuttle_N", "tension_subsatellite_N"}
    imags = [m["imag"] for m in summary["modes"]]
    assert imags == sorted(imags) and all(i >= 0 for i in imags)
    assert {m["kind"] for m in summary["modes"]} <= {"pendular", "longitudinal", "transverse"}


@pytest.mark.parametrize(
    ("case", "grid", "options", "count"),
    [
        ("global, dense Jacobian", Discretization(40), {}, 10),
        ("L = 3 uniform, N = 115 (sparse pencils)", Discretization(115, 3, "uniform"), {}, 10),
        ("L = 5 Chebyshev", Discretization(40, 5, "chebyshev"), {}, 20),
        ("consistent reading", Discretization(16), {"reading": "consistent"}, 8),
        ("massless tether", Discretization(20), {"massless_tether": True, "tether_aerodynamics": False}, 2),
    ],
)
def test_requested_modes_are_those_of_the_full_eigendecomposition(case, grid, options, count):
    """Eigenvalues only plus inverse iteration for the requested modes gives what the full
    eigendecomposition (modes=None) gives: eigenvalues, normalized eigenvectors, kinds, resolution."""
    m = model(80.0, 250.0, damping=2.0, grid=grid, **options)
    few = analyse(m, modes=count)
    full = analyse(m).modes[:count]
    assert len(few.modes) == count
    np.testing.assert_allclose([x.eigenvalue for x in few.modes], [x.eigenvalue for x in full], rtol=1e-10)
    for a, b in zip(few.modes, full, strict=True):
        np.testing.assert_allclose(a.vector, b.vector, rtol=0, atol=1e-9, err_msg=case)
    assert [x.kind for x in few.modes] == [x.kind for x in full]
    assert [x.resolved for x in few.modes] == [x.resolved for x in full]


def test_inverse_iteration_vectors_satisfy_the_eigenproblem(monkeypatch):
    """The fast path never forms every eigenvector, and its vectors solve J v = lambda v to round-off."""
    m = model(grid=Discretization(115, 3, "uniform"))

    def refuse(*args, **kwargs):
        raise AssertionError("the full eigendecomposition was computed")

    monkeypatch.setattr(stability.scipy.linalg, "eig", refuse)
    result = analyse(m, modes=stability.INVERSE_ITERATION_MODES)
    jac = m.jacobian(result.equilibrium.state)
    scale = np.max(np.sum(np.abs(jac), axis=0))
    for mode in result.modes:
        residual = np.linalg.norm(jac @ mode.vector - mode.eigenvalue * mode.vector)
        assert residual <= stability.EIGENVECTOR_RESIDUAL * scale


def test_inverse_iteration_that_does_not_converge_takes_the_full_eigendecomposition(monkeypatch):
    m = model(damping=2.0, grid=Discretization(24))
    fast = analyse(m, modes=5)
    monkeypatch.setattr(stability, "INVERSE_ITERATIONS", 0)
    fallback = analyse(m, modes=5)
    for a, b in zip(fast.modes, fallback.modes, strict=True):
        assert a.eigenvalue == b.eigenvalue and a.kind == b.kind
        np.testing.assert_allclose(a.vector, b.vector, rtol=0, atol=1e-9)


@pytest.mark.parametrize("sparse", [False, True])
def test_exactly_singular_shift_still_gives_its_null_vector(sparse):
    """A shift equal to an exactly representable eigenvalue: the zero pivot is raised, not divided by."""
    matrix = np.diag([1.0, 0.0, 2.0 + 1j, -3.0]).astype(complex)
    matrix[0, 1] = 0.5
    shifted = scipy.sparse.csc_matrix(matrix) if sparse else matrix
    vector = stability._inverse_iteration(shifted, np.ones(4, dtype=complex), bound=1e-12)
    assert vector is not None
    np.testing.assert_allclose(np.abs(vector), [0.5, 1.0, 0.0, 0.0] / np.hypot(1.0, 0.5), atol=1e-12)
