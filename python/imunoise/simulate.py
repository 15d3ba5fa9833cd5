r"""Synthetic inertial-sensor signals with known noise terms, from the Rust core.

:func:`simulate` sums independent IEEE Std 952 processes at sample rate
:math:`f_s`:

=====================  ================================  ===================================
term (keyword)         process                           Allan deviation
=====================  ================================  ===================================
``arw`` N              white rate, std :math:`N\sqrt{f_s}`  :math:`N/\sqrt\tau`
``bias_instability`` B  1/f rate on ``flicker_band``      :math:`0.6643\,B` (flat)
``rrw`` K              random walk, step :math:`K/\sqrt{f_s}`  :math:`K\sqrt{\tau/3}`
``quantization`` Q     white angle noise of std Q         :math:`\sqrt3\,Q/\tau`
``rate_ramp`` R        :math:`R\,t`                       :math:`R\tau/\sqrt2`
``ar``                 AR(p): ``(phi, sigma)``
``gauss_markov``       first order: ``(sigma, tau_c)``
=====================  ================================  ===================================

Units follow the rate unit ``u`` you choose (rad/s, deg/s, m/s^2): N in
``u*sqrt(s)`` (deg/sqrt(h) = 60 deg/sqrt(s)), B in ``u`` (deg/h = deg/s *
3600), K in ``u/sqrt(s)``, Q in ``u*s``, R in ``u/s``. The expected
overlapping Allan variance of white noise plus a random walk is exact for
every averaging factor ``m`` (VECTORS.md section 6):
:math:`\sigma_d^2/m + \sigma_{bd}^2 (2m^2+1)/(6m)`.

>>> import imunoise
>>> y = imunoise.simulate(60.0, 100.0, arw=0.005, seed=1)
>>> y.shape
(6000,)
>>> bool((y == imunoise.simulate(60.0, 100.0, arw=0.005, seed=1)).all())
True
"""

from __future__ import annotations

import math
import secrets
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from imunoise import _core
from imunoise.errors import InvalidParameterError

__all__ = ["simulate", "study_gyro"]


def simulate(
    duration: float,
    rate: float,
    *,
    arw: float = 0.0,
    bias_instability: float = 0.0,
    rrw: float = 0.0,
    quantization: float = 0.0,
    rate_ramp: float = 0.0,
    bias: float = 0.0,
    ar: tuple[Sequence[float], float] | None = None,
    gauss_markov: tuple[float, float] | None = None,
    flicker_band: tuple[float, float] | None = None,
    channels: int = 1,
    seed: int | None = None,
) -> npt.NDArray[np.float64]:
    """A static sensor's rate with the given noise terms.

    Parameters
    ----------
    duration : float
        Seconds; ``round(duration * rate)`` samples are made.
    rate : float
        Sample rate, Hz.
    arw, bias_instability, rrw, quantization, rate_ramp : float
        N [u*sqrt(s)], B [u], K [u/sqrt(s)], Q [u*s], R [u/s] (module table).
    bias : float
        Constant offset [u].
    ar : (phi, sigma) or None
        AR(p) coefficients and the std of its driving noise [u].
    gauss_markov : (sigma, tau_c) or None
        First-order Gauss-Markov: std [u] and correlation time [s].
    flicker_band : (f_lo, f_hi) or None
        Hz band of the 1/f spectrum; default ``0.1/duration`` to ``rate/4``.
    channels : int
        Independent channels (columns) to make, in parallel.
    seed : int or None
        Seed of the Xoshiro256++ streams; ``None`` draws one from the OS.

    Returns
    -------
    (n,) or (n, channels) float64 array
        The rate, in ``u``; 1-D when ``channels == 1``.

    """
    if not (math.isfinite(duration) and duration > 0 and math.isfinite(rate) and rate > 0):
        raise InvalidParameterError(
            f"duration {duration!r} s and rate {rate!r} Hz must be positive numbers"
        )
    if channels < 1:
        raise InvalidParameterError(f"channels = {channels} must be at least 1")
    phi, sigma = (list(ar[0]), float(ar[1])) if ar is not None else ([], 0.0)
    s = secrets.randbits(63) if seed is None else int(seed)
    if s < 0:
        raise InvalidParameterError(f"seed {seed} must be a non-negative integer")
    out = _core.simulate(
        float(rate),
        round(duration * rate),
        s,
        channels=int(channels),
        bias=float(bias),
        white=float(arw),
        flicker=float(bias_instability),
        flicker_band=flicker_band,
        random_walk=float(rrw),
        quantization=float(quantization),
        ramp=float(rate_ramp),
        ar=phi,
        ar_sigma=sigma,
        gauss_markov=gauss_markov,
    )
    return out[:, 0].copy() if channels == 1 else out


def study_gyro(seed: int | None = 0) -> npt.NDArray[np.float64]:
    """The raw gyro of Hu (2019), Table I: 0.5 h at 100 Hz, in deg/s.

    ARW 1.426 deg/sqrt(h) and bias instability 16.726 deg/h, as the study
    measured on its static ADIS16445.
    """
    return simulate(1800.0, 100.0, arw=1.426 / 60.0, bias_instability=16.726 / 3600.0, seed=seed)
