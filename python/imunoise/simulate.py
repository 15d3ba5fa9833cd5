r"""Synthetic gyro signals with known noise terms (for demos and tests).

The rate is the sum of independent IEEE Std 952 processes at sample rate
:math:`f_s`, :math:`\Delta t = 1/f_s`:

* angle random walk ``N`` (rate unit x sqrt(s)): white rate noise of
  per-sample standard deviation :math:`\sigma_d = N\sqrt{f_s}`;
  its Allan deviation is :math:`N/\sqrt{\tau}`.
* bias instability ``B`` (rate unit): flicker rate noise, one-sided PSD
  :math:`S(f) = B^2/(2\pi f)`, made by shaping white noise in the frequency
  domain; its Allan deviation flattens at :math:`\sqrt{2\ln 2/\pi}\,B = 0.664 B`.
* rate random walk ``K`` (rate unit / sqrt(s)): a random walk of the bias
  with per-sample step :math:`\sigma_{bd} = K/\sqrt{f_s}`; Allan deviation
  :math:`K\sqrt{\tau/3}`.

The expected overlapping Allan variance of the white plus random-walk parts
is exact for every averaging factor ``m`` (VECTORS.md section 6):
:math:`\sigma_d^2/m + \sigma_{bd}^2 (2m^2+1)/(6m)`.

>>> import imunoise
>>> y = imunoise.simulate.gyro(60.0, 100.0, arw=0.005, seed=1)
>>> y.shape
(6000,)
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

__all__ = ["gyro", "study_gyro"]


def _flicker(n: int, rate: float, b: float, rng: np.random.Generator) -> npt.NDArray[np.float64]:
    """Flicker (1/f) rate noise with one-sided PSD ``b^2 / (2 pi f)``."""
    w = rng.standard_normal(n)
    spec = np.fft.rfft(w)
    f = np.fft.rfftfreq(n, d=1.0 / rate)
    gain = np.zeros_like(f)
    # White noise of unit variance has one-sided PSD 2/rate; scale to S(f).
    gain[1:] = np.sqrt(b * b / (2.0 * math.pi * f[1:]) * rate / 2.0)
    return np.fft.irfft(spec * gain, n)


def gyro(
    duration: float,
    rate: float,
    *,
    arw: float = 0.0,
    bias_instability: float = 0.0,
    rrw: float = 0.0,
    bias: float = 0.0,
    seed: int | None = None,
) -> npt.NDArray[np.float64]:
    """A static gyro's rate, with the given noise terms.

    Parameters
    ----------
    duration : float
        Seconds; ``round(duration * rate)`` samples are made.
    rate : float
        Sample rate, Hz.
    arw : float
        Angle random walk N, in (rate unit) x sqrt(s), e.g. deg/sqrt(s)
        (deg/sqrt(h) / 60).
    bias_instability : float
        Bias instability B, in the rate unit (e.g. deg/s; deg/h / 3600).
    rrw : float
        Rate random walk K, in (rate unit) / sqrt(s).
    bias : float
        Constant offset, in the rate unit.
    seed : int or None
        Seed of numpy's PCG64 generator; the same seed gives the same signal.

    Returns
    -------
    (n,) float64 array
        The rate, in the unit the terms were given in.

    """
    n = round(duration * rate)
    rng = np.random.default_rng(seed)
    y = np.full(n, float(bias))
    if arw:
        y += arw * math.sqrt(rate) * rng.standard_normal(n)
    if bias_instability:
        y += _flicker(n, rate, bias_instability, rng)
    if rrw:
        y += np.cumsum(rrw / math.sqrt(rate) * rng.standard_normal(n))
    return y


def study_gyro(seed: int | None = 0) -> npt.NDArray[np.float64]:
    """The raw gyro of Hu (2019), Table I: 0.5 h at 100 Hz, in deg/s.

    ARW 1.426 deg/sqrt(h) and bias instability 16.726 deg/h, as the study
    measured on its static ADIS16445.
    """
    return gyro(1800.0, 100.0, arw=1.426 / 60.0, bias_instability=16.726 / 3600.0, seed=seed)
