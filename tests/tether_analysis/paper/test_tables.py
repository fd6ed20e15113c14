"""Tables 3 and 4 reproduced (the paper's values: tether_analysis.paper.reference)."""

import pytest

from tether_analysis.paper import tables

#: Cases whose first-mode real part has the paper's sign; 80 km / 250 kg does not (see README).
SIGN_AGREES = {(80, 1000), (40, 1000), (40, 250)}


@pytest.fixture(scope="module")
def table3():
    return tables.table3()


def test_table3_frequencies(table3, report):
    """Frequencies within 1 %, except the 80 km / 250 kg longitudinal mode, within 5 %: it lies
    between two nearly degenerate modes (transverse 2.38e-2, longitudinal 2.45e-2 rad/s)."""
    for c in table3:
        row = c.row
        first = c.first.imag / row.first.imag - 1
        longitudinal = c.longitudinal.imag / row.longitudinal.imag - 1
        case = f"{row.length_km:g} km {row.mass_kg:g} kg c={row.damping_kg_s:g}"
        report(f"{case}: phi deviation {first:+.2%} / {longitudinal:+.2%}")
        assert abs(first) <= 0.01
        assert abs(longitudinal) <= (0.05 if (row.length_km, row.mass_kg) == (80, 250) else 0.01)


def test_table3_real_parts(table3, report):
    """Where the sign agrees, the real parts are within 20 % of the paper's."""
    for c in table3:
        row = c.row
        report(
            f"{row.length_km:g} km {row.mass_kg:g} kg c={row.damping_kg_s:g}: n = {c.first.real:+.3e} "
            f"(paper {row.first.real:+.3e}), long. {c.longitudinal.real:+.3e} (paper {row.longitudinal.real:+.3e})"
        )
        if (row.length_km, row.mass_kg) in SIGN_AGREES:
            assert c.first.real / row.first.real == pytest.approx(1.0, abs=0.2)
        else:
            assert c.first.real > 0 > row.first.real  # the documented disagreement
        assert c.longitudinal.real < 0 and row.longitudinal.real < 0


def test_damping_lowers_the_real_parts(table3):
    """Section III: the tether's damping reduces the real parts of the eigenvalues."""
    for undamped, damped in zip(table3[::2], table3[1::2], strict=True):
        assert damped.row.damping_kg_s > undamped.row.damping_kg_s
        assert damped.first.real < undamped.first.real
        assert damped.longitudinal.real < undamped.longitudinal.real


def test_table4_end_point_components(report):
    """|x_r / y_r| (independent of the normalization's N) within 10 %, except mode 2 with
    aerodynamics, whose printed x_r (7.5e-3 i) is inconsistent with its y_r and with mode 2 without
    aerodynamics (we find 1.8e-4 i)."""
    for entry in tables.table4():
        ratio = abs(entry.x / entry.y) / abs(entry.x_paper / entry.y_paper)
        report(
            f"aero={entry.aerodynamics} mode {entry.mode}: phi={entry.frequency:.3f} "
            f"(header {entry.frequency_paper}), x={entry.x:.2e}, y={entry.y:.2e}, ratio/paper={ratio:.3f}"
        )
        assert abs(entry.frequency / entry.frequency_paper - 1) < 0.04
        if not (entry.aerodynamics and entry.mode == 2):
            assert ratio == pytest.approx(1.0, abs=0.1)
