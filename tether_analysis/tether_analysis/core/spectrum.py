"""On-line amplitude spectrum of an unevenly sampled signal, in rad/s.

Samples (t, value) arrive one at a time, unevenly in time. Each is interpolated linearly, together
with the previous raw sample, onto a uniform grid of interval dt, and the grid values go into a ring
buffer of fixed capacity. `spectrum()` detrends, windows, zero-pads and Fourier-transforms the most
recent segments of the buffer (Welch averaging), and picks the peaks.

Accuracy: with the Hann window a peak's frequency is found to ≈ 0.02 bin and its amplitude, corrected
for the window's response at the interpolated frequency, to ≈ 1 %, less the attenuation of the linear
interpolation, ≈ (ω h)² / 12 for raw samples h seconds apart. The log-parabola suits the Hann window;
with the rectangular window the frequency is only good to ≈ 0.2 bin.

Cost model:

- `add` is O(1) amortized: it writes one grid value per dt of elapsed time (at most
  ceil(max_gap / dt) + 1 for one sample, since a longer gap resets the buffer) and computes nothing else.
- `spectrum()` costs O(S · P log P), S segments of P = zero_pad · segment_samples points, but only
  when the buffer has changed since the last call; otherwise it returns the cached result in O(1).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from numpy.fft import rfft
from numpy.typing import NDArray

Detrend = Literal["none", "mean", "linear"]
Window = Literal["hann", "rectangular", "blackman_harris"]
#: Local maxima closer than this many resolution bins to a larger peak are taken for its window's main lobe or
#: first sidelobes and not reported (Hann: main lobe +-2 bins, first sidelobe at ~2.5 bins, -31 dB, the second at
#: 3.5 bins, -41 dB; the 4-term Blackman-Harris window: main lobe +-4 bins, every sidelobe below -92 dB).
SIDELOBE_BINS: dict[Window, float] = {"hann": 3.0, "rectangular": 3.0, "blackman_harris": 4.5}
#: The 4-term Blackman-Harris window's coefficients (Harris 1978, minimum 4-term: -92 dB sidelobes).
BLACKMAN_HARRIS = (0.35875, 0.48829, 0.14128, 0.01168)


class NotReadyError(RuntimeError):
    """The buffer does not yet hold one full segment."""


@dataclass(frozen=True)
class Peak:
    """A spectral peak: angular frequency (rad/s) and amplitude (signal units), interpolated between bins."""

    omega: float
    amplitude: float


@dataclass(frozen=True, eq=False)
class Spectrum:
    """One-sided amplitude spectrum; a sinusoid of amplitude A shows a peak of height ≈ A.

    omega and amplitude are read-only arrays (rad/s, signal units). peaks are sorted by decreasing
    amplitude. n_samples uniform samples were used, spanning time_span = (n_samples - 1) · dt seconds and
    ending at t_end. resolution = 2π / (segment_samples · dt) is the frequency resolution, bin_width =
    resolution / zero_pad the grid spacing, both in rad/s.
    """

    omega: NDArray[np.float64]
    amplitude: NDArray[np.float64]
    peaks: tuple[Peak, ...]
    n_samples: int
    time_span: float
    t_end: float
    segments: int
    resolution: float
    bin_width: float


def _is_int(value: object) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _window(kind: Window, size: int) -> NDArray[np.float64]:
    if kind == "rectangular":
        return np.ones(size)
    phase = 2.0 * np.pi * np.arange(size) / size  # periodic windows
    if kind == "blackman_harris":
        return sum((-1) ** k * a * np.cos(k * phase) for k, a in enumerate(BLACKMAN_HARRIS))
    return 0.5 - 0.5 * np.cos(phase)


class StreamingSpectrum:
    """Streaming spectrum estimator of one signal sampled at uneven times (s).

    dt: resampling interval (s). buffer_samples: window length, the capacity of the ring buffer of
    uniform samples. segment_samples: Welch segment length (default: the whole buffer, no averaging),
    segments overlapping by `overlap` and aligned on the most recent sample; their number follows from the
    buffer. detrend: per segment, none, mean or linear (least squares). window: Hann, rectangular or the 4-term
    Blackman-Harris (for peaks 80 dB below the largest). zero_pad: integer factor on the transform length.
    max_gap (s, default 10 dt): a sample arriving more than max_gap after the previous one resets the buffer and
    restarts the grid at its own time, rather than interpolating across the gap. Peaks: local maxima of at least
    peak_threshold times the largest non-DC amplitude, at most max_peaks, none within the window's SIDELOBE_BINS
    resolution bins of a larger one, located by quadratic interpolation of the log-amplitude on the three bins
    around each maximum.
    """

    def __init__(
        self,
        dt: float,
        buffer_samples: int,
        *,
        segment_samples: int | None = None,
        overlap: float = 0.5,
        detrend: Detrend = "mean",
        window: Window = "hann",
        zero_pad: int = 1,
        max_gap: float | None = None,
        peak_threshold: float = 0.1,
        max_peaks: int = 5,
    ) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt: must be finite and > 0, got {dt!r}")
        if not (_is_int(buffer_samples) and buffer_samples >= 4):
            raise ValueError(f"buffer_samples: must be an integer >= 4, got {buffer_samples!r}")
        segment = buffer_samples if segment_samples is None else segment_samples
        if not (_is_int(segment) and 4 <= segment <= buffer_samples):
            raise ValueError(f"segment_samples: must be in [4, buffer_samples={buffer_samples}], got {segment!r}")
        step = segment - round(overlap * segment) if 0 <= overlap < 1 else 0
        if step < 1:
            raise ValueError(f"overlap: must be in [0, 1) and leave a step of >= 1 sample, got {overlap!r}")
        if detrend not in get_args(Detrend):
            raise ValueError(f"detrend: must be one of {get_args(Detrend)}, got {detrend!r}")
        if window not in get_args(Window):
            raise ValueError(f"window: must be one of {get_args(Window)}, got {window!r}")
        if not (_is_int(zero_pad) and zero_pad >= 1):
            raise ValueError(f"zero_pad: must be an integer >= 1, got {zero_pad!r}")
        gap = 10.0 * dt if max_gap is None else max_gap
        if not (math.isfinite(gap) and gap >= dt):
            raise ValueError(f"max_gap: must be finite and >= dt={dt!r}, got {max_gap!r}")
        if not 0 < peak_threshold <= 1:
            raise ValueError(f"peak_threshold: must be in (0, 1], got {peak_threshold!r}")
        if not (_is_int(max_peaks) and max_peaks >= 1):
            raise ValueError(f"max_peaks: must be an integer >= 1, got {max_peaks!r}")

        self.dt = float(dt)
        self.buffer_samples = int(buffer_samples)
        self.segment_samples = int(segment)
        self.step = int(step)
        self.detrend: Detrend = detrend
        self.window: Window = window
        self.zero_pad = int(zero_pad)
        self.max_gap = float(gap)
        self.peak_threshold = float(peak_threshold)
        self.max_peaks = int(max_peaks)

        self._taper = _window(window, segment)
        self._nfft = self.zero_pad * segment
        # amplitude scale: a sinusoid of amplitude A gives |X| = A · sum(w) / 2 at its bin
        scale = np.full(self._nfft // 2 + 1, 2.0 / self._taper.sum())
        scale[0] /= 2.0
        if self._nfft % 2 == 0:
            scale[-1] /= 2.0
        self._scale = scale
        self._omega = 2.0 * np.pi * np.arange(scale.size) / (self._nfft * self.dt)
        self._omega.flags.writeable = False
        self._ramp = np.arange(segment) - 0.5 * (segment - 1)  # centred index, for the linear detrend

        self._buffer = np.empty(self.buffer_samples)
        self._cached: Spectrum | None = None
        self._cached_revision = -1
        self.revision = 0  # incremented whenever the buffer changes
        self.reset()

    def reset(self) -> None:
        """Empty the buffer and forget the last raw sample: the next sample starts a new grid."""
        self._head = 0  # next write position in the ring buffer
        self._count = 0
        self._t_last: float | None = None  # last raw sample
        self._v_last = 0.0
        self._t0 = 0.0  # grid origin: grid point k is at t0 + k dt
        self._k = 0  # index of the next grid point to fill
        self.revision += 1

    @property
    def n_buffered(self) -> int:
        """Number of uniform samples in the buffer (at most buffer_samples)."""
        return self._count

    @property
    def ready(self) -> bool:
        """Whether the buffer holds at least one full segment."""
        return self._count >= self.segment_samples

    def _push(self, value: float) -> None:
        self._buffer[self._head] = value
        self._head = (self._head + 1) % self.buffer_samples
        self._count = min(self._count + 1, self.buffer_samples)
        self._k += 1

    def add(self, t: float, value: float) -> int:
        """Add one sample at time t (s); return the number of uniform samples it wrote.

        Raises ValueError for a non-finite t or value, or a t before the last one. A sample at the
        same time as the last one is ignored. A sample more than max_gap after the last resets the buffer.
        """
        t, value = float(t), float(value)
        if not math.isfinite(t):
            raise ValueError(f"t: must be finite, got {t!r}")
        if not math.isfinite(value):
            raise ValueError(f"value: must be finite, got {value!r} at t={t!r}")
        t_last, v_last = self._t_last, self._v_last
        if t_last is not None:
            if t < t_last:
                raise ValueError(f"t: goes backwards, {t!r} < last t={t_last!r}")
            if t == t_last:
                return 0
        if t_last is None or t - t_last > self.max_gap:
            self.reset()
            self._t0, self._t_last, self._v_last = t, t, value
            self._push(value)
            return 1
        written = 0
        while (grid_t := self._t0 + self._k * self.dt) <= t:
            self._push(v_last + (value - v_last) * (grid_t - t_last) / (t - t_last))
            written += 1
        self._t_last, self._v_last = t, value
        if written:
            self.revision += 1
        return written

    def uniform_samples(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Copies of the buffered grid times (s) and values, oldest first."""
        n = self._count
        values = np.roll(self._buffer, -self._head) if n == self.buffer_samples else self._buffer[:n].copy()
        times = self._t0 + (self._k - n + np.arange(n)) * self.dt
        return times, values

    def spectrum(self) -> Spectrum:
        """The spectrum of the buffer, recomputed only if samples were written since the last call.

        Raises NotReadyError while the buffer holds less than one segment (see `ready`).
        """
        if self._cached is not None and self._cached_revision == self.revision:
            return self._cached
        if not self.ready:
            raise NotReadyError(f"{self._count} uniform samples buffered, a segment needs {self.segment_samples}")
        times, values = self.uniform_samples()
        seg, step = self.segment_samples, self.step
        segments = 1 + (values.size - seg) // step
        starts = values.size - seg - step * np.arange(segments)[::-1]
        x = values[starts[:, None] + np.arange(seg)]
        if self.detrend != "none":
            x = x - x.mean(axis=1, keepdims=True)
        if self.detrend == "linear":
            slope = x @ self._ramp / (self._ramp @ self._ramp)
            x = x - slope[:, None] * self._ramp
        power = np.mean(np.abs(rfft(x * self._taper, n=self._nfft, axis=1)) ** 2, axis=0)
        amplitude = np.sqrt(power) * self._scale
        amplitude.flags.writeable = False
        n_used = seg + step * (segments - 1)
        resolution = 2.0 * np.pi / (seg * self.dt)
        self._cached = Spectrum(
            omega=self._omega,
            amplitude=amplitude,
            peaks=self._peaks(amplitude),
            n_samples=int(n_used),
            time_span=(n_used - 1) * self.dt,
            t_end=float(times[-1]),
            segments=int(segments),
            resolution=resolution,
            bin_width=resolution / self.zero_pad,
        )
        self._cached_revision = self.revision
        return self._cached

    def _peaks(self, amplitude: NDArray[np.float64]) -> tuple[Peak, ...]:
        a = amplitude
        top = a[1:].max()
        if top <= 0:
            return ()
        inner = np.arange(1, a.size - 1)
        is_max = (a[inner] > a[inner - 1]) & (a[inner] >= a[inner + 1]) & (a[inner] >= self.peak_threshold * top)
        candidates = inner[is_max]
        found: list[int] = []
        guard = SIDELOBE_BINS[self.window] * self.zero_pad  # in grid bins
        for k in candidates[np.argsort(a[candidates])[::-1]]:
            if all(abs(k - j) > guard for j in found):  # a window sidelobe of a larger peak is no peak
                found.append(int(k))
            if len(found) == self.max_peaks:
                break
        log_a = np.log(np.maximum(a, np.finfo(float).tiny))
        bin_width = self._omega[1]
        peaks = []
        for k in found:
            left, centre, right = log_a[k - 1], log_a[k], log_a[k + 1]
            curvature = left - 2.0 * centre + right
            offset = 0.0 if curvature >= 0 else float(np.clip(0.5 * (left - right) / curvature, -0.5, 0.5))
            peaks.append(Peak(omega=float((k + offset) * bin_width), amplitude=float(a[k] / self._gain(offset))))
        return tuple(peaks)

    def _gain(self, offset: float) -> float:
        """Window response, relative to its peak, to a sinusoid `offset` bins away from a bin (scalloping)."""
        phase = np.exp(-2j * np.pi * (offset / self.zero_pad) * np.arange(self.segment_samples) / self.segment_samples)
        return float(abs(self._taper @ phase) / self._taper.sum())
