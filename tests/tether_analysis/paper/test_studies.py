"""The nonlinear runs behind Figs. 7 and 8 agree with the linear analysis of the same model."""

import numpy as np

from tether_analysis.paper import studies


def test_fig7_spectral_peaks_sit_on_the_eigenfrequencies(report):
    for study in studies.fig7_spectra(orbits=4.0):
        peaks = np.array([p.omega for p in study.spectrum.peaks])
        for mode in study.stability.modes[:3]:
            offset = np.min(np.abs(peaks - mode.imag_rad_s)) / study.spectrum.resolution
            report(f"{study.label}: {mode.kind} {mode.imag_rad_s:.4e} rad/s, nearest peak {offset:.3f} bins away")
            assert offset <= 0.1


def test_fig8_fitted_growth_rate_is_the_linear_real_part(report):
    growth = studies.fig8_growth(orbits=4.0)
    deviation = growth.fitted_real_1_s / growth.linear_real_1_s - 1
    fitted, linear = growth.fitted_real_1_s, growth.linear_real_1_s
    report(f"95 km / 1000 kg: fitted n {fitted:.4e} 1/s, linear {linear:.4e} ({deviation:+.2%})")
    assert growth.linear_real_1_s > 0
    assert abs(deviation) < 0.02
    assert growth.modal_amplitude[-1] > growth.modal_amplitude[0]


def test_fig3_frequencies_converge_faster_than_real_parts():
    """Section III: the imaginary parts converge much faster than the real parts."""
    study = studies.fig3_convergence((10, 16, 24))
    values = study.eigenvalues["global, Chebyshev"]
    imag_error = np.abs(values.imag / study.reference.imag - 1)
    real_error = np.abs(values.real / study.reference.real - 1)
    assert np.all(imag_error[:, :3] < 1e-3)
    assert np.median(real_error) > 10 * np.median(imag_error)
