"""The streaming spectrum estimator on synthetic, unevenly sampled signals with known content."""

from collections.abc import Callable

import numpy as np
import pytest

from tether_analysis.core import NotReadyError, StreamingSpectrum
from tether_analysis.core import spectrum as spectrum_module

Signal = Callable[[float], float]


def feed(est: StreamingSpectrum, signal: Signal, duration: float, mean_interval: float, rng: np.random.Generator):
    """Samples at uneven times: intervals uniform in [0.5, 1.5] · mean_interval, from t = 0 to duration."""
    t = 0.0
    while t <= duration:
        est.add(t, signal(t))
        t += mean_interval * rng.uniform(0.5, 1.5)


def sine(amplitude: float, omega: float, phase: float = 0.0) -> Signal:
    return lambda t: amplitude * np.sin(omega * t + phase)


def bin_error(omega: float, true_omega: float, bin_width: float) -> float:
    return abs(omega - true_omega) / bin_width


def test_single_sinusoid_frequency_within_a_bin_and_a_tenth_interpolated(report):
    """Largest bin within 1 bin (the grid spacing); the log-parabola within 0.1 bin (Hann bias ≈ 0.02 bin)."""
    rng = np.random.default_rng(1)
    dt, n = 1.0, 512
    worst_bin, worst_peak = 0.0, 0.0
    for cycles in rng.uniform(15.0, 60.0, size=12):
        omega = 2 * np.pi * cycles / (n * dt)
        est = StreamingSpectrum(dt, n)
        feed(est, sine(1.3, omega, rng.uniform(0, 2 * np.pi)), n * dt + 2, dt, rng)
        s = est.spectrum()
        worst_bin = max(worst_bin, bin_error(s.omega[np.argmax(s.amplitude)], omega, s.bin_width))
        worst_peak = max(worst_peak, bin_error(s.peaks[0].omega, omega, s.bin_width))
    report(f"worst largest-bin error {worst_bin:.3f} bin, worst interpolated error {worst_peak:.4f} bin")
    assert worst_bin <= 1.0
    assert worst_peak <= 0.1


def test_sinusoid_amplitude_within_two_per_cent(report):
    """Peak height ≈ A: window scaling and scalloping corrected; the linear interpolation of samples h apart
    attenuates by ≈ (ω h)² / 12, here below 0.3 %, so 2 % bounds the whole error."""
    rng = np.random.default_rng(2)
    dt, n = 1.0, 512
    worst = 0.0
    for cycles, amplitude in zip(rng.uniform(10.0, 25.0, size=8), rng.uniform(0.1, 100.0, size=8), strict=True):
        omega = 2 * np.pi * cycles / (n * dt)
        est = StreamingSpectrum(dt, n)
        feed(est, lambda t, a=amplitude, w=omega: 7.0 + a * np.cos(w * t), n * dt + 2, 0.5 * dt, rng)
        worst = max(worst, abs(est.spectrum().peaks[0].amplitude / amplitude - 1))
    report(f"worst relative amplitude error {worst:.4f}")
    assert worst < 0.02


def test_two_separated_sinusoids_both_detected(report):
    """Two sinusoids 40 bins apart: exactly two peaks above 10 % (Hann sidelobes are below 3 %), each within
    0.1 bin and 2 % in amplitude."""
    rng = np.random.default_rng(3)
    dt, n = 2.0, 1024
    components = [(3.0, 2 * np.pi * 30.3 / (n * dt)), (1.0, 2 * np.pi * 70.8 / (n * dt))]
    est = StreamingSpectrum(dt, n)
    feed(est, lambda t: sum(a * np.sin(w * t) for a, w in components), n * dt + 4, 0.7 * dt, rng)
    s = est.spectrum()
    assert len(s.peaks) == 2
    for (amplitude, omega), peak in zip(components, s.peaks, strict=True):
        report(
            f"{omega:.5f} rad/s: error {bin_error(peak.omega, omega, s.bin_width):.4f} bin, "
            f"amplitude {peak.amplitude:.4f} (true {amplitude})"
        )
        assert bin_error(peak.omega, omega, s.bin_width) < 0.1
        assert peak.amplitude == pytest.approx(amplitude, rel=0.02)


def test_linear_detrend_removes_a_trend(report):
    """A ramp of 20 A over the window: with the mean removed it dominates the low bins (> A). Removed linearly,
    what is left below half the signal frequency is the least-squares slope of the sinusoid itself, a ramp of
    ≈ 6 A / (ω T) = 2.4 % of A across the window that leaks ≈ 0.7 % of A into bin 1: asserted < 2 %."""
    dt, n, amplitude = 1.0, 512, 1.0
    omega = 2 * np.pi * 40.4 / (n * dt)
    signal = lambda t: amplitude * np.sin(omega * t) + 20.0 * amplitude * t / (n * dt)  # noqa: E731
    low = {}
    for detrend in ("mean", "linear"):
        est = StreamingSpectrum(dt, n, detrend=detrend)
        feed(est, signal, n * dt + 2, dt, np.random.default_rng(4))
        s = est.spectrum()
        low[detrend] = s.amplitude[1:20].max()
        if detrend == "linear":
            assert bin_error(s.peaks[0].omega, omega, s.bin_width) < 0.1
    report(f"largest amplitude in bins 1-19: mean detrend {low['mean']:.3f}, linear detrend {low['linear']:.2e}")
    assert low["mean"] > amplitude
    assert low["linear"] < 0.02 * amplitude


def test_welch_averaging_reduces_the_noise_floor_variance(report):
    """White noise: one 4096-sample segment has a power floor with relative spread ≈ 1 (χ² with 2 degrees of
    freedom); 31 Hann segments of 256 at 50 % overlap average ≈ 29 independent ones, so the variance of the
    relative spread falls by ≈ 29; asserted > 15."""
    rng = np.random.default_rng(5)
    noise = rng.standard_normal(4096)
    spreads = {}
    for segment in (4096, 256):
        est = StreamingSpectrum(1.0, 4096, segment_samples=segment)
        for k, value in enumerate(noise):
            est.add(float(k), float(value))
        s = est.spectrum()
        power = s.amplitude[1:-1] ** 2
        spreads[segment] = (power.std() / power.mean(), s.segments)
    (single, one), (welch, many) = spreads[4096], spreads[256]
    report(
        f"relative spread of the power: {one} segment {single:.3f}, {many} segments {welch:.3f}, "
        f"variance ratio {(single / welch) ** 2:.1f}"
    )
    assert (one, many) == (1, 31)
    assert (single / welch) ** 2 > 15


def test_zero_padding_refines_the_grid_not_the_resolution(report):
    """Padding by 8 divides the grid spacing by 8, reproduces the unpadded bins exactly (every 8th point) and
    still cannot split two sinusoids 0.7 resolution bins apart."""
    dt, n = 1.0, 256
    resolution = 2 * np.pi / (n * dt)
    close = lambda t: np.sin(20.0 * resolution * t) + np.sin(20.7 * resolution * t)  # noqa: E731
    plain, padded = StreamingSpectrum(dt, n), StreamingSpectrum(dt, n, zero_pad=8, peak_threshold=0.5)
    for est in (plain, padded):
        feed(est, close, n * dt + 2, dt, np.random.default_rng(6))
    p, q = plain.spectrum(), padded.spectrum()
    report(
        f"bin width {p.bin_width:.5f} -> {q.bin_width:.5f} rad/s, resolution {q.resolution:.5f} rad/s, "
        f"{len(q.peaks)} peak(s) above 50 % for two sinusoids 0.7 bin apart"
    )
    assert q.bin_width == pytest.approx(p.bin_width / 8, rel=1e-12)
    assert q.resolution == pytest.approx(resolution, rel=1e-12)
    assert p.resolution == pytest.approx(resolution, rel=1e-12)
    np.testing.assert_allclose(q.amplitude[::8], p.amplitude, rtol=1e-10, atol=1e-14)
    assert len(q.peaks) == 1


def test_result_is_cached_until_the_buffer_changes(monkeypatch):
    """A second call without new grid samples returns the same object and runs no transform."""
    calls = []
    real_rfft = spectrum_module.rfft
    monkeypatch.setattr(spectrum_module, "rfft", lambda *a, **k: calls.append(1) or real_rfft(*a, **k))
    est = StreamingSpectrum(1.0, 64)
    for k in range(70):
        est.add(float(k), np.sin(0.5 * k))
    first = est.spectrum()
    assert est.spectrum() is first and len(calls) == 1
    assert est.add(69.5, 0.0) == 0  # between grid points: the buffer is unchanged
    assert est.spectrum() is first and len(calls) == 1
    assert est.add(71.2, 0.3) == 2
    second = est.spectrum()
    assert second is not first and len(calls) == 2
    assert second.t_end == 71.0 and first.t_end == 69.0
    with pytest.raises(ValueError, match="read-only"):
        second.amplitude[0] = 1.0


def test_rejects_bad_samples_naming_the_field():
    est = StreamingSpectrum(1.0, 16)
    est.add(0.0, 1.0)
    est.add(2.0, 3.0)
    before = est.uniform_samples()
    with pytest.raises(ValueError, match=r"^t: must be finite, got nan"):
        est.add(float("nan"), 1.0)
    with pytest.raises(ValueError, match=r"^t: must be finite, got inf"):
        est.add(float("inf"), 1.0)
    with pytest.raises(ValueError, match=r"^value: must be finite, got nan"):
        est.add(3.0, float("nan"))
    with pytest.raises(ValueError, match=r"^value: must be finite, got -inf"):
        est.add(3.0, float("-inf"))
    with pytest.raises(ValueError, match=r"^t: goes backwards, 1.5 < last t=2.0"):
        est.add(1.5, 1.0)
    assert est.add(2.0, 99.0) == 0  # duplicate time: ignored
    for kept, now in zip(before, est.uniform_samples(), strict=True):
        np.testing.assert_array_equal(kept, now)


def test_rejects_bad_settings():
    for kwargs, field in [
        ({"dt": 0.0}, "dt"),
        ({"buffer_samples": 3}, "buffer_samples"),
        ({"segment_samples": 65}, "segment_samples"),
        ({"overlap": 1.0}, "overlap"),
        ({"overlap": float("nan")}, "overlap"),
        ({"segment_samples": 4, "overlap": 0.9}, "overlap"),
        ({"detrend": "quadratic"}, "detrend"),
        ({"window": "blackman"}, "window"),
        ({"zero_pad": 0}, "zero_pad"),
        ({"zero_pad": 2.5}, "zero_pad"),
        ({"max_gap": 0.5}, "max_gap"),
        ({"peak_threshold": 0.0}, "peak_threshold"),
        ({"max_peaks": 0}, "max_peaks"),
    ]:
        with pytest.raises(ValueError, match=f"^{field}:"):
            StreamingSpectrum(**{"dt": 1.0, "buffer_samples": 64, **kwargs})


def test_uneven_samples_are_interpolated_onto_the_grid():
    """A straddling sample fills every grid point it passes, exactly for a linear signal (to rounding, 1e-12);
    the grid starts at the first sample and the ring buffer keeps the most recent buffer_samples points."""
    rng = np.random.default_rng(7)
    est = StreamingSpectrum(0.5, 40)
    arrivals = 10.0 + np.cumsum(rng.uniform(0.05, 1.7, size=60))
    written = sum(est.add(t, 3.0 - 2.0 * t) for t in arrivals)
    times, values = est.uniform_samples()
    assert written == np.floor((arrivals[-1] - arrivals[0]) / 0.5) + 1
    assert written > 40 and times.size == est.n_buffered == 40
    np.testing.assert_allclose(times, arrivals[0] + 0.5 * np.arange(written - 40, written), rtol=1e-12)
    np.testing.assert_allclose(values, 3.0 - 2.0 * times, rtol=1e-12)
    assert arrivals[-1] - 0.5 < times[-1] <= arrivals[-1]


def test_gap_longer_than_max_gap_resets_the_buffer():
    est = StreamingSpectrum(10.0, 8, max_gap=30.0)
    with pytest.raises(NotReadyError):
        est.spectrum()
    for k in range(10):
        est.add(10.0 * k, float(k))
    assert est.ready and est.n_buffered == 8
    assert est.add(120.0, 12.0) == 3  # a 30 s gap is not longer than max_gap: interpolated across
    assert est.n_buffered == 8
    assert est.add(150.5, 1.0) == 1  # 30.5 s: reset, the new grid starts at this sample
    assert not est.ready and est.n_buffered == 1
    times, values = est.uniform_samples()
    assert times.tolist() == [150.5] and values.tolist() == [1.0]
    with pytest.raises(NotReadyError):
        est.spectrum()
    assert est.add(171.0, 3.05) == 2
    np.testing.assert_allclose(est.uniform_samples()[1], [1.0, 2.0, 3.0], rtol=1e-12)


def test_libration_and_fast_oscillation_over_three_orbits(report):
    """y_l-like signal: 5 km offset, 1 km libration at 2.0e-3 rad/s, 200 m at 1.46e-2 rad/s, 5 m noise, sampled
    every 10 ± 3 s for ≈ 16000 s (3 orbits) onto a 10 s grid. Both peaks within 0.1 bin and 3 % in amplitude."""
    rng = np.random.default_rng(8)
    slow, fast = 2.0e-3, 1.46e-2
    signal = lambda t: 5e3 + 1e3 * np.sin(slow * t + 0.3) + 200.0 * np.sin(fast * t + 1.1) + 5.0 * rng.normal()  # noqa: E731
    est = StreamingSpectrum(10.0, 1600)
    t = 0.0
    while t <= 16010.0:
        est.add(t, signal(t))
        t += rng.uniform(7.0, 13.0)
    s = est.spectrum()
    assert s.n_samples == 1600 and s.time_span == pytest.approx(15990.0)
    assert len(s.peaks) == 2
    for (omega, amplitude), peak in zip([(slow, 1e3), (fast, 200.0)], s.peaks, strict=True):
        error = bin_error(peak.omega, omega, s.bin_width)
        report(
            f"{omega:.2e} rad/s: found {peak.omega:.5e} rad/s ({error:.4f} bin of {s.bin_width:.3e} rad/s), "
            f"amplitude {peak.amplitude:.1f} m (true {amplitude:.0f})"
        )
        assert error < 0.1
        assert peak.amplitude == pytest.approx(amplitude, rel=0.03)


def test_blackman_harris_finds_a_weak_line_beside_a_strong_one_where_hann_finds_sidelobes():
    """A line 70 dB below another, 12 bins away (Fig. 7's pendular and elastic peaks): through the 4-term
    Blackman-Harris window (sidelobes below -92 dB) the two lines are the only peaks above -80 dB beyond the
    mean's main lobe, each on its frequency; through Hann the strong line's sidelobes (-41 dB at 3.5 bins, ...)
    come out as peaks too."""
    dt, n = 10.0, 1024
    resolution = 2 * np.pi / (n * dt)
    strong, weak = 40.3 * resolution, 52.3 * resolution
    found = {}
    for window in ("blackman_harris", "hann"):
        estimator = StreamingSpectrum(dt, n, zero_pad=4, max_peaks=20, peak_threshold=1e-4, window=window,
                                      detrend="mean")
        for t in np.arange(n) * dt:
            estimator.add(float(t), float(np.sin(strong * t) + 10**-3.5 * np.sin(weak * t)))
        found[window] = [p for p in estimator.spectrum().peaks if p.omega > 5 * resolution]  # not the mean's lobe
    lines = found["blackman_harris"]
    assert len(lines) == 2
    assert abs(lines[0].omega - strong) < 0.01 * resolution and abs(lines[1].omega - weak) < 0.15 * resolution
    assert lines[1].amplitude == pytest.approx(10**-3.5, rel=0.05)
    assert len(found["hann"]) > 2
