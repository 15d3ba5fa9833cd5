r"""Statistical tests a noise model rests on: stationarity, normality, whiteness.

Thin, documented wrappers of statsmodels and scipy that return frozen
results with ``to_dict()`` and say in words what a result means.

* :func:`stationarity`: the augmented Dickey-Fuller test (null: a unit
  root, the series wanders) and KPSS (null: stationary) together. Their
  nulls are opposite, so only the joint reading is informative:

  =============  ==============  ==========================================
  ADF rejects    KPSS rejects    reading
  =============  ==============  ==========================================
  yes            no              stationary
  no             yes             unit root: difference the series
  yes            yes             stationary around a moving level, or long
                                 memory: detrend (or difference) and retest
  no             no              inconclusive: too few samples to tell
  =============  ==============  ==========================================

* :func:`normality`: Jarque-Bera, D'Agostino-Pearson K^2, Anderson-Darling.
  With 1e5 or more samples every test rejects for departures too small to
  matter (and a quantized sensor's steps alone make the data non-normal);
  the result then carries a warning, and the skewness and excess kurtosis
  are the figures to judge.
* :func:`ljung_box`: is a series (a fit's residuals) white up to lag h?

>>> import numpy as np
>>> from imunoise import diagnostics
>>> x = np.random.default_rng(0).standard_normal(5_000)
>>> s = diagnostics.stationarity(x)
>>> s.verdict
'stationary'
>>> bool(diagnostics.ljung_box(x, lags=10).pvalue > 0.01)
True
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from scipy import stats

from imunoise._series import Vector, series
from imunoise.errors import InvalidParameterError, TooShortError

if TYPE_CHECKING:
    import numpy.typing as npt

__all__ = [
    "LARGE_SAMPLE",
    "NormalityResult",
    "StationarityResult",
    "TestResult",
    "ljung_box",
    "normality",
    "stationarity",
]

#: From this many samples on, normality tests reject for negligible departures.
LARGE_SAMPLE = 100_000


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


@dataclass(frozen=True)
class TestResult:
    """One hypothesis test.

    Attributes
    ----------
    name : str
        The test (``"adf"``, ``"kpss"``, ``"jarque_bera"``, ...).
    null : str
        The null hypothesis, in words.
    statistic, pvalue : float
    alpha : float
        Level used for ``reject``.
    details : dict
        Test-specific figures (lags used, critical values, the bound a
        tabulated p-value was clipped at, ...).

    """

    __test__ = False  # not a pytest class

    name: str
    null: str
    statistic: float
    pvalue: float
    alpha: float
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def reject(self) -> bool:
        """Whether the null is rejected at ``alpha``."""
        return self.pvalue < self.alpha

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "name": self.name,
            "null": self.null,
            "statistic": _num(self.statistic),
            "pvalue": _num(self.pvalue),
            "alpha": self.alpha,
            "reject": self.reject,
            **self.details,
        }


@dataclass(frozen=True)
class StationarityResult:
    """ADF and KPSS and their joint reading (``verdict``, ``meaning``)."""

    adf: TestResult
    kpss: TestResult
    verdict: str
    meaning: str

    def to_dict(self) -> dict[str, Any]:
        """``{"adf": {...}, "kpss": {...}, "verdict", "meaning"}``."""
        return {
            "adf": self.adf.to_dict(),
            "kpss": self.kpss.to_dict(),
            "verdict": self.verdict,
            "meaning": self.meaning,
        }


_READINGS = {
    (True, False): ("stationary", "ADF rejects a unit root and KPSS does not reject stationarity"),
    (False, True): (
        "unit root",
        "ADF cannot reject a unit root and KPSS rejects stationarity: difference the series",
    ),
    (True, True): (
        "trend or long memory",
        (
            "both reject: stationary around a moving level, or long memory (e.g. a gyro's "
            "flicker or rate random walk over a long record); detrend or difference and retest"
        ),
    ),
    (False, False): (
        "inconclusive",
        "neither rejects: too few samples to tell a unit root from stationarity",
    ),
}


def stationarity(
    x: npt.ArrayLike,
    *,
    regression: str = "c",
    max_lag: int | None = None,
    alpha: float = 0.05,
) -> StationarityResult:
    r"""ADF and KPSS tests of ``x`` (statsmodels ``adfuller``, ``kpss``).

    Parameters
    ----------
    x : (n,) array_like
        The series (at least 20 samples).
    regression : {"c", "ct"}
        Deterministic part: a constant, or a constant and a linear trend.
    max_lag : int, optional
        Most lagged differences in the ADF regression, chosen by AIC up to
        this. Default :math:`\min(12 (n/100)^{1/4}, 20)`: statsmodels'
        Schwert rule alone gives 120 lags at 1e6 samples and minutes of work.
    alpha : float
        Level of both tests.

    KPSS p-values come from a table (0.01 to 0.10): outside it they are
    clipped, and ``details["pvalue_bound"]`` says so (``"at most"`` 0.01, ``"at least"`` 0.10).

    """
    from statsmodels.tsa.stattools import adfuller, kpss  # noqa: PLC0415 (heavy import)

    if regression not in ("c", "ct"):
        raise InvalidParameterError(f"regression {regression!r}: use 'c' or 'ct'")
    a = series(x, "the stationarity tests", min_length=20)
    n = a.size
    lag = int(min(12.0 * (n / 100.0) ** 0.25, 20.0)) if max_lag is None else int(max_lag)
    if lag < 0 or lag > n // 2 - 3:
        raise TooShortError(
            f"the ADF test with {lag} lags needs more than {2 * (lag + 3)} samples; "
            f"the series has {n}: ask fewer lags"
        )
    ar = adfuller(a, maxlag=lag, regression=regression, autolag="AIC", result_object=True)
    adf = TestResult(
        name="adf",
        null="unit root (not stationary)",
        statistic=float(ar.statistic),
        pvalue=float(ar.pvalue),
        alpha=alpha,
        details={
            "lags": int(ar.lags),
            "max_lag": lag,
            "nobs": int(ar.nobs),
            "regression": regression,
            "critical_values": {k: float(v) for k, v in ar.critical_values.items()},
        },
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        kr = kpss(a, regression=regression, nlags="auto", result_object=True)
    bound = None
    for w in caught:
        text = str(w.message)
        if "is smaller than the p-value returned" in text:
            bound = "at most"  # the true p-value is below the one reported
        elif "is greater than the p-value returned" in text:
            bound = "at least"  # the true p-value is above the one reported
    kp = TestResult(
        name="kpss",
        null="stationary" + (" around a linear trend" if regression == "ct" else ""),
        statistic=float(kr.statistic),
        pvalue=float(kr.pvalue),
        alpha=alpha,
        details={
            "lags": int(kr.lags),
            "regression": regression,
            "critical_values": {k: float(v) for k, v in kr.critical_values.items()},
            "pvalue_bound": bound,
        },
    )
    verdict, meaning = _READINGS[adf.reject, kp.reject]
    return StationarityResult(adf=adf, kpss=kp, verdict=verdict, meaning=meaning)


@dataclass(frozen=True)
class NormalityResult:
    """Three normality tests, the shape figures, and the large-sample warning."""

    jarque_bera: TestResult
    dagostino: TestResult
    anderson_darling: TestResult
    skewness: float
    excess_kurtosis: float
    n: int
    warning: str | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "jarque_bera": self.jarque_bera.to_dict(),
            "dagostino": self.dagostino.to_dict(),
            "anderson_darling": self.anderson_darling.to_dict(),
            "skewness": _num(self.skewness),
            "excess_kurtosis": _num(self.excess_kurtosis),
            "n": self.n,
            "warning": self.warning,
        }


def normality(x: npt.ArrayLike, *, alpha: float = 0.05) -> NormalityResult:
    """Jarque-Bera, D'Agostino K^2 (scipy) and Anderson-Darling (statsmodels ``normal_ad``).

    ``x`` needs at least 20 samples. From :data:`LARGE_SAMPLE` samples on
    the result's ``warning`` says that a rejection may be of no practical
    consequence.
    """
    from statsmodels.stats.diagnostic import normal_ad  # noqa: PLC0415 (heavy import)

    a = series(x, "the normality tests", min_length=20)
    n = a.size
    jb = stats.jarque_bera(a)
    da = stats.normaltest(a)
    ad_stat, ad_p = normal_ad(a)
    null = "normal distribution"
    warning = None
    if n >= LARGE_SAMPLE:
        warning = (
            f"{n} samples: at this size the tests reject departures from normality too "
            "small to matter (and a quantized sensor is never exactly normal); judge the "
            "skewness and excess kurtosis by their size instead"
        )
    return NormalityResult(
        jarque_bera=TestResult("jarque_bera", null, float(jb.statistic), float(jb.pvalue), alpha),
        dagostino=TestResult("dagostino", null, float(da.statistic), float(da.pvalue), alpha),
        anderson_darling=TestResult("anderson_darling", null, float(ad_stat), float(ad_p), alpha),
        skewness=float(stats.skew(a)),
        excess_kurtosis=float(stats.kurtosis(a)),
        n=int(n),
        warning=warning,
    )


def ljung_box(
    x: npt.ArrayLike, *, lags: int = 20, model_df: int = 0, alpha: float = 0.05
) -> TestResult:
    r"""Ljung-Box test of whiteness up to ``lags``.

    :math:`Q = n(n+2)\sum_{k=1}^{h} \hat\rho_k^2/(n-k)`, chi-squared with
    ``lags - model_df`` degrees of freedom under the null (pass
    ``model_df = p + q`` for the residuals of an ARMA(p, q) fit). The
    autocorrelations come from statsmodels ``acf`` with the FFT (``Q`` is its
    ``qstat``): ``acorr_ljungbox`` computes them by direct correlation, which
    is O(n^2) and takes a minute at 2e5 samples; the figures are the same.
    """
    from statsmodels.tsa.stattools import acf  # noqa: PLC0415 (heavy import)

    if lags <= model_df:
        raise InvalidParameterError(
            f"Ljung-Box with {lags} lags and {model_df} fitted parameters has no degrees "
            "of freedom: ask more lags than the model's p + q"
        )
    a: Vector = series(x, "the Ljung-Box test", min_length=lags + 2)
    r = acf(a, nlags=lags, fft=True, qstat=True, alpha=0.05, result_object=True)
    q = float(r.qstat[lags - 1])
    p = float(stats.chi2.sf(q, lags - model_df))
    return TestResult(
        name="ljung_box",
        null="white noise (no autocorrelation up to the lag)",
        statistic=q,
        pvalue=p,
        alpha=alpha,
        details={"lags": lags, "model_df": model_df, "df": lags - model_df},
    )
