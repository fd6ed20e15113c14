import numpy as np
import pytest

from tether_sim.core.atmosphere import Atmosphere, TabulatedAtmosphere

# US Standard Atmosphere 1976, Table I (independent of the shipped file's interpolation).
USSA1976_VALUES = {110e3: 9.708e-8, 120e3: 2.222e-8, 150e3: 2.076e-9, 200e3: 2.541e-10}


@pytest.fixture(scope="module")
def atmosphere():
    return TabulatedAtmosphere.ussa1976()


def test_it_implements_the_interface(atmosphere):
    assert isinstance(atmosphere, Atmosphere)
    assert "1976" in atmosphere.source
    assert atmosphere.altitude_m[0] <= 80e3 and atmosphere.altitude_m[-1] >= 300e3


@pytest.mark.parametrize(("altitude", "density"), USSA1976_VALUES.items())
def test_reproduces_1976_values(atmosphere, altitude, density):
    assert atmosphere.density(altitude) == pytest.approx(density, rel=1e-4)


def test_log_linear_between_rows(atmosphere):
    # midway between 110 and 112 km the log-linear interpolant is the geometric mean
    assert atmosphere.density(111e3) == pytest.approx(np.sqrt(9.708e-8 * 6.838e-8), rel=1e-12)


def test_slope_is_the_exact_derivative_of_the_interpolant(atmosphere):
    h = np.linspace(81e3, 299e3, 997)
    complex_step = np.imag(atmosphere.density(h + 1j * 1e-20)) / 1e-20
    np.testing.assert_allclose(complex_step, atmosphere.log_density_slope(h) * atmosphere.density(h), rtol=1e-12)
    dh = 1.0
    central = (np.log(atmosphere.density(h + dh)) - np.log(atmosphere.density(h - dh))) / (2 * dh)
    inside = np.abs(h[:, None] - atmosphere.altitude_m[None, :]).min(axis=1) > 2 * dh
    np.testing.assert_allclose(central[inside], atmosphere.log_density_slope(h[inside]), rtol=1e-6)


def test_decreasing_and_continuous(atmosphere):
    h = np.linspace(70e3, 320e3, 5001)
    rho = atmosphere.density(h)
    assert np.all(np.diff(rho) < 0)
    nodes = atmosphere.altitude_m
    np.testing.assert_allclose(atmosphere.density(nodes - 1e-6), atmosphere.density(nodes + 1e-6), rtol=1e-9)


def test_rejects_bad_tables(tmp_path):
    with pytest.raises(ValueError, match="increase"):
        TabulatedAtmosphere([1.0, 1.0], [1.0, 0.5])
    with pytest.raises(ValueError, match="> 0"):
        TabulatedAtmosphere([1.0, 2.0], [1.0, 0.0])
    table = tmp_path / "t.csv"
    table.write_text("# source line\naltitude_m,density_kg_m3\n0,1.0\n1000,0.5\n", encoding="utf-8")
    loaded = TabulatedAtmosphere.from_csv(table)
    assert loaded.source == "source line"
    assert loaded.density(500.0) == pytest.approx(np.sqrt(0.5))
