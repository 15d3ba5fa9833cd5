r"""Allan-variance analysis: the Allan family of variances with confidence intervals.

The Allan variance of a rate signal :math:`y` (a gyro's angular rate, an
accelerometer's specific force) at averaging time :math:`\tau = m\,\tau_0` is
half the mean squared difference of consecutive :math:`\tau`-averages,

.. math::

    \sigma^2(\tau) = \tfrac12 \langle (\bar y_{k+1} - \bar y_k)^2 \rangle
                   = \frac{1}{2\tau^2} \langle (x_{i+2m} - 2x_{i+m} + x_i)^2 \rangle,

with :math:`x` the integrated signal (the angle). Plotted on log-log axes, each
noise process of an inertial sensor has its own slope: quantization -1,
angle random walk -1/2, bias instability 0, rate random walk +1/2, rate ramp +1
(IEEE Std 952, annex C). :func:`allan` computes the variance at a grid of
taus, in the Rust core, in one pass over memory per tau, and puts a
confidence interval on every point from the Greenhall equivalent degrees of
freedom and the chi-squared distribution (NIST SP 1065, eq. 45).

Kinds (``kind=``): ``standard`` (non-overlapping), ``overlapping``,
``modified``, ``time`` (TDEV), ``hadamard``, ``overlapping_hadamard``,
``total``; see ``imunoise_core::allan::Kind`` for each estimator.

Example:
-------
>>> import numpy as np, imunoise
>>> rng = np.random.default_rng(1)
>>> y = 0.05 * rng.standard_normal(200_000)      # white rate noise, deg/s, 100 Hz
>>> r = imunoise.allan(y, rate=100.0, taus=[1.0, 10.0])
>>> r.tau
array([ 1., 10.])
>>> np.round(r.adev * np.sqrt(r.tau), 3)           # N = ADEV(1 s) = 0.05/sqrt(100)
array([0.005, 0.005])
>>> bool(np.all(r.ci_low < r.adev)) and bool(np.all(r.adev < r.ci_high))
True

"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from imunoise import _core
from imunoise.errors import InvalidParameterError, ShapeError, TooShortError

__all__ = ["KINDS", "NOISE_TYPES", "AllanResult", "allan"]

KINDS: tuple[str, ...] = tuple(_core.allan_kinds())

#: Names accepted for ``noise=``, mapped to the exponent ``alpha`` of the
#: rate's power spectrum :math:`S_y(f) \propto f^\alpha`.
NOISE_TYPES: dict[str, int] = {
    "white_phase": 2,
    "quantization": 2,
    "flicker_phase": 1,
    "white_rate": 0,
    "angle_random_walk": 0,
    "flicker_rate": -1,
    "bias_instability": -1,
    "random_walk_rate": -2,
    "rate_random_walk": -2,
}

_GRIDS = ("octave", "decade", "log", "all")
_NO_ALPHA = np.iinfo(np.int64).min


def _frozen(a: npt.ArrayLike, dtype: Any) -> npt.NDArray[Any]:
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class AllanResult:
    """The Allan-family deviation of one channel at a grid of taus.

    All arrays have shape ``(n_tau,)`` and are read-only. For rate input in
    unit ``u`` (deg/s, m/s^2, ...) ``avar`` is in ``u^2`` and ``adev``,
    ``ci_low``, ``ci_high`` in ``u``; for ``kind="time"`` they are the time
    variance and deviation, in ``u*s`` (an angle). For angle input in ``a``
    the deviation is in ``a/s``.

    Attributes
    ----------
    tau : (n_tau,) float
        Averaging times actually used, seconds (``m / rate``).
    m : (n_tau,) int
        Averaging factors (samples per cluster).
    avar, adev : (n_tau,) float
        Variance and deviation (its square root).
    n : (n_tau,) int
        Terms averaged at each tau (allantools' count).
    edf : (n_tau,) float
        Equivalent degrees of freedom (NaN where no interval was asked for).
    ci_low, ci_high : (n_tau,) float
        Bounds of the ``ci`` confidence interval of the deviation.
    alpha : (n_tau,) int
        Noise exponent the interval assumes: identified per tau (lag-1
        autocorrelation) or given; 0 white rate, -1 flicker rate, -2 random
        walk rate, 1 flicker phase, 2 white phase. -128 where no interval.
    kind : str
        The estimator.
    rate : float
        Sample rate, Hz.
    ci : float or None
        Confidence level of the interval (0.683 is 1 sigma).
    input : str
        ``"rate"`` or ``"angle"``.

    """

    tau: npt.NDArray[np.float64]
    m: npt.NDArray[np.int64]
    avar: npt.NDArray[np.float64]
    adev: npt.NDArray[np.float64]
    n: npt.NDArray[np.int64]
    edf: npt.NDArray[np.float64]
    ci_low: npt.NDArray[np.float64]
    ci_high: npt.NDArray[np.float64]
    alpha: npt.NDArray[np.int64]
    kind: str
    rate: float
    ci: float | None
    input: str = field(default="rate")

    def __len__(self) -> int:
        """Number of taus."""
        return int(self.tau.size)

    def to_dict(self) -> dict[str, Any]:
        """Plain lists and scalars (JSON-ready; NaN becomes None)."""

        def clean(a: npt.NDArray[Any]) -> list[Any]:
            if a.dtype.kind == "f":
                return [None if not math.isfinite(v) else float(v) for v in a.tolist()]
            return [int(v) for v in a.tolist()]

        return {
            "kind": self.kind,
            "input": self.input,
            "rate_hz": self.rate,
            "ci": self.ci,
            "tau_s": clean(self.tau),
            "m": clean(self.m),
            "avar": clean(self.avar),
            "adev": clean(self.adev),
            "n": clean(self.n),
            "edf": clean(self.edf),
            "ci_low": clean(self.ci_low),
            "ci_high": clean(self.ci_high),
            "alpha": clean(self.alpha),
        }


def _check_rate(rate: float) -> float:
    try:
        r = float(rate)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            f"rate {rate!r} is not a number; give the sample rate in Hz"
        ) from None
    if not math.isfinite(r) or r <= 0.0:
        raise InvalidParameterError(
            f"rate {rate!r} Hz is not a positive finite number; give the sample rate in Hz"
        )
    return r


def _factors(taus: str | npt.ArrayLike, rate: float, n_phase: int) -> tuple[list[int], bool]:
    """Averaging factors for ``taus`` and whether they were given explicitly."""
    if isinstance(taus, str):
        if taus not in _GRIDS:
            raise InvalidParameterError(
                f"unknown tau grid {taus!r}; choose one of {', '.join(_GRIDS)}, "
                "or give the taus in seconds"
            )
        return _core.tau_factors(taus, n_phase), False
    t = np.atleast_1d(np.asarray(taus, dtype=np.float64))
    if t.ndim != 1 or t.size == 0:
        raise ShapeError("taus must be a grid name or a non-empty 1-D sequence of seconds")
    bad = np.flatnonzero(~np.isfinite(t) | (t <= 0))
    if bad.size:
        raise InvalidParameterError(
            f"tau {t[bad[0]]!r} (position {bad[0]}) is not a positive finite number of seconds"
        )
    below = np.flatnonzero(t * rate < 1.0 - 1e-9)
    if below.size:
        raise InvalidParameterError(
            f"tau {t[below[0]]:g} s (position {below[0]}) is below the sample period "
            f"1/rate = {1.0 / rate:g} s; the shortest tau is one sample"
        )
    m = np.unique(np.rint(t * rate).astype(np.int64))
    return [int(v) for v in m], True


def _noise_alpha(noise: int | str | None) -> int | None:
    if noise is None or noise == "auto":
        return None
    if isinstance(noise, str):
        if noise not in NOISE_TYPES:
            raise InvalidParameterError(
                f"unknown noise type {noise!r}; choose auto, one of "
                f"{', '.join(NOISE_TYPES)}, or an exponent alpha from -2 to 2"
            )
        return NOISE_TYPES[noise]
    if isinstance(noise, bool) or not isinstance(noise, int | np.integer) or not -4 <= noise <= 2:
        raise InvalidParameterError(f"noise exponent {noise!r} is not an integer from -4 to 2")
    return int(noise)


def _check_names(kind: str, input_: str, ci: float | None) -> None:
    if kind not in KINDS:
        raise InvalidParameterError(
            f"unknown Allan kind {kind!r}; choose one of {', '.join(KINDS)}"
        )
    if input_ not in ("rate", "angle"):
        raise InvalidParameterError(
            f"unknown input {input_!r}; choose 'rate' (gyro rate, acceleration) or "
            "'angle' (integrated samples)"
        )
    if ci is not None and not (isinstance(ci, float | int) and 0.0 < ci < 1.0):
        raise InvalidParameterError(f"ci {ci!r} is not a confidence level between 0 and 1")


def _intervals(
    var: npt.NDArray[np.float64], edf: npt.NDArray[np.float64], ci: float
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Chi-squared interval of the deviation (SP 1065 eq. 45).

    The quantiles are the core's (``imunoise_core::special``; the same as
    ``scipy.stats.chi2.ppf`` to about 1e-14 relative, NaN where the EDF is).
    """
    tail = min(ci, 1.0 - ci) / 2.0
    df = np.ascontiguousarray(edf, dtype=np.float64)
    upper = _core.chi2_ppf(np.full(df.shape, 1.0 - tail), df)
    lower = _core.chi2_ppf(np.full(df.shape, tail), df)
    with np.errstate(invalid="ignore", divide="ignore"):
        lo = np.sqrt(edf * var / upper)
        hi = np.sqrt(edf * var / lower)
    return lo, hi


def _results(
    raw: list[tuple[Any, ...]], *, kind: str, rate: float, ci: float | None, input_: str
) -> list[AllanResult]:
    """AllanResults, with intervals, from the core's per-channel columns."""
    results = []
    for m, tau, n, var, a, edf in raw:
        if ci is None:
            lo = hi = np.full(var.shape, np.nan)
            a_out = np.full(var.shape, -128, dtype=np.int64)
        else:
            lo, hi = _intervals(var, edf, float(ci))
            a_out = np.where(a == _NO_ALPHA, -128, a)
        results.append(
            AllanResult(
                tau=_frozen(tau, np.float64),
                m=_frozen(m, np.int64),
                avar=_frozen(var, np.float64),
                adev=_frozen(np.sqrt(var), np.float64),
                n=_frozen(n, np.int64),
                edf=_frozen(edf, np.float64),
                ci_low=_frozen(lo, np.float64),
                ci_high=_frozen(hi, np.float64),
                alpha=_frozen(a_out, np.int64),
                kind=kind,
                rate=rate,
                ci=None if ci is None else float(ci),
                input=input_,
            )
        )
    return results


def allan(
    data: npt.ArrayLike,
    rate: float,
    *,
    kind: str = "overlapping",
    taus: str | npt.ArrayLike = "log",
    input: str = "rate",  # noqa: A002
    ci: float | None = 0.683,
    noise: int | str | None = None,
) -> AllanResult | tuple[AllanResult, ...]:
    """Allan-family deviation of a rate (or angle) log, with confidence intervals.

    Parameters
    ----------
    data : (n_samples,) or (n_samples, n_channels) array_like of float
        Samples at a constant ``rate``, in the sensor's unit (deg/s, rad/s,
        m/s^2, ...). Each column of 2-D data is analysed on its own, the
        columns in parallel.
    rate : float
        Sample rate in Hz; ``tau0 = 1/rate``.
    kind : str
        ``"overlapping"`` (default), ``"standard"``, ``"modified"``,
        ``"time"``, ``"hadamard"``, ``"overlapping_hadamard"`` or ``"total"``.
    taus : str or array_like of float
        ``"log"`` (about 10 taus a decade, default), ``"octave"`` (powers of
        two), ``"decade"`` (1, 2, 4 x 10^k), ``"all"``, or taus in seconds.
        Explicit taus are rounded to whole samples; taus too long for the
        record are dropped (with a warning when given explicitly).
    input : str
        ``"rate"`` (default): the samples are rates. ``"angle"``: they are
        integrated (angle, velocity, phase), and the result is for their rate.
    ci : float or None
        Confidence level of the intervals (default 0.683, one sigma);
        ``None`` skips the noise identification and the intervals.
    noise : None, str or int
        Noise type the intervals assume: ``None``/``"auto"`` identifies it at
        every tau from the lag-1 autocorrelation (Riley & Greenhall 2004); a
        name from :data:`NOISE_TYPES` or an exponent ``alpha`` fixes it.

    Returns
    -------
    AllanResult or tuple of AllanResult
        One result for 1-D data, one per column for 2-D data.

    Raises
    ------
    NonFiniteError
        A sample is NaN or infinite (the message gives channel and index).
    TooShortError
        No tau asked for fits in the record.
    InvalidParameterError, ShapeError
        A rate <= 0, a tau below ``1/rate``, an unknown name, a wrong shape.

    Examples
    --------
    >>> import numpy as np, imunoise
    >>> y = np.where(np.arange(1000) % 2 == 0, 1.0, -1.0)   # +1, -1, +1, ...
    >>> r = imunoise.allan(y, rate=1.0, taus=[1, 2, 3], ci=None)
    >>> np.round(r.adev, 6)                                   # sqrt(2)/m, 0 for even m
    array([1.414214, 0.      , 0.471405])

    """
    r = _check_rate(rate)
    _check_names(kind, input, ci)
    alpha = _noise_alpha(noise)
    try:
        arr = np.asarray(data, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ShapeError(f"data cannot be read as an array of floats: {e}") from None
    if arr.ndim not in (1, 2):
        raise ShapeError(
            f"data has shape {arr.shape}; give (n_samples,) or (n_samples, n_channels)"
        )
    n_samples = arr.shape[0]
    if arr.ndim == 2 and arr.shape[1] == 0:
        raise ShapeError(f"data has shape {arr.shape}: no channels")
    n_phase = n_samples + 1 if input == "rate" else n_samples
    if n_phase < 3:
        raise TooShortError(
            f"{n_samples} samples are too few for any Allan variance; record at least "
            f"{3 if input == 'rate' else 4} samples (thousands for a useful result)"
        )
    factors, explicit = _factors(taus, r, n_phase)
    raw = _core.allan(arr, factors, str(kind), str(input), r, alpha, ci is not None)
    if explicit and raw and raw[0][0].size < len(factors):
        kept = {int(v) for v in raw[0][0]}
        dropped = [f / r for f in factors if f not in kept]
        warnings.warn(
            f"taus {', '.join(f'{t:g} s' for t in dropped)} are too long for a record of "
            f"{n_samples / r:g} s and were dropped",
            stacklevel=2,
        )
    results = _results(raw, kind=str(kind), rate=r, ci=ci, input_=str(input))
    return results[0] if arr.ndim == 1 else tuple(results)
