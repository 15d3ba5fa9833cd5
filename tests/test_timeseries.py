"""Time-series models: orders, coefficients and state spaces come back as put in."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from scipy.signal import lfilter
from statsmodels.tsa.ar_model import AutoReg
from statsmodels.tsa.stattools import acf as sm_acf
from statsmodels.tsa.stattools import pacf as sm_pacf

from conftest import SHARED, need
from imunoise import diagnostics, preprocess, timeseries
from imunoise.errors import ConstantSeriesError, InvalidParameterError, TooShortError

ADIS = SHARED / "real" / "adis16405_calgary"


def arma(n: int, ar: list[float], ma: list[float], seed: int) -> np.ndarray:
    w = np.random.default_rng(seed).standard_normal(n + 500)
    return lfilter([1.0, *ma], [1.0, *(-a for a in ar)], w)[500:]


def test_the_study_ar1_comes_back_within_0_01() -> None:
    # Hu 2019: x(n) = 0.174 x(n-1) + w(n), 0.5 h at 100 Hz = 180,000 samples.
    n = 180_000
    x = arma(n, [0.174], [], seed=0)
    order = timeseries.ar_order_pacf(x)
    assert order.order == 1
    assert timeseries.ar_order_ic(x, max_lag=8, criterion="bic").order == 1
    fit = timeseries.fit_ar(x, order.order, criterion=order.criterion)
    (phi,), (se,) = fit.coefficients, fit.stderr
    assert abs(phi - 0.174) < 0.01
    assert abs(phi - 0.174) < 3 * se
    # Asymptotic standard error sqrt((1 - phi^2) / n) and var(w) = 1.
    assert se == pytest.approx(math.sqrt((1 - 0.174**2) / n), rel=0.02)
    assert fit.noise_variance == pytest.approx(1.0, abs=4 * math.sqrt(2 / n))
    assert fit.to_dict()["criterion"] == "pacf_cutoff"
    json.dumps(fit.to_dict(), allow_nan=False)


def test_ar2_order_by_both_rules_and_agreement_with_autoreg() -> None:
    x = arma(20_000, [0.5, -0.3], [], seed=1)
    assert timeseries.ar_order_pacf(x).order == 2
    ic = timeseries.ar_order_ic(x, max_lag=10, criterion="bic")
    assert ic.order == 2
    assert min(ic.details["values"], key=ic.details["values"].__getitem__) == "2"
    fit = timeseries.fit_ar(x, 2)
    for est, se, truth in zip(fit.coefficients, fit.stderr, (0.5, -0.3), strict=True):
        assert abs(est - truth) < 3 * se
    ref = AutoReg(x, lags=2, trend="n").fit()
    np.testing.assert_array_equal(fit.coefficients, ref.params)
    np.testing.assert_array_equal(fit.stderr, ref.bse)
    assert fit.noise_variance == ref.sigma2
    assert fit.stationary


def test_arma11_order_search_and_estimates() -> None:
    x = arma(6_000, [0.6], [0.4], seed=2)
    search = timeseries.select_arma(x, max_p=2, max_q=2)
    best = search.best
    assert (best.p, best.q) == (1, 1)
    assert abs(best.ar[0] - 0.6) < 3 * best.ar_stderr[0]
    assert abs(best.ma[0] - 0.4) < 3 * best.ma_stderr[0]
    assert abs(best.sigma2 - 1.0) < 3 * best.sigma2_stderr
    assert best.converged
    assert len(search.table) == 8
    # Ranking by full ML instead of Hannan-Rissanen picks the same model, and
    # the winner is the same exact-ML fit.
    by_mle = timeseries.select_arma(x, max_p=1, max_q=1, search="mle")
    assert (by_mle.best.p, by_mle.best.q) == (1, 1)
    assert by_mle.best.ar == pytest.approx(best.ar, abs=1e-6)
    assert by_mle.table["1,1"] == pytest.approx(search.table["1,1"], rel=1e-4)
    json.dumps(search.to_dict(), allow_nan=False)
    # The residuals are white once the right model is fitted (df = p + q):
    # p-value above 0.001 (a white series fails that 0.1 % of the time), while
    # the AR(1) fit's residuals fail it outright.
    diag = timeseries.residual_diagnostics(best.residuals, model_df=2)
    assert diag.ljung_box.pvalue > 0.001
    ar1_fit = timeseries.fit_arma(x, 1, 0)
    assert timeseries.residual_diagnostics(ar1_fit.residuals, model_df=1).ljung_box.pvalue < 1e-6


def test_acf_pacf_equal_statsmodels_and_carry_the_band() -> None:
    x = arma(8_000, [0.7], [], seed=3)
    a = timeseries.acf(x, nlags=10)
    np.testing.assert_array_equal(a.values, sm_acf(x, nlags=10, fft=True))
    assert a.band == pytest.approx(1.959964 / math.sqrt(8_000), rel=1e-6)
    # The AR(1) ACF is phi^k: inside Bartlett's 95 % interval at every lag.
    theory = 0.7 ** np.arange(11)
    assert np.all((a.low <= theory + 1e-12) & (theory <= a.high + 1e-12))
    p = timeseries.pacf(x, nlags=10)
    np.testing.assert_array_equal(p.values, sm_pacf(x, nlags=10))
    assert p.outside()[0] == 1


def test_underfitting_leaves_autocorrelated_residuals() -> None:
    x = arma(20_000, [0.5, -0.3], [], seed=4)
    low = timeseries.residual_diagnostics(timeseries.fit_ar(x, 1).residuals, model_df=1)
    right = timeseries.residual_diagnostics(timeseries.fit_ar(x, 2).residuals, model_df=2)
    assert not low.white
    assert right.white
    assert right.normality.warning is None


def test_the_study_state_space_from_the_fit() -> None:
    x = arma(20_000, [0.174], [], seed=5)
    fit = timeseries.fit_ar(x, 1)
    m = fit.state_space(r=0.5)
    assert m.A[0, 0] == fit.coefficients[0]
    assert m.Q[0, 0] == fit.noise_variance
    assert m.H[0, 0] == 1.0
    assert m.R[0, 0] == 0.5
    assert m.P0[0, 0] == pytest.approx(fit.noise_variance / (1 - fit.coefficients[0] ** 2))
    ar2 = timeseries.fit_ar(arma(20_000, [0.5, -0.3], [], seed=6), 2).state_space(r=1.0)
    np.testing.assert_array_equal(ar2.A[1], [1.0, 0.0])


def test_a_plain_ar_fit_of_a_noisy_signal_underestimates_a_and_ml_does_not() -> None:
    # State AR(1) phi = 0.9, q = 1, seen through white noise r = 4.
    n = 20_000
    rng = np.random.default_rng(7)
    state = lfilter([1.0], [1.0, -0.9], rng.standard_normal(n + 500))[500:]
    z = state + 2.0 * rng.standard_normal(n)
    plain = timeseries.fit_ar(z, 1)
    attenuated = timeseries.observed_phi(0.9, 1.0, 4.0)  # 0.511
    assert abs(plain.coefficients[0] - attenuated) < 4 * plain.stderr[0]
    ml = timeseries.fit_ar_noise(z, 1)
    assert ml.converged
    assert abs(ml.coefficients[0] - 0.9) < 3 * ml.stderr[0]
    assert abs(ml.q - 1.0) < 3 * ml.q_stderr
    assert abs(ml.r - 4.0) < 3 * ml.r_stderr
    m = ml.state_space()
    assert (m.A[0, 0], m.Q[0, 0], m.R[0, 0]) == (ml.coefficients[0], ml.q, ml.r)
    json.dumps(ml.to_dict(), allow_nan=False)


def test_the_study_case_plain_fit_finds_half_of_a() -> None:
    # With A = 0.174 and R = Q (the study's tuning) the measured signal's AR(1)
    # coefficient is 0.174 * 1.031 / 2.031 = 0.0883, not 0.174.
    n = 180_000
    rng = np.random.default_rng(8)
    z = arma(n, [0.174], [], seed=9) + rng.standard_normal(n)
    fit = timeseries.fit_ar(z, 1)
    assert abs(fit.coefficients[0] - 0.0883) < 4 * fit.stderr[0]


@pytest.mark.parametrize(
    ("call", "error", "message"),
    [
        (lambda: timeseries.acf(np.arange(60.0), nlags=50), TooShortError, "ask at most 29 lags"),
        (lambda: timeseries.pacf(np.ones(100)), ConstantSeriesError, "constant"),
        (lambda: timeseries.fit_ar(np.arange(20.0), 15), TooShortError, "lower the order"),
        (lambda: timeseries.fit_ar(np.arange(20.0), -1), InvalidParameterError, ">= 0"),
        (lambda: timeseries.fit_arma(np.arange(12.0), 2, 2), TooShortError, "lower the order"),
        (
            lambda: timeseries.ar_order_ic(np.arange(30.0), criterion="fpe"),
            InvalidParameterError,
            "'bic'",
        ),
        (lambda: timeseries.fit_ar_noise(np.arange(50.0), 0), InvalidParameterError, "order >= 1"),
        (
            lambda: timeseries.select_arma(np.arange(50.0), max_p=0, max_q=0),
            InvalidParameterError,
            "at least one",
        ),
        (
            lambda: timeseries.fit_ar(np.arange(50.0), 1).state_space(-1.0),
            InvalidParameterError,
            ">= 0",
        ),
    ],
)
def test_bad_input_is_named(call: object, error: type[Exception], message: str) -> None:
    with pytest.raises(error, match=message):
        call()  # type: ignore[operator]


def _adis(i: int) -> np.ndarray:
    rdata = pytest.importorskip("rdata")
    path = need(ADIS / f"adis_16405_imu{i}.rda")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # rdata: no constructor for R class "imu"
        data = rdata.read_rda(str(path))
    return np.asarray(data[f"adis_16405_imu{i}"], dtype=np.float64)


def test_the_real_adis16405_gyro_is_analysed() -> None:
    # Recording 1, gyro X (deg/s, 100 Hz), first 100,000 samples: every step
    # runs; the white noise level agrees with the datasheet's 0.05 deg/s/sqrt(Hz)
    # rate noise density (sd 0.05 * sqrt(100) = 0.5 deg/s; README of the data:
    # ADEV(1 s) 2.3-2.8 deg/sqrt(h), i.e. sd 0.38-0.47 deg/s).
    x = _adis(1)[:100_000, 0]
    y, out = preprocess.remove_outliers(x, method="mad", k=8.0)
    assert out.n_flagged == 0  # recording 1 is clean
    y, bias = preprocess.remove_bias(y, unit="deg/s")
    y, trend = preprocess.detrend(y, 100.0)
    found = preprocess.find_periodicity(y, 100.0)
    stat = diagnostics.stationarity(y)
    norm = diagnostics.normality(y)
    order = timeseries.ar_order_pacf(y)
    fit = timeseries.fit_ar(y, order.order)
    assert abs(bias.value) < 3.0  # datasheet: initial bias error +-3 deg/s
    assert 0.3 < math.sqrt(fit.noise_variance) < 0.6
    assert stat.verdict in {"stationary", "trend or long memory"}
    assert norm.warning is not None  # 1e5 samples, quantized at 0.05 deg/s
    assert 1 <= order.order <= 10
    assert fit.stationary
    json.dumps(
        [s.to_dict() for s in (out, bias, trend)] + [found.to_dict(), fit.to_dict()],
        allow_nan=False,
    )


def test_the_disturbance_in_adis16405_recording_4_is_flagged() -> None:
    # The data's README: imu4 has a short disturbance, 12-56 samples per
    # channel more than 8 MAD from the median; recordings 1/2/3/5 are clean.
    a = _adis(4)
    counts = [
        preprocess.remove_outliers(a[:, c], method="mad", k=8.0)[1].n_flagged for c in range(6)
    ]
    assert counts[0] == 12
    assert max(counts) == 56
    assert all(c <= 56 for c in counts)


def test_noisy_ar_fit_does_not_depend_on_the_unit() -> None:
    # The same AR(1) + noise series in deg/s and in rad/s (variance ~1e-6):
    # the same phi, and Q, R, the likelihood scaled as the unit says.
    rng = np.random.default_rng(12)
    n = 4000
    x = np.zeros(n)
    for k in range(1, n):
        x[k] = 0.9 * x[k - 1] + rng.standard_normal()
    z = x + 2.0 * rng.standard_normal(n)
    a = timeseries.fit_ar_noise(z)
    c = 1e-3
    b = timeseries.fit_ar_noise(c * z)
    assert b.coefficients[0] == pytest.approx(a.coefficients[0], abs=1e-4)
    assert b.q == pytest.approx(a.q * c * c, rel=1e-3)
    assert b.r == pytest.approx(a.r * c * c, rel=1e-3)
    assert b.llf == pytest.approx(a.llf - n * np.log(c), rel=1e-6)
    assert a.coefficients[0] == pytest.approx(0.9, abs=4 * a.stderr[0] + 0.01)
