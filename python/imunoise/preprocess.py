r"""Preprocessing: the study's cleaning steps, each one inspectable.

Before a noise model is fitted the study (Hu 2019) cleans the static log:
it removes abnormal points by the 3-sigma rule, subtracts the bias, extracts
a trend, tests for periodic components and removes them by differencing.
Each function here does one of those steps and returns **the new signal and
a frozen record of what it did** (a :class:`Step` with ``to_dict()``), so a
report can say exactly what was changed and why.

=======================  ===============================================
:func:`remove_outliers`  3-sigma rule iterated to convergence, or the
                         robust median/MAD rule; drop or interpolate
:func:`remove_bias`      subtract the mean or the median
:func:`detrend`          polynomial (order by BIC) or exponential trend
:func:`find_periodicity` periodogram and Fisher's g test, line by line
:func:`remove_periodicity`  D-order differencing at the period, or
                         regression, or a notch filter
:func:`difference`       D-order differencing (for a unit root)
=======================  ===============================================

Arrays are 1-D ``(n,)`` float64 in the channel's unit (``u``: deg/s, m/s^2,
...); time is in seconds, ``t_i = i / rate``.

>>> import numpy as np
>>> from imunoise import preprocess
>>> rng = np.random.default_rng(0)
>>> x = 0.3 + 0.01 * rng.standard_normal(10_000)
>>> x[[100, 5000]] = 5.0                         # two spikes
>>> y, step = preprocess.remove_outliers(x, method="mad")
>>> step.n_flagged >= 2 and {100, 5000} <= set(step.indices)
True
>>> y, step = preprocess.remove_bias(y, unit="deg/s")
>>> round(step.value, 2), step.unit
(0.3, 'deg/s')
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
from scipy import optimize, signal, special

from imunoise._series import Vector, positive_rate, series
from imunoise.errors import FitError, InvalidParameterError, TooShortError

__all__ = [
    "BiasStep",
    "DifferenceStep",
    "Line",
    "OutlierStep",
    "Periodicity",
    "PeriodicityStep",
    "Periodogram",
    "Step",
    "TrendStep",
    "detrend",
    "difference",
    "find_periodicity",
    "fisher_g_pvalue",
    "periodogram",
    "remove_bias",
    "remove_outliers",
    "remove_periodicity",
]


def _num(v: float) -> float | None:
    """A JSON-ready float (NaN and infinity become None)."""
    return float(v) if math.isfinite(v) else None


@dataclass(frozen=True)
class Step:
    """What one preprocessing step did; ``step`` names it in reports and JSON."""

    step: ClassVar[str] = "step"

    def to_dict(self) -> dict[str, Any]:  # pragma: no cover (every subclass overrides)
        """Plain JSON-ready fields."""
        return {"step": self.step}


# --------------------------------------------------------------------------- outliers


@dataclass(frozen=True)
class OutlierStep(Step):
    """Outliers found and what was done with them.

    Attributes
    ----------
    method : str
        ``"sigma"`` (mean and standard deviation) or ``"mad"`` (median and
        1.4826 x median absolute deviation).
    k : float
        Threshold in units of the scale (3 for the 3-sigma rule).
    replace : str
        ``"drop"`` (samples removed: the series gets shorter and the time
        axis has holes) or ``"interpolate"`` (linear between neighbours).
    indices : tuple of int
        Sample indices (in the input) flagged as outliers, ascending.
    iterations : int
        Passes until no new sample was flagged.
    center, scale : float
        Center and scale of the kept samples at the last pass (unit ``u``).
    n_in, n_out : int
        Samples before and after.

    """

    step: ClassVar[str] = "outliers"
    method: str
    k: float
    replace: str
    indices: tuple[int, ...]
    iterations: int
    center: float
    scale: float
    n_in: int
    n_out: int

    @property
    def n_flagged(self) -> int:
        """How many samples were flagged."""
        return len(self.indices)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (all flagged indices are listed)."""
        return {
            "step": self.step,
            "method": self.method,
            "k": self.k,
            "replace": self.replace,
            "n_flagged": self.n_flagged,
            "fraction": self.n_flagged / self.n_in,
            "indices": list(self.indices),
            "iterations": self.iterations,
            "center": self.center,
            "scale": self.scale,
            "n_in": self.n_in,
            "n_out": self.n_out,
        }


def _center_scale(x: Vector, method: str) -> tuple[float, float]:
    if method == "sigma":
        return float(np.mean(x)), float(np.std(x, ddof=1)) if x.size > 1 else 0.0
    med = float(np.median(x))
    mad = 1.482602218505602 * float(np.median(np.abs(x - med)))
    if mad == 0.0:
        # More than half the samples share one value (coarse quantization):
        # fall back to the mean absolute deviation, scaled to sigma for a normal.
        mad = math.sqrt(math.pi / 2.0) * float(np.mean(np.abs(x - med)))
    return med, mad


def remove_outliers(
    x: npt.ArrayLike,
    *,
    method: str = "sigma",
    k: float = 3.0,
    replace: str = "interpolate",
    max_iter: int = 100,
) -> tuple[Vector, OutlierStep]:
    r"""Flag samples farther than ``k`` scales from the center, until none are left.

    Each pass computes the center :math:`c` and scale :math:`s` of the samples
    still kept and flags those with :math:`|x_i - c| > k s`; passes repeat
    until one flags nothing. ``method="sigma"`` is the study's 3-sigma rule
    (mean, standard deviation). Iterated on pure Gaussian noise it does not
    stop at the 0.27 % beyond 3 sigma: each pass shrinks the spread a little,
    and it settles at about 0.3-0.4 % of the samples. ``method="mad"`` uses the
    median and :math:`1.4826\,\mathrm{MAD}` (the standard deviation of a
    normal), which a burst of outliers cannot inflate, so it finds them in one
    or two passes.

    Parameters
    ----------
    x : (n,) array_like
        The channel, unit ``u``.
    method : {"sigma", "mad"}
        Center and scale: mean and standard deviation, or median and MAD.
    k : float
        Threshold in scales (> 0).
    replace : {"interpolate", "drop"}
        Interpolate linearly between kept neighbours (keeps the sampling
        uniform, which time-series models need), or drop the samples.
    max_iter : int
        Upper bound on the passes.

    Returns
    -------
    y : (n,) or (n - flagged,) float64
    step : OutlierStep

    """
    if method not in ("sigma", "mad"):
        raise InvalidParameterError(f"outlier method {method!r}: use 'sigma' or 'mad'")
    if replace not in ("interpolate", "drop"):
        raise InvalidParameterError(f"replace {replace!r}: use 'interpolate' or 'drop'")
    if not (math.isfinite(k) and k > 0):
        raise InvalidParameterError(f"k = {k!r}: the threshold must be a positive number")
    a = series(x, "outlier removal", min_length=3, allow_constant=True)
    keep = np.ones(a.size, dtype=bool)
    center, scale = _center_scale(a, method)
    iterations = 0
    for _ in range(max_iter):
        iterations += 1
        center, scale = _center_scale(a[keep], method)
        if scale == 0.0:
            break
        new = keep & (np.abs(a - center) > k * scale)
        if not new.any():
            break
        keep &= ~new
        if keep.sum() < 3:
            raise TooShortError(
                f"outlier removal flagged all but {int(keep.sum())} of {a.size} samples; "
                "the threshold k is too small or the data are not one channel"
            )
    flagged = np.flatnonzero(~keep)
    if replace == "drop":
        y = a[keep].copy()
    else:
        y = a.copy()
        if flagged.size:
            good = np.flatnonzero(keep)
            y[flagged] = np.interp(flagged, good, a[good])
    step = OutlierStep(
        method=method,
        k=float(k),
        replace=replace,
        indices=tuple(int(i) for i in flagged),
        iterations=iterations,
        center=center,
        scale=scale,
        n_in=int(a.size),
        n_out=int(y.size),
    )
    return y, step


# --------------------------------------------------------------------------- bias


@dataclass(frozen=True)
class BiasStep(Step):
    """The bias removed: ``value`` in ``unit`` (mean or median of the input)."""

    step: ClassVar[str] = "bias"
    method: str
    value: float
    unit: str | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {"step": self.step, "method": self.method, "value": self.value, "unit": self.unit}


def remove_bias(
    x: npt.ArrayLike, *, method: str = "mean", unit: str | None = None
) -> tuple[Vector, BiasStep]:
    """Subtract the mean (or median) of ``x``; the record keeps the value in ``unit``.

    ``unit`` is only a label for reports (the value is in the samples' unit).
    """
    if method not in ("mean", "median"):
        raise InvalidParameterError(f"bias method {method!r}: use 'mean' or 'median'")
    a = series(x, "bias removal", min_length=1, allow_constant=True)
    b = float(np.mean(a) if method == "mean" else np.median(a))
    return a - b, BiasStep(method=method, value=b, unit=unit)


# --------------------------------------------------------------------------- trend


@dataclass(frozen=True)
class TrendStep(Step):
    r"""The trend fitted and subtracted.

    ``model="polynomial"``: :math:`T(t) = \sum_{j=0}^{p} c_j t^j`, ``parameters``
    ``{"c0": .., "c1": ..}`` with :math:`c_j` in ``u / s^j``.
    ``model="exponential"``: :math:`T(t) = a + b\,e^{-t/\tau}`, ``parameters``
    ``{"a": .., "b": .., "tau_s": ..}``.

    Attributes
    ----------
    model : str
    order : int
        Polynomial order (``-1`` for the exponential).
    parameters, stderr : dict of str to float
        Estimates and standard errors. Polynomial standard errors are
        Newey-West (HAC), valid for autocorrelated noise; exponential ones
        come from the least-squares Jacobian (white-noise assumption).
    bic : dict of str to float
        BIC of every candidate tried (``"poly0"``, ..., ``"exponential"``).
    trend : (n,) float
        The fitted trend (not in ``to_dict``).

    """

    step: ClassVar[str] = "detrend"
    model: str
    order: int
    parameters: dict[str, float]
    stderr: dict[str, float]
    bic: dict[str, float]
    trend: Vector = field(repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (the trend array is left out)."""
        return {
            "step": self.step,
            "model": self.model,
            "order": self.order,
            "parameters": {k: _num(v) for k, v in self.parameters.items()},
            "stderr": {k: _num(v) for k, v in self.stderr.items()},
            "bic": {k: _num(v) for k, v in self.bic.items()},
        }


def _bic(rss: float, n: int, k: int) -> float:
    return n * math.log(max(rss, 1e-300) / n) + k * math.log(n)


def _exponential(t: Vector, y: Vector) -> tuple[Vector, Vector, Vector]:
    """Least squares ``a + b exp(-t/tau)``: (params, stderr, fitted)."""
    n = y.size
    head = float(np.mean(y[: max(n // 100, 3)]))
    tail = float(np.mean(y[-max(n // 10, 3) :]))
    span = float(t[-1] - t[0])

    def model(tt: Vector, a: float, b: float, tau: float) -> Vector:
        return a + b * np.exp(-tt / tau)

    try:
        p, cov = optimize.curve_fit(
            model,
            t,
            y,
            p0=(tail, head - tail, span / 5.0),
            bounds=([-np.inf, -np.inf, span * 1e-6], [np.inf, np.inf, span * 100.0]),
        )
    except (RuntimeError, ValueError) as e:
        raise FitError(f"the exponential trend a + b exp(-t/tau) did not converge: {e}") from None
    se = np.sqrt(np.clip(np.diag(cov), 0.0, np.inf))
    return np.asarray(p), se, model(t, *p)


def detrend(
    x: npt.ArrayLike,
    rate: float,
    *,
    model: str = "polynomial",
    order: int | None = None,
    max_order: int = 5,
) -> tuple[Vector, TrendStep]:
    r"""Fit and subtract a trend; the polynomial order is chosen by BIC.

    ``model="polynomial"`` fits orders ``0 .. max_order`` by least squares
    (on :math:`t / T`, ``T`` the duration, for conditioning) and keeps the one
    with the lowest :math:`\mathrm{BIC} = n \ln(\mathrm{RSS}/n) + (p+1)\ln n`
    (or ``order`` when given). The BIC takes the residuals to be white: with
    strongly autocorrelated noise it can pick a higher order than the truth.
    ``model="exponential"`` fits :math:`a + b\,e^{-t/\tau}` (warm-up drift);
    ``model="auto"`` takes whichever of the polynomials and the exponential
    has the lowest BIC.

    Parameters
    ----------
    x : (n,) array_like
        The channel, unit ``u``.
    rate : float
        Sample rate, Hz.
    model : {"polynomial", "exponential", "auto"}
        The trend's form (``"auto"``: lowest BIC of all candidates).
    order : int, optional
        Fix the polynomial order instead of choosing it.
    max_order : int
        Highest polynomial order tried.

    Returns
    -------
    residual : (n,) float64
        ``x`` minus the trend.
    step : TrendStep

    """
    if model not in ("polynomial", "exponential", "auto"):
        raise InvalidParameterError(
            f"trend model {model!r}: use 'polynomial', 'exponential' or 'auto'"
        )
    fs = positive_rate(rate)
    if order is not None and order < 0:
        raise InvalidParameterError(f"polynomial order {order} must be >= 0")
    top = max_order if order is None else order
    a = series(x, "detrending", min_length=max(top + 3, 5), allow_constant=True)
    n = a.size
    t = np.arange(n) / fs
    u = t / t[-1]
    bic: dict[str, float] = {}
    fits: dict[str, Vector] = {}
    if model in ("polynomial", "auto"):
        orders = range(top + 1) if order is None else [order]
        v = np.vander(u, top + 1, increasing=True)
        for p in orders:
            coef, *_ = np.linalg.lstsq(v[:, : p + 1], a, rcond=None)
            fitted = v[:, : p + 1] @ coef
            bic[f"poly{p}"] = _bic(float(np.sum((a - fitted) ** 2)), n, p + 1)
            fits[f"poly{p}"] = fitted
    exp_fit: tuple[Vector, Vector, Vector] | None = None
    if model in ("exponential", "auto"):
        try:
            exp_fit = _exponential(t, a)
        except FitError:
            if model == "exponential":
                raise
        else:
            bic["exponential"] = _bic(float(np.sum((a - exp_fit[2]) ** 2)), n, 3)
            fits["exponential"] = exp_fit[2]
    best = min(bic, key=bic.__getitem__)
    if best == "exponential" and exp_fit is not None:
        p_, se_, trend = exp_fit
        names = ("a", "b", "tau_s")
        step = TrendStep(
            model="exponential",
            order=-1,
            parameters=dict(zip(names, map(float, p_), strict=True)),
            stderr=dict(zip(names, map(float, se_), strict=True)),
            bic=bic,
            trend=trend,
        )
        return a - trend, step
    p = int(best.removeprefix("poly"))
    coef, se = _poly_hac(u, a, p)
    scale = float(t[-1]) ** np.arange(p + 1)  # c_j(t) = c_j(u) / T^j
    params = {f"c{j}": float(coef[j] / scale[j]) for j in range(p + 1)}
    errors = {f"c{j}": float(se[j] / scale[j]) for j in range(p + 1)}
    trend = fits[best]
    step = TrendStep(
        model="polynomial", order=p, parameters=params, stderr=errors, bic=bic, trend=trend
    )
    return a - trend, step


def _poly_hac(u: Vector, y: Vector, p: int) -> tuple[Vector, Vector]:
    """OLS of ``y`` on ``1, u, .., u^p`` with Newey-West standard errors (statsmodels)."""
    from statsmodels.regression.linear_model import OLS  # noqa: PLC0415 (heavy import)

    n = y.size
    lags = int(4.0 * (n / 100.0) ** (2.0 / 9.0))
    res = OLS(y, np.vander(u, p + 1, increasing=True)).fit(
        cov_type="HAC", cov_kwds={"maxlags": lags}
    )
    return np.asarray(res.params, dtype=np.float64), np.asarray(res.bse, dtype=np.float64)


# --------------------------------------------------------------------------- periodicity


@dataclass(frozen=True)
class Periodogram:
    """One-sided periodogram: ``power`` in ``u^2/Hz`` at ``freq`` (Hz), shape ``(n//2+1,)``."""

    freq: Vector
    power: Vector


def periodogram(x: npt.ArrayLike, rate: float) -> Periodogram:
    """The raw (boxcar, mean removed) periodogram of ``x`` (scipy.signal.periodogram)."""
    fs = positive_rate(rate)
    a = series(x, "the periodogram", min_length=4)
    f, p = signal.periodogram(a, fs=fs, window="boxcar", detrend="constant", scaling="density")
    return Periodogram(np.asarray(f, dtype=np.float64), np.asarray(p, dtype=np.float64))


def fisher_g_pvalue(g: float, m: int) -> float:
    r"""Exact p-value of Fisher's g statistic for ``m`` Fourier frequencies.

    Under white Gaussian noise the ordinates :math:`I_k` at the ``m``
    Fourier frequencies strictly between 0 and Nyquist are independent
    exponentials, and :math:`g = \max_k I_k / \sum_k I_k` has (Fisher 1929)

    .. math::

        P(g > x) = \sum_{j=1}^{\lfloor 1/x \rfloor} (-1)^{j-1}
                   \binom{m}{j} (1 - j x)^{m-1}.

    The terms are summed in log space. When the first term exceeds 30 the
    p-value is 1 to within 1e-13 (the terms behave like a Poisson series)
    and 1 is returned.

    >>> round(fisher_g_pvalue(0.5, 10), 6)     # 10 (0.5)^9 - 0: only j = 1 counts
    0.019531
    """
    if not 0.0 < g <= 1.0 or m < 2:
        return 1.0 if g <= 0.0 else 0.0 if g > 1.0 else 1.0
    first = math.log(m) + (m - 1) * math.log1p(-g)
    if first > math.log(30.0):
        return 1.0
    total = 0.0
    for j in range(1, math.floor(1.0 / g) + 1):
        base = 1.0 - j * g
        if base <= 0.0:
            break
        log_term = (
            special.gammaln(m + 1) - special.gammaln(j + 1) - special.gammaln(m - j + 1)
        ) + (m - 1) * math.log(base)
        term = math.exp(log_term)
        total += term if j % 2 else -term
        if term < 1e-17 * max(abs(total), 1e-300) and j > 1:
            break
    return min(max(total, 0.0), 1.0)


@dataclass(frozen=True)
class Line:
    """One spectral line tested.

    Attributes
    ----------
    frequency_hz, frequency_stderr_hz : float
        Refined frequency (least squares) and its Cramér-Rao standard error.
    period_s : float
        ``1 / frequency_hz``.
    amplitude, amplitude_stderr : float
        Sinusoid amplitude in ``u`` and its standard error.
    phase_rad : float
        Phase of ``amplitude * cos(2 pi f t + phase)``.
    g, pvalue : float
        Fisher's g of this line and its p-value (for the ``m`` frequencies).
    significant : bool
        ``pvalue < alpha``.

    """

    frequency_hz: float
    frequency_stderr_hz: float
    period_s: float
    amplitude: float
    amplitude_stderr: float
    phase_rad: float
    g: float
    pvalue: float
    significant: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {k: (_num(v) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class Periodicity:
    """Fisher's g test, line by line (strongest first).

    ``lines`` holds every line tested: the significant ones and, last, the
    first one that was not (where the search stopped). ``background`` says
    how the periodogram was normalised (``"flat"``: Fisher's original white
    noise null; ``"smooth"``: divided by a running median of the spectrum,
    so coloured noise such as AR(1) does not pass for a line).
    """

    lines: tuple[Line, ...]
    alpha: float
    background: str
    m: int
    residual: Vector = field(repr=False, compare=False)

    @property
    def significant(self) -> tuple[Line, ...]:
        """The lines with ``pvalue < alpha``."""
        return tuple(line for line in self.lines if line.significant)

    def to_dict(self) -> dict[str, Any]:
        """``{"significant", "period_s", "pvalue", ...}`` of the strongest line, and all lines."""
        top = self.lines[0]
        return {
            "significant": top.significant,
            "period_s": _num(top.period_s),
            "frequency_hz": _num(top.frequency_hz),
            "pvalue": top.pvalue,
            "alpha": self.alpha,
            "background": self.background,
            "fourier_frequencies": self.m,
            "lines": [line.to_dict() for line in self.lines],
        }


def _background(ordinates: Vector) -> Vector:
    """Smooth spectrum level under the ordinates, robust to lines (O(m)).

    A first, robust level is the block median divided by ln 2 (the median of
    a unit exponential); ordinates are clipped at 20 times that level (a line
    then weighs little; a unit exponential exceeds 20 with probability 2e-9)
    and averaged over a window of +-20 % of the frequency (at least 31, at
    most 2001 bins), so a steep low-frequency rise (flicker, random walk) is
    followed and a flat high end is averaged over many bins. The running
    mean's relative error, about 1/sqrt(window), is what keeps the
    false-alarm rate near alpha. Windows are reflected at 0 and Nyquist,
    where a spectrum is even.
    """
    m = ordinates.size
    width = int(np.clip(m // 50, 31, 1001))
    blocks = max(m // width, 1)
    edges = np.linspace(0, m, blocks + 1).astype(int)
    med = np.array([np.median(ordinates[lo:hi]) for lo, hi in _pairs(edges)])
    centers = (edges[:-1] + edges[1:] - 1) / 2.0
    rough = np.interp(np.arange(m), centers, med) / math.log(2.0)
    clipped = np.minimum(ordinates, 20.0 * rough)
    k = np.arange(1, m + 1)
    half = np.clip(np.rint(0.2 * k), 15, 1000).astype(np.int64)
    half = np.minimum(half, m - 1)
    pad = int(half.max())
    padded = np.concatenate([clipped[pad - 1 :: -1], clipped, clipped[: -pad - 1 : -1]])
    csum = np.concatenate([[0.0], np.cumsum(padded)])
    centre = np.arange(m) + pad
    level: Vector = (csum[centre + half + 1] - csum[centre - half]) / (2 * half + 1)
    return np.maximum(level / (1.0 - math.exp(-20.0)), np.finfo(np.float64).tiny)


def _pairs(edges: npt.NDArray[np.int_]) -> list[tuple[int, int]]:
    """Consecutive pairs ``(edges[i], edges[i+1])``."""
    return [(int(a), int(b)) for a, b in itertools.pairwise(edges.tolist())]


def _sinusoid(a: Vector, t: Vector, f: float) -> tuple[float, float, float, Vector]:
    """Least-squares ``c cos + s sin`` at frequency ``f``: (rss, amp, phase, fitted)."""
    w = 2.0 * math.pi * f * t
    basis = np.column_stack([np.cos(w), np.sin(w)])
    coef, *_ = np.linalg.lstsq(basis, a, rcond=None)
    fitted = basis @ coef
    amp = float(math.hypot(coef[0], coef[1]))
    phase = float(math.atan2(-coef[1], coef[0]))
    return float(np.sum((a - fitted) ** 2)), amp, phase, fitted


def find_periodicity(
    x: npt.ArrayLike,
    rate: float,
    *,
    alpha: float = 0.05,
    max_lines: int = 3,
    background: str = "smooth",
    min_cycles: int = 10,
) -> Periodicity:
    r"""Find periodic lines with Fisher's g test, strongest first.

    At each round the periodogram of the current residual is taken at the
    ``m = (n-1) // 2`` Fourier frequencies strictly between 0 and Nyquist
    (normalised by a smooth background when ``background="smooth"``); the
    largest ordinate gives :math:`g = I_{max}/\sum I_k` and its p-value
    (:func:`fisher_g_pvalue`). A significant line's frequency is refined by
    least squares within one bin, the sinusoid is subtracted, and the next
    round tests the residual; the search stops at the first line that is not
    significant (it is reported too) or after ``max_lines``.

    Fisher's null is white noise. Coloured noise (an AR(1) with phi = 0.5,
    a gyro's flicker) has a sloping spectrum whose high end passes for a line
    under that null; the default ``background="smooth"`` divides the
    periodogram by a robust running mean of itself (``_background``), which
    keeps the false-alarm rate near ``alpha`` for smooth spectra.
    ``background="flat"`` is Fisher's original test.

    Periods longer than ``1/min_cycles`` of the record are not tested
    (frequencies below ``min_cycles`` bins): a "line" that completes fewer
    than 10 cycles cannot be told from drift or from the steep low end of
    flicker and random-walk noise; that belongs to :func:`detrend`.

    Parameters
    ----------
    x : (n,) array_like
        The channel, unit ``u`` (at least 16 samples).
    rate : float
        Sample rate, Hz.
    alpha : float
        Level of each line's test.
    max_lines : int
        Most lines to test.
    background : {"smooth", "flat"}
        Null spectrum: smooth coloured noise, or white (Fisher's).
    min_cycles : int
        Lowest frequency tested, in cycles per record.

    Returns
    -------
    Periodicity
        The lines, and the residual with the significant sinusoids removed.

    """
    if background not in ("smooth", "flat"):
        raise InvalidParameterError(f"background {background!r}: use 'smooth' or 'flat'")
    if not 0.0 < alpha < 1.0:
        raise InvalidParameterError(f"alpha = {alpha!r} must be in (0, 1)")
    fs = positive_rate(rate)
    if min_cycles < 1:
        raise InvalidParameterError(f"min_cycles = {min_cycles} must be >= 1")
    a = series(x, "the periodicity test", min_length=max(16, 2 * min_cycles + 8))
    a = a - a.mean()
    n = a.size
    m = (n - 1) // 2
    first = min_cycles - 1  # index of bin k = min_cycles among k = 1 .. m
    t = np.arange(n) / fs
    resid = a.copy()
    lines: list[Line] = []
    for _ in range(max(max_lines, 1)):
        ordinates = np.abs(np.fft.rfft(resid)[1 : m + 1]) ** 2
        level = _background(ordinates) if background == "smooth" else np.full(m, ordinates.mean())
        ratio = (ordinates / level)[first:]
        k = int(np.argmax(ratio))
        g = float(ratio[k] / ratio.sum())
        pvalue = fisher_g_pvalue(g, ratio.size)
        k += first
        bin_hz = fs / n
        f0 = (k + 1) * bin_hz
        current = resid
        res = optimize.minimize_scalar(
            lambda f, r=current: _sinusoid(r, t, f)[0],
            bounds=(max(f0 - bin_hz, bin_hz / 2), min(f0 + bin_hz, fs / 2 - bin_hz / 2)),
            method="bounded",
            options={"xatol": bin_hz * 1e-4},
        )
        f = float(res.x)
        _, amp, phase, fitted = _sinusoid(resid, t, f)
        # Noise variance near f: the periodogram level there (mean I_k = n sigma^2).
        sigma2 = float(level[k]) / n
        amp_se = math.sqrt(2.0 * sigma2 / n)
        w_se = math.sqrt(24.0 * sigma2 / (max(amp, 1e-300) ** 2 * n**3))  # rad/sample
        line = Line(
            frequency_hz=f,
            frequency_stderr_hz=w_se * fs / (2.0 * math.pi),
            period_s=1.0 / f,
            amplitude=amp,
            amplitude_stderr=amp_se,
            phase_rad=phase,
            g=g,
            pvalue=pvalue,
            significant=pvalue < alpha,
        )
        lines.append(line)
        if not line.significant:
            break
        resid = resid - fitted
    return Periodicity(
        lines=tuple(lines), alpha=alpha, background=background, m=m - first, residual=resid
    )


@dataclass(frozen=True)
class PeriodicityStep(Step):
    """Periodic lines found and how they were removed.

    ``method``: ``"difference"`` (``y_t = x_t - x_{t-s}``, ``order`` times, at
    the lag ``s`` of each significant period; ``len`` falls by ``order * s``
    per lag), ``"regression"`` (fitted sinusoids subtracted) or ``"notch"``
    (zero-phase IIR notch of quality ``quality`` at each line). ``removed``
    is False when no line was significant (the signal is returned as it
    was).
    """

    step: ClassVar[str] = "periodicity"
    method: str
    test: Periodicity
    removed: bool
    lags_samples: tuple[int, ...]
    order: int
    quality: float | None
    n_in: int
    n_out: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "step": self.step,
            "method": self.method,
            "removed": self.removed,
            "lines": [line.to_dict() for line in self.test.significant],
            "lags_samples": list(self.lags_samples),
            "order": self.order,
            "quality": self.quality,
            "n_in": self.n_in,
            "n_out": self.n_out,
        }


def _seasonal_difference(a: Vector, lag: int, order: int) -> Vector:
    y = a
    for _ in range(order):
        if y.size <= lag:
            raise TooShortError(
                f"differencing at lag {lag} samples, order {order}, needs more than "
                f"{lag * order} samples; the series has {a.size}"
            )
        y = y[lag:] - y[:-lag]
    return y


def remove_periodicity(
    x: npt.ArrayLike,
    rate: float,
    *,
    method: str = "difference",
    order: int = 1,
    quality: float = 30.0,
    test: Periodicity | None = None,
    alpha: float = 0.05,
    max_lines: int = 3,
) -> tuple[Vector, PeriodicityStep]:
    r"""Test for periodic lines (:func:`find_periodicity`) and remove the significant ones.

    ``method="difference"`` is the study's: the ``order``-th seasonal
    difference :math:`(1 - B^s)^D x` at the period in samples
    :math:`s = \mathrm{round}(f_s / f)`. It removes the line and all its
    harmonics whatever their shape, but it is not free: it multiplies the
    white part of the noise variance by :math:`\binom{2D}{D}` (2 for D = 1)
    and leaves a unit root at lag ``s`` in the moving-average part, so an AR
    fit afterwards sees a different process; its gain
    :math:`|1 - e^{-i s \omega}|^2` is a comb that peaks at odd multiples of
    half the line's frequency, which a periodicity retest may report as
    lines. ``"regression"`` subtracts
    the fitted sinusoids (the noise is untouched); ``"notch"`` runs a
    zero-phase notch filter (``scipy.signal.iirnotch``, ``filtfilt``).
    """
    if method not in ("difference", "regression", "notch"):
        raise InvalidParameterError(
            f"periodicity removal {method!r}: use 'difference', 'regression' or 'notch'"
        )
    if order < 1:
        raise InvalidParameterError(f"differencing order {order} must be >= 1")
    fs = positive_rate(rate)
    a = series(x, "periodicity removal", min_length=16)
    found = test if test is not None else find_periodicity(a, fs, alpha=alpha, max_lines=max_lines)
    lines = found.significant
    lags: list[int] = []
    y = a
    if lines:
        if method == "difference":
            for line in lines:
                s = max(round(fs / line.frequency_hz), 1)
                if s not in lags:
                    lags.append(s)
            for s in lags:
                y = _seasonal_difference(y, s, order)
        elif method == "regression":
            y = a.mean() + found.residual
        else:
            for line in lines:
                b, c = signal.iirnotch(line.frequency_hz, quality, fs=fs)
                y = signal.filtfilt(b, c, y)
    step = PeriodicityStep(
        method=method,
        test=found,
        removed=bool(lines),
        lags_samples=tuple(lags),
        order=order if method == "difference" else 0,
        quality=quality if method == "notch" else None,
        n_in=int(a.size),
        n_out=int(y.size),
    )
    return np.asarray(y, dtype=np.float64), step


# --------------------------------------------------------------------------- differencing


@dataclass(frozen=True)
class DifferenceStep(Step):
    """``order``-th difference at ``lag`` samples: ``n_out = n_in - order * lag``."""

    step: ClassVar[str] = "difference"
    order: int
    lag: int
    n_in: int
    n_out: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "step": self.step,
            "order": self.order,
            "lag": self.lag,
            "n_in": self.n_in,
            "n_out": self.n_out,
        }


def difference(x: npt.ArrayLike, *, order: int = 1, lag: int = 1) -> tuple[Vector, DifferenceStep]:
    r"""The ``order``-th difference :math:`(1 - B^{lag})^{order} x` (for a unit root).

    >>> import numpy as np
    >>> y, step = difference(np.cumsum(np.arange(6.0)), order=2)
    >>> y.tolist(), step.n_out
    ([1.0, 1.0, 1.0, 1.0], 4)
    """
    if order < 1 or lag < 1:
        raise InvalidParameterError(f"order ({order}) and lag ({lag}) must be >= 1")
    a = series(x, "differencing", min_length=order * lag + 1, allow_constant=True)
    y = _seasonal_difference(a, lag, order)
    return y, DifferenceStep(order=order, lag=lag, n_in=int(a.size), n_out=int(y.size))
