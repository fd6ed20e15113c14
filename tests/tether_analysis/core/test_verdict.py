"""The stability verdict (stable / unstable / unresolved): one absolute threshold at any N, never stable beside
a growing mode, and what --nodes auto chooses."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tether_analysis.core import VERDICTS, analyse, analyse_auto, decide
from tether_analysis.core.stability import AUTO_MAX_NODES, NEUTRAL_RATE, next_nodes
from tether_sim.config import RunConfig
from tether_sim.core import TetherModel

OMEGA = 1.18e-3  # rad/s, about the orbit rate at 200 km: decide only formats the reason with it


def model(**values) -> TetherModel:
    return TetherModel(*RunConfig().with_values(values).model_key)


spectra = st.lists(
    st.tuples(
        st.floats(-1e3, 1e3, allow_nan=False),  # n, units of omega
        st.floats(0.0, 1e6, allow_nan=False),  # phi
        st.booleans(),  # resolved
        st.one_of(st.none(), st.floats(-1e3, 1e3, allow_nan=False)),  # the counterpart's n (None: unmatched)
    ),
    min_size=1,
    max_size=40,
)


@given(spectra, st.floats(1.0, 1e12))
def test_decide_is_never_stable_beside_a_growing_mode_and_ignores_the_spectral_radius(modes, stiff):
    """Over any spectrum: a growing resolved mode gives unstable; a growing unresolved one unresolved; stable
    only when nothing grows on either grid.  An overdamped mode of any size (the top of a Kelvin-Voigt
    spectrum, which grows like N^4) changes nothing: the threshold is absolute."""
    values = np.array([complex(n, phi) for n, phi, _, _ in modes])
    resolved = np.array([r for _, _, r, _ in modes])
    counterpart = np.array([np.nan if c is None else c for *_, c in modes])
    verdict, reason = decide(values, resolved, counterpart, OMEGA)
    growing = values.real > NEUTRAL_RATE
    assert verdict in VERDICTS and reason
    assert (verdict == "unstable") == bool(np.any(growing & resolved))
    if np.any(growing):
        assert verdict != "stable"
    if verdict == "stable":
        assert not np.any(np.nan_to_num(counterpart, nan=-1.0) > NEUTRAL_RATE)
    with_stiff = decide(np.append(values, -stiff), np.append(resolved, False), np.append(counterpart, np.nan), OMEGA)
    assert with_stiff[0] == verdict


def test_the_growth_the_old_relative_tolerance_hid_at_n_100_is_unstable_at_every_n():
    """40 km / 1000 kg: the pendular mode grows at +1.81e-8 1/s (1.5e-5 omega) at N = 20, 65 and 100; the
    former verdict (n <= 1e-10 max |lambda|) called N = 100 stable."""
    for nodes in (20, 65, 100):
        result = analyse(model(length_m=40e3, nodes=nodes), modes=1)
        assert result.verdict == "unstable", nodes
        assert result.modes[0].real_1_s == pytest.approx(1.81e-8, rel=0.01)


def test_a_growing_mode_that_fails_the_resolution_check_is_unresolved_then_auto_resolves_it():
    """130 km from 220 km in a quiet NRLMSIS atmosphere: at N = 16 the in-plane pendular mode grows at
    +3.92e-4 1/s but differs from N = 12's by 1.3 % of |lambda| (the former verdict: stable); --nodes auto
    goes on to N = 21, where it is resolved (+3.94e-4 1/s): unstable."""
    case = {"altitude_m": 220e3, "length_m": 130e3, "atmosphere": "nrlmsis", "f107": 65.0, "f107a": 65.0, "ap": 0.0}
    coarse = analyse(model(**case, nodes=16), modes=4)
    growing = next(m for m in coarse.modes if m.real_1_s > 0)
    assert coarse.verdict == "unresolved" and not growing.resolved
    assert growing.real_1_s == pytest.approx(3.92e-4, rel=1e-2)
    auto = analyse_auto(model(**case), modes=4)
    assert auto.verdict == "unstable" and auto.nodes == next_nodes(16) == 21
    assert auto.max_real_1_s == pytest.approx(3.94e-4, rel=1e-2)


def test_the_undamped_drag_free_tether_is_stable_at_every_n_up_to_the_auto_bound():
    """Every eigenvalue is imaginary in theory; the computed real parts are round-off (<= 5e-12 omega at
    N = 120), 200 times below the threshold."""
    for nodes in (12, 40, 80, AUTO_MAX_NODES):
        result = analyse(model(tether_aerodynamics=False, subsatellite_aerodynamics=False, nodes=nodes), modes=3)
        assert result.verdict == "stable", (nodes, result.reason)


CASES = st.fixed_dictionaries(
    {
        "length_m": st.sampled_from([10e3, 20e3, 40e3, 80e3, 100e3]),
        "subsatellite_mass_kg": st.sampled_from([100.0, 250.0, 1000.0, 3000.0]),
        "damping_kg_s": st.sampled_from([0.0, 2.0]),
        "tether_aerodynamics": st.booleans(),
        "atmosphere": st.sampled_from(["ussa1976", "nrlmsis"]),
    }
)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(CASES, st.integers(12, 120))
def test_the_verdict_at_any_n_is_never_stable_when_the_converged_first_mode_grows(case, nodes):
    """Across lengths, masses, damping, drag and atmospheres: where --nodes auto finds a resolved growing mode,
    the verdict at any N from 12 to 120 is unstable or unresolved, never stable; and where the verdict at N is
    unstable, the converged one is not stable."""
    converged = analyse_auto(model(**case), modes=1)
    at_n = analyse(model(**case, nodes=nodes), modes=1)
    if converged.verdict == "unstable":
        assert at_n.verdict != "stable", (case, nodes, at_n.reason, converged.reason)
    if at_n.verdict == "unstable":
        assert converged.verdict != "stable", (case, nodes, at_n.reason, converged.reason)
