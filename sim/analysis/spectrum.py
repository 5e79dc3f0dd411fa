"""Amplitude spectrum of a logged signal (Fig. 6-3: the spectrum of the aileron delta_a).

The thesis does not say how its spectrum was computed; ours is the single-sided amplitude
spectrum of the mean-removed signal with a (periodic) Hann window, normalised by the window's
coherent gain: a sinusoid ``a sin(2 pi f0 t)`` with ``f0`` on a frequency bin shows a peak of
height ``a`` at ``f0``. Frequencies in Hz (the thesis quotes "less than 5 Hz").

Examples
--------
>>> import numpy as np
>>> t = np.arange(0, 100, 0.01); x = 0.3 * np.sin(2 * np.pi * 0.5 * t) + 7.0
>>> f, a = amplitude_spectrum(t, x)
>>> float(f[np.argmax(a)]), round(float(a.max()), 12)
(0.5, 0.3)
"""

from __future__ import annotations

import numpy as np

__all__ = ["amplitude_spectrum", "band_rms", "uniform_prefix"]


def uniform_prefix(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The samples up to the last one on the uniform grid of the first step (a run that
    stopped logs its last row off the ``log_dt`` grid).

    Examples
    --------
    >>> uniform_prefix(np.array([0.0, 0.5, 1.0, 1.2]), np.arange(4.0))[0].tolist()
    [0.0, 0.5, 1.0]
    """
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    if t.size < 2:
        return t, x
    k = np.round((t - t[0]) / (t[1] - t[0]))
    ok = np.abs(t - t[0] - k * (t[1] - t[0])) <= 1e-9 * max(1.0, abs(t[-1]))
    n = int(np.argmin(ok)) if not ok.all() else t.size
    return t[:n], x[:n]


def amplitude_spectrum(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(f_hz, amplitude)`` of ``x(t)`` (module docstring).

    Parameters
    ----------
    t : ndarray (N,)
        Uniform sample times (s), ``N >= 4``.
    x : ndarray (N,)
        Signal.

    Raises
    ------
    ValueError
        Fewer than 4 samples, non-uniform sampling or non-finite samples.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.size < 4 or t.shape != x.shape:
        raise ValueError(f"spectrum needs >= 4 samples of equal length, got t {t.shape}, "
                         f"x {x.shape}")
    dt = np.diff(t)
    if np.ptp(dt) > 1e-6 * dt.mean():
        raise ValueError("spectrum needs uniformly sampled times")
    if not np.all(np.isfinite(x)):
        raise ValueError("spectrum of a signal with non-finite samples (a run that diverged "
                         "before logging stopped?)")
    w = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(x.size) / x.size)  # periodic Hann
    X = np.fft.rfft((x - x.mean()) * w)
    amp = np.abs(X) / w.sum()
    amp[1:] *= 2.0
    return np.fft.rfftfreq(x.size, d=float(dt.mean())), amp


def band_rms(t: np.ndarray, x: np.ndarray, f_lo: float, f_hi: float) -> float:
    """RMS of the mean-removed ``x(t)`` carried by the frequencies ``f_lo <= f < f_hi`` (Hz).

    Parseval on the unwindowed FFT: the bands partition the variance, so
    ``band_rms(t, x, 0, inf)`` is the standard deviation of ``x`` (Fig. 6-3's "effort in the
    low frequency range, less than 5 Hz" is ``band_rms(t, x, 0, 5)``). Same sampling
    requirements as :func:`amplitude_spectrum`.

    Examples
    --------
    >>> t = np.arange(0, 100, 0.05); x = 0.3 * np.sin(2 * np.pi * 0.5 * t) + 0.1 * np.sin(
    ...     2 * np.pi * 7.0 * t)
    >>> round(band_rms(t, x, 0, 5), 12), round(band_rms(t, x, 5, np.inf), 12)
    (0.212132034356, 0.070710678119)
    >>> bool(np.isclose(band_rms(t, x, 0, np.inf), x.std()))
    True
    """
    f, _ = amplitude_spectrum(t, x)        # validates the sampling
    x = np.asarray(x, dtype=float)
    n = x.size
    power = np.abs(np.fft.rfft(x - x.mean())) ** 2 / n**2
    power[1:(n + 1) // 2] *= 2.0           # one-sided: every bin but 0 and Nyquist twice
    band = (f >= f_lo) & (f < f_hi)
    return float(np.sqrt(power[band].sum()))
