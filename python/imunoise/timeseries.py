r"""Time-series models of a sensor's noise: ACF/PACF, AR and ARMA fits, state space.

The study (Hu 2019) models a static gyro's cleaned signal as an AR(p)
process, chooses ``p`` where the partial autocorrelation cuts off, finds
:math:`x_n = 0.174\,x_{n-1} + w_n` and builds the filter's state equation
from it (``A = 0.174``, ``H = 1``). This module does each step with
statsmodels and returns frozen results with ``to_dict()``:

* :func:`acf`, :func:`pacf`: correlograms with confidence bands.
* :func:`ar_order_pacf` (the study's cut-off rule) and :func:`ar_order_ic`
  (AIC/BIC, statsmodels ``ar_select_order``).
* :func:`fit_ar` (conditional least squares, ``AutoReg``),
  :func:`fit_arma` and :func:`select_arma` (exact Gaussian ML, ``ARIMA``).
* :func:`residual_diagnostics`: is what a fit leaves white and normal?
* State space, two ways. The study's: ``A`` and ``Q`` from the AR fit of
  the measured signal and ``R`` given (:meth:`ArFit.state_space`). The
  joint maximum-likelihood fit of the AR state and a white measurement
  noise (:func:`fit_ar_noise`, statsmodels ``SARIMAX`` with
  ``measurement_error=True``), with standard errors
  (:meth:`NoisyArFit.state_space`). Both return
  :class:`~imunoise.statespace.StateSpace`.

**A plain AR fit of a noisy signal underestimates the state's A.** If the
state is :math:`x_k = \phi x_{k-1} + w_k` (variance :math:`\gamma_x =
q/(1-\phi^2)`) and the sensor reads :math:`z_k = x_k + v_k` with
:math:`\operatorname{var} v = r`, then the lag-1 autocorrelation of
:math:`z` is :math:`\phi\,\gamma_x/(\gamma_x + r)`, and that is what an
AR(1) fit of :math:`z` returns: with the study's :math:`\phi = 0.174` and
:math:`r = q` it finds about 0.088. A filter built on the fitted value (and
on ``Q`` = the fit's residual variance, which absorbs most of ``r``) is
not the model of the sensor; :func:`fit_ar_noise` estimates
:math:`\phi, q, r` together (the model is identified when
:math:`\phi \ne 0`; with :math:`|\phi|` small, as in the study, ``q`` and
``r`` are poorly separated, and the standard errors say so).

All inputs are 1-D float64 series ``(n,)`` taken to have zero mean (remove
the bias first; :func:`imunoise.preprocess.remove_bias`); variances are in
the squared unit of the series, per sample (discrete time).

>>> import numpy as np
>>> from scipy.signal import lfilter
>>> from imunoise import timeseries
>>> x = lfilter([1.0], [1.0, -0.174], np.random.default_rng(0).standard_normal(50_000))
>>> fit = timeseries.fit_ar(x, timeseries.ar_order_pacf(x).order)
>>> fit.order, round(fit.coefficients[0], 2)
(1, 0.17)
>>> m = fit.state_space(r=1.0)
>>> m.A.shape, float(m.R[0, 0])
((1, 1), 1.0)
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import stats

from imunoise._series import Vector, series
from imunoise.diagnostics import NormalityResult, TestResult, ljung_box, normality
from imunoise.errors import FitError, InvalidParameterError, TooShortError
from imunoise.statespace import StateSpace

__all__ = [
    "ArFit",
    "ArOrder",
    "ArmaFit",
    "ArmaSearch",
    "Correlogram",
    "NoisyArFit",
    "ResidualDiagnostics",
    "acf",
    "ar_order_ic",
    "ar_order_pacf",
    "fit_ar",
    "fit_ar_noise",
    "fit_arma",
    "observed_phi",
    "pacf",
    "residual_diagnostics",
    "select_arma",
]


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _check_lags(n: int, nlags: int, what: str) -> None:
    if nlags < 1:
        raise InvalidParameterError(f"{what}: nlags = {nlags} must be >= 1")
    if nlags > n // 2 - 1:
        raise TooShortError(
            f"{what} to lag {nlags} needs at least {2 * (nlags + 1)} samples; the series "
            f"has {n}: ask at most {max(n // 2 - 1, 0)} lags"
        )


# --------------------------------------------------------------------------- correlograms


@dataclass(frozen=True)
class Correlogram:
    r"""An ACF or PACF at lags ``0 .. nlags`` with its confidence band.

    Attributes
    ----------
    kind : str
        ``"acf"`` or ``"pacf"``.
    lags : (nlags + 1,) int
    values : (nlags + 1,) float
        Correlations (``values[0] = 1``).
    band : float
        Half-width of the white-noise band, :math:`z_{1-\alpha/2}/\sqrt n`:
        under white noise (ACF) or beyond the AR order (PACF) a value falls
        outside it with probability ``alpha``.
    low, high : (nlags + 1,) float
        Confidence interval of each value (ACF: Bartlett's formula, which
        widens with lag; PACF: value plus or minus ``band``).
    n : int
        Samples.
    alpha : float

    """

    kind: str
    lags: npt.NDArray[np.int64]
    values: Vector
    band: float
    low: Vector
    high: Vector
    n: int
    alpha: float

    def outside(self) -> npt.NDArray[np.int64]:
        """Lags >= 1 whose value lies outside the white-noise band."""
        idx = np.flatnonzero(np.abs(self.values[1:]) > self.band) + 1
        return self.lags[idx]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "kind": self.kind,
            "lags": self.lags.tolist(),
            "values": self.values.tolist(),
            "band": self.band,
            "low": self.low.tolist(),
            "high": self.high.tolist(),
            "n": self.n,
            "alpha": self.alpha,
        }


def acf(x: npt.ArrayLike, *, nlags: int = 40, alpha: float = 0.05) -> Correlogram:
    """Sample autocorrelation (statsmodels ``acf``, FFT) with Bartlett intervals."""
    from statsmodels.tsa.stattools import acf as sm_acf  # noqa: PLC0415 (heavy import)

    a = series(x, "the ACF", min_length=4)
    _check_lags(a.size, nlags, "the ACF")
    r = sm_acf(a, nlags=nlags, fft=True, alpha=alpha, qstat=True, result_object=True)
    band = float(stats.norm.ppf(1 - alpha / 2) / math.sqrt(a.size))
    ci = np.asarray(r.confint)
    return Correlogram(
        kind="acf",
        lags=np.arange(nlags + 1),
        values=np.asarray(r.acf, dtype=np.float64),
        band=band,
        low=ci[:, 0].astype(np.float64),
        high=ci[:, 1].astype(np.float64),
        n=int(a.size),
        alpha=alpha,
    )


def pacf(
    x: npt.ArrayLike, *, nlags: int = 40, alpha: float = 0.05, method: str = "ywadjusted"
) -> Correlogram:
    """Sample partial autocorrelation (statsmodels ``pacf``, Yule-Walker by default)."""
    from statsmodels.tsa.stattools import pacf as sm_pacf  # noqa: PLC0415 (heavy import)

    a = series(x, "the PACF", min_length=4)
    _check_lags(a.size, nlags, "the PACF")
    values = np.asarray(sm_pacf(a, nlags=nlags, method=method), dtype=np.float64)
    band = float(stats.norm.ppf(1 - alpha / 2) / math.sqrt(a.size))
    low = values - band
    high = values + band
    low[0] = high[0] = 1.0
    return Correlogram(
        kind="pacf",
        lags=np.arange(nlags + 1),
        values=values,
        band=band,
        low=low,
        high=high,
        n=int(a.size),
        alpha=alpha,
    )


# --------------------------------------------------------------------------- AR order


@dataclass(frozen=True)
class ArOrder:
    """An AR order and how it was chosen.

    ``criterion`` is ``"pacf_cutoff"`` (``details``: the lags outside the
    band and the band) or ``"aic"``/``"bic"``/``"hqic"`` (``details``: the
    criterion of every order tried).
    """

    order: int
    criterion: str
    details: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {"order": self.order, "criterion": self.criterion, **self.details}


def ar_order_pacf(x: npt.ArrayLike, *, max_lag: int = 40, alpha: float = 0.05) -> ArOrder:
    r"""The study's rule: ``p`` is the last lag before the PACF first falls inside its band.

    With the band :math:`\pm z_{1-\alpha/2}/\sqrt n`, ``p`` is the lag just
    before the first lag whose partial autocorrelation lies inside it (0 if
    lag 1 already does). It is what reading a PACF plot by eye does; it
    misses an order whose early coefficients happen to be small, and lags
    beyond ``p`` that stray outside the band (about ``alpha`` of them do by
    chance) are listed in ``details["outside"]`` but ignored.
    """
    c = pacf(x, nlags=max_lag, alpha=alpha)
    inside = np.abs(c.values[1:]) <= c.band
    p = int(np.argmax(inside)) if inside.any() else max_lag
    return ArOrder(
        order=p,
        criterion="pacf_cutoff",
        details={"band": c.band, "outside": c.outside().tolist(), "max_lag": max_lag},
    )


def ar_order_ic(x: npt.ArrayLike, *, max_lag: int = 20, criterion: str = "bic") -> ArOrder:
    """AR order minimising AIC, BIC or HQIC (statsmodels ``ar_select_order``).

    All orders ``0 .. max_lag`` are fitted by least squares on the same
    sample (the first ``max_lag`` values held back), so their criteria are
    comparable. A constant is included in every candidate: statsmodels 0.15
    ``ar_select_order`` fails for ``trend="n"`` (it broadcasts an ``(n, 1)``
    against an ``(n,)`` array); for a zero-mean series the constant costs the
    same in every candidate and does not change the ranking.
    """
    from statsmodels.tsa.ar_model import ar_select_order  # noqa: PLC0415 (heavy import)

    if criterion not in ("aic", "bic", "hqic"):
        raise InvalidParameterError(f"criterion {criterion!r}: use 'aic', 'bic' or 'hqic'")
    a = series(x, "AR order selection", min_length=4)
    _check_lags(a.size, max_lag, "AR order selection")
    sel = ar_select_order(a, max_lag, ic=criterion, trend="c", glob=False)
    table = getattr(sel, criterion)
    values = {}
    for lags, value in table.items():
        order = 0 if lags == 0 else len(lags) if isinstance(lags, tuple) else int(lags)
        values[str(order)] = float(value)
    chosen = 0 if sel.ar_lags is None else len(sel.ar_lags)
    return ArOrder(
        order=chosen,
        criterion=criterion,
        details={"values": dict(sorted(values.items(), key=lambda kv: int(kv[0])))},
    )


# --------------------------------------------------------------------------- fits


@dataclass(frozen=True)
class ArFit:
    r"""An AR(p) fit :math:`x_k = \sum_j \phi_j x_{k-j} + w_k` (conditional least squares).

    Attributes
    ----------
    order : int
    coefficients, stderr : tuple of float
        :math:`\phi_1 .. \phi_p` and their standard errors.
    noise_variance : float
        Variance of ``w`` per sample (the residuals' mean square), unit^2.
    nobs : int
        Samples in the regression (``n - p``).
    aic, bic : float
        statsmodels' information criteria of the fit.
    stationary : bool
        All roots of the fitted AR polynomial outside the unit circle.
    criterion : str or None
        How the order was chosen (``"pacf_cutoff"``, ``"bic"``, ...), if given.
    residuals : (nobs,) float
        Not in ``to_dict``.

    """

    order: int
    coefficients: tuple[float, ...]
    stderr: tuple[float, ...]
    noise_variance: float
    nobs: int
    aic: float
    bic: float
    stationary: bool
    criterion: str | None
    residuals: Vector = field(repr=False, compare=False)

    def state_space(self, r: float) -> StateSpace:
        """The study's model: ``A`` from the coefficients, ``Q`` the noise variance, ``R = r``.

        For AR(0) the state is white noise (``A = 0``).
        """
        if not (math.isfinite(r) and r >= 0):
            raise InvalidParameterError(f"measurement variance r = {r!r} must be >= 0")
        phi = list(self.coefficients) or [0.0]
        return StateSpace.ar(phi, q=self.noise_variance, r=r)

    def to_dict(self) -> dict[str, Any]:
        """``{"order", "coefficients", "stderr", "noise_variance", "criterion", ...}``."""
        return {
            "order": self.order,
            "coefficients": list(self.coefficients),
            "stderr": list(self.stderr),
            "noise_variance": self.noise_variance,
            "criterion": self.criterion,
            "nobs": self.nobs,
            "aic": _num(self.aic),
            "bic": _num(self.bic),
            "stationary": self.stationary,
        }


def _stationary(phi: npt.ArrayLike) -> bool:
    c = np.atleast_1d(np.asarray(phi, dtype=np.float64))
    if c.size == 0:
        return True
    companion = np.zeros((c.size, c.size))
    companion[0] = c
    companion[1:, :-1] = np.eye(c.size - 1)
    return bool(np.max(np.abs(np.linalg.eigvals(companion))) < 1.0)


def _need(n: int, k: int, what: str) -> None:
    need = 10 + 3 * k
    if n < need:
        raise TooShortError(
            f"{what} has {k} coefficients and needs at least {need} samples; "
            f"the series has {n}: lower the order"
        )


def fit_ar(x: npt.ArrayLike, order: int, *, criterion: str | None = None) -> ArFit:
    """Fit AR(``order``) without a constant by conditional least squares (``AutoReg``).

    ``criterion`` only records how ``order`` was chosen.
    """
    from statsmodels.tsa.ar_model import AutoReg  # noqa: PLC0415 (heavy import)

    if order < 0:
        raise InvalidParameterError(f"AR order {order} must be >= 0")
    a = series(x, f"the AR({order}) fit", min_length=2)
    _need(a.size, order, f"the AR({order}) fit")
    if order == 0:
        s2 = float(np.mean(a**2))
        llf = -a.size / 2 * (math.log(2 * math.pi * s2) + 1)
        return ArFit(
            order=0,
            coefficients=(),
            stderr=(),
            noise_variance=s2,
            nobs=int(a.size),
            aic=-2 * llf + 2,
            bic=-2 * llf + math.log(a.size),
            stationary=True,
            criterion=criterion,
            residuals=a.copy(),
        )
    try:
        res = AutoReg(a, lags=order, trend="n").fit()
    except (np.linalg.LinAlgError, ValueError) as e:
        raise FitError(f"the AR({order}) fit failed: {e}") from None
    phi = tuple(float(v) for v in np.asarray(res.params))
    if not all(math.isfinite(v) for v in phi):
        raise FitError(f"the AR({order}) fit gave non-finite coefficients: {phi}")
    return ArFit(
        order=order,
        coefficients=phi,
        stderr=tuple(float(v) for v in np.asarray(res.bse)),
        noise_variance=float(res.sigma2),
        nobs=int(res.nobs),
        aic=float(res.aic),
        bic=float(res.bic),
        stationary=_stationary(phi),
        criterion=criterion,
        residuals=np.asarray(res.resid, dtype=np.float64),
    )


@dataclass(frozen=True)
class ArmaFit:
    r"""An ARMA(p, q) fit by exact Gaussian maximum likelihood (statsmodels ``ARIMA``).

    :math:`x_k = \sum_{j=1}^p \phi_j x_{k-j} + w_k + \sum_{j=1}^q \theta_j w_{k-j}`.

    Attributes
    ----------
    p, q : int
    ar, ma : tuple of float
        :math:`\phi` and :math:`\theta`.
    ar_stderr, ma_stderr : tuple of float
    sigma2, sigma2_stderr : float
        Innovation variance per sample, unit^2.
    llf, aic, bic : float
    nobs : int
    converged : bool
        Whether the optimiser reported convergence.
    residuals : (nobs,) float
        One-step prediction errors (not in ``to_dict``).

    """

    p: int
    q: int
    ar: tuple[float, ...]
    ma: tuple[float, ...]
    ar_stderr: tuple[float, ...]
    ma_stderr: tuple[float, ...]
    sigma2: float
    sigma2_stderr: float
    llf: float
    aic: float
    bic: float
    nobs: int
    converged: bool
    residuals: Vector = field(repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "order": [self.p, self.q],
            "ar": list(self.ar),
            "ma": list(self.ma),
            "ar_stderr": [_num(v) for v in self.ar_stderr],
            "ma_stderr": [_num(v) for v in self.ma_stderr],
            "sigma2": self.sigma2,
            "sigma2_stderr": _num(self.sigma2_stderr),
            "llf": self.llf,
            "aic": self.aic,
            "bic": self.bic,
            "nobs": self.nobs,
            "converged": self.converged,
        }


def fit_arma(x: npt.ArrayLike, p: int, q: int) -> ArmaFit:
    """Fit ARMA(p, q) without a constant by exact ML (statsmodels ``ARIMA``, state space).

    Stationarity and invertibility are enforced. A fit whose optimiser does
    not converge is returned with ``converged=False``; one that cannot be
    computed at all raises :class:`~imunoise.errors.FitError`.
    """
    from statsmodels.tools.sm_exceptions import ConvergenceWarning  # noqa: PLC0415
    from statsmodels.tsa.arima.model import ARIMA  # noqa: PLC0415 (heavy import)

    if p < 0 or q < 0:
        raise InvalidParameterError(f"ARMA order ({p}, {q}) must be >= 0")
    a = series(x, f"the ARMA({p}, {q}) fit", min_length=2)
    _need(a.size, p + q, f"the ARMA({p}, {q}) fit")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            res = ARIMA(a, order=(p, 0, q), trend="n").fit()
        except (np.linalg.LinAlgError, ValueError) as e:
            raise FitError(f"the ARMA({p}, {q}) fit failed: {e}") from None
    mle = res.mle_retvals or {}
    converged = bool(mle.get("converged", True)) and not any(
        issubclass(w.category, ConvergenceWarning) for w in caught
    )
    params = dict(zip(res.model.param_names, np.asarray(res.params), strict=True))
    bse = dict(zip(res.model.param_names, np.asarray(res.bse), strict=True))
    if not all(math.isfinite(float(v)) for v in params.values()):
        raise FitError(f"the ARMA({p}, {q}) fit gave non-finite parameters: {params}")
    ar_names = [f"ar.L{j}" for j in range(1, p + 1)]
    ma_names = [f"ma.L{j}" for j in range(1, q + 1)]
    return ArmaFit(
        p=p,
        q=q,
        ar=tuple(float(params[k]) for k in ar_names),
        ma=tuple(float(params[k]) for k in ma_names),
        ar_stderr=tuple(float(bse[k]) for k in ar_names),
        ma_stderr=tuple(float(bse[k]) for k in ma_names),
        sigma2=float(params["sigma2"]),
        sigma2_stderr=float(bse["sigma2"]),
        llf=float(res.llf),
        aic=float(res.aic),
        bic=float(res.bic),
        nobs=int(res.nobs),
        converged=converged,
        residuals=np.asarray(res.resid, dtype=np.float64),
    )


@dataclass(frozen=True)
class ArmaSearch:
    """An ARMA order search: the best fit (exact ML) and the criterion of every order tried.

    ``table`` maps ``"p,q"`` to the criterion (None where the fit failed),
    computed as ``search`` says (``"hannan_rissanen"`` or ``"mle"``).
    """

    best: ArmaFit
    criterion: str
    table: dict[str, float | None]
    search: str = "hannan_rissanen"

    def to_dict(self) -> dict[str, Any]:
        """The best fit's fields plus ``criterion``, ``search`` and ``table``."""
        return {
            **self.best.to_dict(),
            "criterion": self.criterion,
            "search": self.search,
            "table": self.table,
        }


def _hannan_rissanen(a: Vector, p: int, q: int) -> tuple[float, float] | None:
    """(AIC, BIC) of ARMA(p, q) at its Hannan-Rissanen estimates, or None."""
    from statsmodels.tsa.arima.model import ARIMA  # noqa: PLC0415 (heavy import)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            res = ARIMA(a, order=(p, 0, q), trend="n").fit(method="hannan_rissanen")
        except (np.linalg.LinAlgError, ValueError):
            return None
    aic, bic = float(res.aic), float(res.bic)
    return (aic, bic) if math.isfinite(aic) and math.isfinite(bic) else None


def select_arma(
    x: npt.ArrayLike,
    *,
    max_p: int = 2,
    max_q: int = 2,
    criterion: str = "bic",
    search: str = "hannan_rissanen",
) -> ArmaSearch:
    """Choose ARMA(p, q), ``p <= max_p``, ``q <= max_q`` (not (0, 0)), by AIC or BIC.

    ``search="hannan_rissanen"`` (default) ranks the candidates by the
    criterion at their Hannan-Rissanen estimates (regressions on a long-AR
    estimate of the innovations, then one exact likelihood evaluation;
    statsmodels ``ARIMA.fit(method="hannan_rissanen")``), about 4x faster
    than maximising every likelihood, and fits only the winner by exact ML
    (:func:`fit_arma`). ``search="mle"`` maximises every candidate's
    likelihood (``(max_p + 1)(max_q + 1) - 1`` fits: pass a segment of a
    long log).
    """
    if criterion not in ("aic", "bic"):
        raise InvalidParameterError(f"criterion {criterion!r}: use 'aic' or 'bic'")
    if search not in ("hannan_rissanen", "mle"):
        raise InvalidParameterError(f"search {search!r}: use 'hannan_rissanen' or 'mle'")
    if max_p < 0 or max_q < 0 or max_p + max_q == 0:
        raise InvalidParameterError(f"max_p = {max_p}, max_q = {max_q}: search at least one order")
    a = series(x, "the ARMA order search", min_length=2)
    table: dict[str, float | None] = {}
    fits: dict[tuple[int, int], ArmaFit] = {}
    for p in range(max_p + 1):
        for q in range(max_q + 1):
            if p + q == 0:
                continue
            _need(a.size, p + q, f"the ARMA({p}, {q}) fit")
            if search == "mle":
                try:
                    fits[p, q] = fit_arma(a, p, q)
                except FitError:
                    table[f"{p},{q}"] = None
                    continue
                table[f"{p},{q}"] = float(getattr(fits[p, q], criterion))
            else:
                ic = _hannan_rissanen(a, p, q)
                table[f"{p},{q}"] = None if ic is None else ic[0 if criterion == "aic" else 1]
    scored = {k: v for k, v in table.items() if v is not None}
    if not scored:
        raise FitError(f"no ARMA(p, q) with p <= {max_p}, q <= {max_q} could be fitted")
    best_key = min(scored, key=scored.__getitem__)
    bp, bq = (int(v) for v in best_key.split(","))
    best = fits[bp, bq] if (bp, bq) in fits else fit_arma(a, bp, bq)
    return ArmaSearch(best=best, criterion=criterion, table=table, search=search)


# --------------------------------------------------------------------------- AR + noise


@dataclass(frozen=True)
class NoisyArFit:
    r"""Joint ML fit of an AR(p) state observed in white noise (``SARIMAX``, measurement error).

    :math:`x_k = \sum_j \phi_j x_{k-j} + w_k`, :math:`z_k = x_k + v_k`,
    :math:`\operatorname{var} w = q`, :math:`\operatorname{var} v = r`.

    Attributes
    ----------
    order : int
    coefficients, stderr : tuple of float
        :math:`\phi` and standard errors.
    q, q_stderr, r, r_stderr : float
        Process and measurement variances per sample (unit^2) and their
        standard errors.
    llf, aic, bic : float
    nobs : int
    converged : bool
    cov_type : str
        How the standard errors were computed (statsmodels' ``cov_type``:
        ``"opg"``, the outer product of gradients).

    """

    order: int
    coefficients: tuple[float, ...]
    stderr: tuple[float, ...]
    q: float
    q_stderr: float
    r: float
    r_stderr: float
    llf: float
    aic: float
    bic: float
    nobs: int
    converged: bool
    cov_type: str

    def state_space(self) -> StateSpace:
        """``StateSpace.ar(phi, q, r)``: the model the filters take."""
        return StateSpace.ar(list(self.coefficients), q=self.q, r=self.r)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "order": self.order,
            "coefficients": list(self.coefficients),
            "stderr": [_num(v) for v in self.stderr],
            "q": self.q,
            "q_stderr": _num(self.q_stderr),
            "r": self.r,
            "r_stderr": _num(self.r_stderr),
            "llf": self.llf,
            "aic": self.aic,
            "bic": self.bic,
            "nobs": self.nobs,
            "converged": self.converged,
            "cov_type": self.cov_type,
        }


def fit_ar_noise(x: npt.ArrayLike, order: int = 1) -> NoisyArFit:
    """Fit an AR(``order``) state plus white measurement noise by exact ML.

    statsmodels ``SARIMAX(order=(p, 0, 0), measurement_error=True,
    trend="n")``, stationarity enforced, standard errors from the outer
    product of gradients. See the module docstring for why a plain AR fit
    of the noisy series is not the same model.

    The series is divided by its standard deviation before the fit, and
    the variances, their standard errors and the likelihood are scaled
    back: statsmodels' optimiser stops far from the optimum (and still
    reports convergence) on series whose variance is ~1e-6, as a gyro's is
    in rad/s, so the result must not depend on the unit.
    """
    from statsmodels.tools.sm_exceptions import ConvergenceWarning  # noqa: PLC0415
    from statsmodels.tsa.statespace.sarimax import SARIMAX  # noqa: PLC0415 (heavy import)

    if order < 1:
        raise InvalidParameterError(f"the AR state needs order >= 1 (got {order})")
    a = series(x, f"the AR({order}) + noise fit", min_length=2)
    _need(a.size, order + 2, f"the AR({order}) + noise fit")
    scale = float(np.std(a))
    if not scale > 0.0:
        raise FitError(f"the AR({order}) + noise fit needs a series that varies")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            res = SARIMAX(a / scale, order=(order, 0, 0), measurement_error=True, trend="n").fit(
                disp=False
            )
        except (np.linalg.LinAlgError, ValueError) as e:
            raise FitError(f"the AR({order}) + noise fit failed: {e}") from None
    mle = res.mle_retvals or {}
    converged = bool(mle.get("converged", True)) and not any(
        issubclass(w.category, ConvergenceWarning) for w in caught
    )
    params = dict(zip(res.model.param_names, np.asarray(res.params), strict=True))
    bse = dict(zip(res.model.param_names, np.asarray(res.bse), strict=True))
    names = [f"ar.L{j}" for j in range(1, order + 1)]
    var = scale * scale
    # x = scale * u: each sample's density gains a factor 1/scale.
    shift = float(res.nobs) * math.log(scale)
    return NoisyArFit(
        order=order,
        coefficients=tuple(float(params[k]) for k in names),
        stderr=tuple(float(bse[k]) for k in names),
        q=float(params["sigma2"]) * var,
        q_stderr=float(bse["sigma2"]) * var,
        r=float(params["var.measurement_error"]) * var,
        r_stderr=float(bse["var.measurement_error"]) * var,
        llf=float(res.llf) - shift,
        aic=float(res.aic) + 2.0 * shift,
        bic=float(res.bic) + 2.0 * shift,
        nobs=int(res.nobs),
        converged=converged,
        cov_type=str(res.cov_type),
    )


def observed_phi(phi: float, q: float, r: float) -> float:
    r"""Lag-1 autocorrelation of an AR(1) state in white noise, :math:`\phi\gamma_x/(\gamma_x+r)`.

    What a plain AR(1) fit of the measured signal converges to.

    >>> round(observed_phi(0.174, 1.0, 1.0), 4)
    0.0883
    """
    if not abs(phi) < 1.0:
        raise InvalidParameterError(f"phi = {phi} must satisfy |phi| < 1 (a stationary state)")
    gamma = q / (1.0 - phi * phi)
    return phi * gamma / (gamma + r)


# --------------------------------------------------------------------------- residuals


@dataclass(frozen=True)
class ResidualDiagnostics:
    """What a fit leaves behind: mean, variance, whiteness and normality."""

    mean: float
    variance: float
    ljung_box: TestResult
    normality: NormalityResult

    @property
    def white(self) -> bool:
        """Ljung-Box does not reject whiteness."""
        return not self.ljung_box.reject

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "mean": self.mean,
            "variance": self.variance,
            "white": self.white,
            "ljung_box": self.ljung_box.to_dict(),
            "normality": self.normality.to_dict(),
        }


def residual_diagnostics(
    residuals: npt.ArrayLike, *, model_df: int = 0, lags: int = 20
) -> ResidualDiagnostics:
    """Ljung-Box (with ``model_df`` = p + q) and normality of a fit's residuals."""
    a = series(residuals, "the residual diagnostics", min_length=max(lags + 2, 20))
    return ResidualDiagnostics(
        mean=float(a.mean()),
        variance=float(a.var()),
        ljung_box=ljung_box(a, lags=lags, model_df=model_df),
        normality=normality(a),
    )
