"""Diagnostics: the tests agree with statsmodels/scipy and read their results right."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from scipy import stats
from scipy.signal import lfilter
from statsmodels.stats.diagnostic import acorr_ljungbox, normal_ad
from statsmodels.tsa.stattools import adfuller, kpss

from imunoise import diagnostics as dg
from imunoise.errors import ConstantSeriesError, InvalidParameterError, TooShortError


def white(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal(n)


def test_white_noise_is_stationary_and_matches_statsmodels() -> None:
    x = white(5_000, 0)
    s = dg.stationarity(x)
    assert s.verdict == "stationary"
    ref = adfuller(x, maxlag=20, regression="c", autolag="AIC", result_object=True)
    assert s.adf.statistic == ref.statistic
    assert s.adf.pvalue == ref.pvalue
    assert s.adf.details["lags"] == ref.lags
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        kref = kpss(x, regression="c", nlags="auto", result_object=True)
    assert s.kpss.statistic == kref.statistic
    assert s.kpss.pvalue == kref.pvalue
    json.dumps(s.to_dict(), allow_nan=False)


def test_random_walk_has_a_unit_root() -> None:
    s = dg.stationarity(np.cumsum(white(5_000, 1)))
    assert s.verdict == "unit root"
    assert not s.adf.reject
    assert s.kpss.reject
    assert s.kpss.details["pvalue_bound"] == "at most"  # beyond the KPSS table
    assert "difference" in s.meaning


def test_stationary_around_a_moving_level_both_reject() -> None:
    # White noise plus a slow sinusoidal level: ADF rejects the unit root,
    # KPSS rejects a constant level.
    n = 5_000
    x = white(n, 2) + 0.5 * np.sin(2 * np.pi * np.arange(n) / n)
    s = dg.stationarity(x)
    assert (s.adf.reject, s.kpss.reject) == (True, True)
    assert s.verdict == "trend or long memory"


def test_normality_tests_agree_with_scipy_and_statsmodels() -> None:
    x = white(5_000, 3)
    r = dg.normality(x)
    assert r.jarque_bera.statistic == stats.jarque_bera(x).statistic
    assert r.dagostino.pvalue == stats.normaltest(x).pvalue
    assert r.anderson_darling.statistic == normal_ad(x)[0]
    assert r.skewness == pytest.approx(stats.skew(x), abs=0)
    assert r.warning is None
    assert not r.jarque_bera.reject  # seed 3: a normal sample passes
    t5 = np.random.default_rng(4).standard_t(5, 5_000)  # excess kurtosis 6
    heavy = dg.normality(t5)
    assert heavy.jarque_bera.reject
    assert heavy.dagostino.reject
    assert heavy.anderson_darling.reject
    json.dumps(r.to_dict(), allow_nan=False)


def test_large_samples_carry_the_warning() -> None:
    # A quantized normal (0.05 steps on sd 0.35, like the ADIS16405 gyro) at
    # 2e5 samples: the tests reject a sample whose shape is normal for every
    # practical purpose; the warning says so.
    x = np.round(0.35 * white(200_000, 5) / 0.05) * 0.05
    r = dg.normality(x)
    assert r.warning is not None
    assert "200000 samples" in r.warning
    assert abs(r.skewness) < 0.02
    assert abs(r.excess_kurtosis) < 0.05


def test_ljung_box_agrees_and_detects_ar1() -> None:
    x = white(3_000, 6)
    lb = dg.ljung_box(x, lags=15)
    ref = acorr_ljungbox(x, lags=[15], return_df=True)
    # Same statistic (FFT against direct correlation: to rounding).
    assert lb.statistic == pytest.approx(float(ref["lb_stat"].iloc[0]), rel=1e-10)
    assert lb.pvalue == pytest.approx(float(ref["lb_pvalue"].iloc[0]), rel=1e-9)
    ref1 = acorr_ljungbox(x, lags=[15], model_df=1, return_df=True)
    assert dg.ljung_box(x, lags=15, model_df=1).pvalue == pytest.approx(
        float(ref1["lb_pvalue"].iloc[0]), rel=1e-9
    )
    assert not lb.reject
    y = lfilter([1.0], [1.0, -0.2], x)
    assert dg.ljung_box(y, lags=15).reject
    assert dg.ljung_box(y, lags=15, model_df=1).details["df"] == 14


def test_the_null_rejection_rate_of_ljung_box_is_alpha() -> None:
    p = np.array([dg.ljung_box(white(500, 100 + s), lags=10).pvalue for s in range(300)])
    assert abs(float(np.mean(p < 0.05)) - 0.05) < 3 * math.sqrt(0.05 * 0.95 / 300)


@pytest.mark.parametrize(
    ("call", "error", "message"),
    [
        (lambda: dg.stationarity(np.ones(100)), ConstantSeriesError, "constant"),
        (lambda: dg.stationarity(white(10, 0)), TooShortError, "at least 20 samples"),
        (lambda: dg.stationarity(white(30, 0), max_lag=20), TooShortError, "ask fewer lags"),
        (lambda: dg.stationarity(white(30, 0), regression="n"), InvalidParameterError, "'ct'"),
        (lambda: dg.normality(np.full(50, 2.0)), ConstantSeriesError, "every sample is 2"),
        (lambda: dg.ljung_box(white(10, 0), lags=20), TooShortError, "at least 22"),
        (lambda: dg.ljung_box(white(100, 0), lags=3, model_df=3), InvalidParameterError, r"p \+ q"),
    ],
)
def test_bad_input_is_named(call: object, error: type[Exception], message: str) -> None:
    with pytest.raises(error, match=message):
        call()  # type: ignore[operator]
