import math

import pytest

from tether_sim.core.parameters import TABLE1_RANGES, ParameterError, TetherParameters

# The paper's cases (Tables 3 and 4, Figs. 2, 7 and 8): (l0 km, M kg, c kg/s).
PAPER_CASES = [(80, 1000, 2), (80, 250, 2), (40, 1000, 2), (40, 250, 2), (90, 1000, 0), (95, 1000, 0)]


@pytest.mark.parametrize(("length_km", "mass_kg", "damping"), PAPER_CASES)
def test_products_fall_in_table1_ranges(length_km, mass_kg, damping, report):
    p = TetherParameters(length_m=length_km * 1e3, subsatellite_mass_kg=mass_kg, damping_kg_s=damping)
    products = p.products().to_dict()
    report(", ".join(f"{k}={v:.4g}" for k, v in products.items()))
    for name, (low, high) in TABLE1_RANGES.items():
        if name == "Pi_d" and damping == 0:
            assert products[name] == 0.0
            continue
        assert low <= products[name] <= high, name


def test_products_match_hand_computation():
    p = TetherParameters()
    omega = math.sqrt(3.986004418e14 / (6378137.0 + 200e3) ** 3)
    ea = 7e10 * math.pi * 0.25 * 6e-4**2
    pi = p.products()
    assert p.orbit_rate_rad_s == pytest.approx(omega, rel=1e-14)
    assert pi.Pi_S == pytest.approx(ea / (5.76e-3 * omega**2 * 80e3**2), rel=1e-14)
    assert pi.Pi_M == pytest.approx(5.76e-3 * 80e3 / 1000, rel=1e-14)
    assert pi.Pi_A * pi.Pi_C == pytest.approx(1.225 * 2 * 1.0 / (2 * 5.76e-3), rel=1e-14)
    assert pi.altitude == pytest.approx(200e3 / 80e3, rel=1e-12)
    assert pi.Pi_omega == pytest.approx(1 - 7.2921150e-5 / omega, rel=1e-14)


@pytest.mark.parametrize(
    ("field", "value", "reason"),
    [
        ("subsatellite_mass_kg", -1.0, "must be > 0"),
        ("length_m", 0.0, "must be > 0"),
        ("youngs_modulus_pa", math.nan, "must be finite"),
        ("diameter_m", math.inf, "must be finite"),
        ("damping_kg_s", -0.1, "must be >= 0"),
        ("linear_density_kg_m", "heavy", "must be a number"),
        ("altitude_m", True, "must be a number"),
        ("length_m", 125e3, "reaches below 80 km"),
    ],
)
def test_invalid_values_name_the_parameter_and_the_reason(field, value, reason):
    with pytest.raises(ParameterError) as error:
        TetherParameters(**{field: value})
    assert error.value.name == field
    assert reason in str(error.value)


def test_with_changes_rejects_unknown_names():
    with pytest.raises(ParameterError, match="unknown parameter"):
        TetherParameters().with_changes(mass=3.0)
    assert TetherParameters().with_changes(damping_kg_s=2.0).damping_kg_s == 2.0
