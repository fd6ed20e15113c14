"""Table 3 under solar minimum, mean and maximum: the fast subset (one case, a coarse grid) of `tether solar`."""

import numpy as np

from tether_analysis.core import analyse
from tether_analysis.paper.reference import TABLE3
from tether_analysis.paper.solar import SOLAR_ACTIVITY, solar_levels, solar_table
from tether_analysis.paper.tables import case_model
from tether_sim.core import AtmosphereOptions, Discretization

GRID = Discretization(12)


def test_levels_are_the_stated_indices_at_the_given_time_and_place():
    base = AtmosphereOptions(time_utc="2003-10-29T06:00:00", longitude_deg=30.0)
    levels = solar_levels(base)
    assert levels["ussa1976"] == AtmosphereOptions()
    for name, (f107, f107a, ap) in SOLAR_ACTIVITY.items():
        assert levels[name] == AtmosphereOptions("nrlmsis", f107, f107a, ap, "2003-10-29T06:00:00", 30.0)


def test_one_case_in_every_atmosphere(report):
    """40 km / 1000 kg without damping, the case whose first mode is nearest neutral: each column is the
    analysis of that case's model in that atmosphere, and solar activity changes the growth rate."""
    row = TABLE3[4]
    (result,) = solar_table(GRID, rows=(row,))
    levels = solar_levels()
    for name, atmosphere in levels.items():
        expected = analyse(case_model(row.length_km, row.mass_kg, row.damping_kg_s, GRID, atmosphere=atmosphere), 1)
        assert result.first[name] == complex(expected.modes[0].real_1_s, expected.modes[0].imag_rad_s)
        assert result.verdict[name] == expected.verdict
    rates = np.array([result.first[name].real for name in SOLAR_ACTIVITY])
    report("40 km / 1000 kg, c = 0, N = 12, n at solar min/mean/max: " + ", ".join(f"{r:+.3e}" for r in rates))
    assert np.all(np.diff(rates) != 0)
    assert abs(rates[-1] - rates[0]) > 0.1 * abs(rates).max()  # drag matters here: tens of per cent
