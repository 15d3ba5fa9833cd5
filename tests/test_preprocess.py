"""Preprocessing: each step finds what was put into a simulated signal."""

from __future__ import annotations

import json
import math
from fractions import Fraction

import numpy as np
import pytest
from scipy import optimize, stats
from scipy.signal import lfilter

from imunoise import preprocess as pp
from imunoise.errors import (
    ConstantSeriesError,
    InvalidParameterError,
    NonFiniteError,
    ShapeError,
    TooShortError,
)
from imunoise.simulate import simulate

RATE = 100.0


def ar1(n: int, phi: float, seed: int, sigma: float = 1.0) -> np.ndarray:
    return lfilter([1.0], [1.0, -phi], sigma * np.random.default_rng(seed).standard_normal(n))


def json_ready(step: object) -> None:
    json.dumps(step.to_dict(), allow_nan=False)  # type: ignore[attr-defined]


# --------------------------------------------------------------------------- outliers


def test_mad_rule_finds_the_spikes_put_in_and_interpolates_them() -> None:
    x = np.random.default_rng(0).standard_normal(20_000)
    spikes = [17, 4_000, 4_002, 19_990]
    x[spikes] = [12.0, -15.0, 20.0, 9.0]
    # k = 6: a unit normal exceeds 6 with probability 2e-9, so only the spikes.
    y, step = pp.remove_outliers(x, method="mad", k=6.0)
    assert list(step.indices) == spikes
    assert y.size == x.size
    assert y[17] == pytest.approx((x[16] + x[18]) / 2, abs=1e-12)
    assert y[4_001] == x[4_001]
    assert y[4_000] == pytest.approx(x[3_999] + (x[4_001] - x[3_999]) / 2, abs=1e-12)
    assert step.to_dict()["n_flagged"] == 4
    json_ready(step)
    z, dropped = pp.remove_outliers(x, method="mad", k=6.0, replace="drop")
    assert z.size == x.size - 4
    assert dropped.n_out == z.size
    np.testing.assert_array_equal(z, np.delete(x, spikes))


def test_iterated_three_sigma_settles_where_theory_says() -> None:
    # On pure N(0, 1) noise the iterated rule stops at the threshold c with
    # c = 3 sigma_t(c), sigma_t the sd of a normal truncated at +-c.
    def trunc_sd(c: float) -> float:
        return math.sqrt(1.0 - 2.0 * c * stats.norm.pdf(c) / (2.0 * stats.norm.cdf(c) - 1.0))

    c = optimize.brentq(lambda c: c - 3.0 * trunc_sd(c), 2.0, 3.0)
    expect = 2.0 * stats.norm.sf(c)
    n = 400_000
    x = np.random.default_rng(1).standard_normal(n)
    _, step = pp.remove_outliers(x, method="sigma", k=3.0)
    se = math.sqrt(expect * (1 - expect) / n)
    assert step.n_flagged / n == pytest.approx(expect, abs=4 * se)
    assert step.iterations > 2
    assert 0.0027 < expect < 0.0034  # more than the textbook 0.27 %


def test_three_sigma_iterates_through_a_burst_that_masks_itself() -> None:
    # 3 % of samples at 40 sigma inflate the first standard deviation to ~7:
    # one pass would miss nothing, but keeping on finds every one.
    rng = np.random.default_rng(2)
    x = rng.standard_normal(10_000)
    burst = np.arange(5_000, 5_300)
    x[burst] = 40.0
    _, step = pp.remove_outliers(x, method="sigma", k=3.0)
    assert set(burst) <= set(step.indices)
    assert step.iterations >= 2


def test_bias_is_the_mean_or_the_median() -> None:
    x = np.array([1.0, 2.0, 3.0, 10.0])
    y, step = pp.remove_bias(x, unit="deg/s")
    assert step.value == 4.0
    assert step.to_dict() == {"step": "bias", "method": "mean", "value": 4.0, "unit": "deg/s"}
    np.testing.assert_array_equal(y, x - 4.0)
    _, med = pp.remove_bias(x, method="median")
    assert med.value == 2.5


# --------------------------------------------------------------------------- trend


def test_polynomial_trend_order_and_coefficients_within_their_errors() -> None:
    n = 60_000  # 600 s at 100 Hz
    t = np.arange(n) / RATE
    truth = (0.5, 2e-3, -4e-6)
    x = truth[0] + truth[1] * t + truth[2] * t**2 + ar1(n, 0.174, 3, sigma=0.2)
    y, step = pp.detrend(x, RATE)
    assert step.model == "polynomial"
    assert step.order == 2
    for j, c in enumerate(truth):
        est, se = step.parameters[f"c{j}"], step.stderr[f"c{j}"]
        assert abs(est - c) < 3.5 * se, (j, est, c, se)
    assert min(step.bic, key=step.bic.__getitem__) == "poly2"
    np.testing.assert_allclose(y + step.trend, x, atol=1e-9)
    json_ready(step)


def test_pure_noise_gets_order_zero() -> None:
    _, step = pp.detrend(ar1(20_000, 0.174, 4), RATE)
    assert step.order == 0


def test_exponential_warm_up_drift_is_recovered() -> None:
    n = 30_000
    t = np.arange(n) / RATE
    x = 0.2 + 1.0 * np.exp(-t / 30.0) + 0.1 * np.random.default_rng(5).standard_normal(n)
    _, step = pp.detrend(x, RATE, model="auto")
    assert step.model == "exponential"
    for name, truth in (("a", 0.2), ("b", 1.0), ("tau_s", 30.0)):
        assert abs(step.parameters[name] - truth) < 4 * step.stderr[name], name
    assert step.bic["exponential"] < min(v for k, v in step.bic.items() if k != "exponential")


# --------------------------------------------------------------------------- periodicity


def _fisher_exact(g: Fraction, m: int) -> float:
    """Fisher (1929) in exact rational arithmetic (an independent oracle)."""
    total = Fraction(0)
    j = 1
    while j * g < 1:
        total += (-1) ** (j - 1) * math.comb(m, j) * (1 - j * g) ** (m - 1)
        j += 1
    return float(total)


@pytest.mark.parametrize(("g", "m"), [("1/2", 10), ("3/10", 10), ("1/5", 25), ("1/20", 200)])
def test_fisher_pvalue_equals_the_exact_series(g: str, m: int) -> None:
    assert pp.fisher_g_pvalue(float(Fraction(g)), m) == pytest.approx(
        _fisher_exact(Fraction(g), m), rel=1e-9, abs=1e-12
    )


def test_fisher_pvalue_is_uniform_under_white_noise() -> None:
    # Under the null P(p < 0.05) = 0.05: 400 white series, binomial bound.
    rng = np.random.default_rng(6)
    p = np.array(
        [
            pp.find_periodicity(rng.standard_normal(1_000), RATE, background="flat").lines[0].pvalue
            for _ in range(400)
        ]
    )
    rate = float(np.mean(p < 0.05))
    assert abs(rate - 0.05) < 3 * math.sqrt(0.05 * 0.95 / 400)


def test_a_line_in_ar1_noise_is_found_with_its_period_and_amplitude() -> None:
    n = 180_000
    t = np.arange(n) / RATE
    f, amp = 1.2345, 0.2
    x = ar1(n, 0.174, 7) + amp * np.cos(2 * np.pi * f * t + 0.3)
    res = pp.find_periodicity(x, RATE)
    top = res.lines[0]
    assert top.significant
    assert top.pvalue < 1e-10
    assert abs(top.frequency_hz - f) < 4 * top.frequency_stderr_hz
    assert abs(top.amplitude - amp) < 4 * top.amplitude_stderr
    assert top.period_s == pytest.approx(1 / f, rel=1e-4)
    assert len(res.significant) == 1  # the noise holds no second line
    d = res.to_dict()
    assert d["significant"] is True
    assert d["period_s"] == pytest.approx(1 / f, rel=1e-4)
    json.dumps(d, allow_nan=False)


def test_coloured_noise_is_not_a_line_with_the_smooth_background() -> None:
    # Fisher's flat null mistakes the high end of AR(1) phi = 0.5 for a line
    # almost always; the smooth background keeps the false-alarm rate at alpha.
    runs = 150
    flat = smooth = 0
    for seed in range(runs):
        x = ar1(2_000, 0.5, 100 + seed)
        flat += pp.find_periodicity(x, RATE, background="flat", max_lines=1).lines[0].significant
        smooth += pp.find_periodicity(x, RATE, max_lines=1).lines[0].significant
    assert flat / runs > 0.9
    assert smooth / runs < 0.05 + 3 * math.sqrt(0.05 * 0.95 / runs)


def test_flicker_noise_low_end_is_not_a_line() -> None:
    hits = sum(
        pp.find_periodicity(
            simulate(200.0, 10.0, arw=0.01, bias_instability=0.02, seed=s), 10.0, max_lines=1
        )
        .lines[0]
        .significant
        for s in range(100)
    )
    assert hits / 100 < 0.05 + 3 * math.sqrt(0.05 * 0.95 / 100)


def test_differencing_at_the_period_removes_the_line_and_doubles_white_noise() -> None:
    n = 40_000
    t = np.arange(n) / RATE
    noise = 0.1 * np.random.default_rng(8).standard_normal(n)
    x = noise + 0.5 * np.sin(2 * np.pi * 2.0 * t)  # period 50 samples
    y, step = pp.remove_periodicity(x, RATE, method="difference")
    assert step.removed
    assert step.lags_samples == (50,)
    assert y.size == n - 50
    np.testing.assert_allclose(y, x[50:] - x[:-50], atol=0)
    # (1 - B^50) of white noise has twice its variance; the line is gone: the
    # least-squares amplitude at 2 Hz is within noise (sd sqrt(2 var / n)).
    assert np.var(y) == pytest.approx(2 * 0.01, rel=0.03)
    ty = np.arange(y.size) / RATE
    basis = np.column_stack([np.cos(4 * np.pi * ty), np.sin(4 * np.pi * ty)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    assert math.hypot(*coef) < 4 * math.sqrt(2 * np.var(y) / y.size)
    # What a retest may flag is the filter's own comb, |1 - exp(-50 i w)|^2,
    # which peaks at odd multiples of 1 Hz (documented in remove_periodicity).
    for line in pp.find_periodicity(y, RATE).significant:
        assert abs(line.frequency_hz - round(line.frequency_hz)) < 0.25  # half-power width
        assert round(line.frequency_hz) % 2 == 1
    assert step.to_dict()["step"] == "periodicity"
    json_ready(step)


@pytest.mark.parametrize("method", ["regression", "notch"])
def test_regression_and_notch_remove_the_line(method: str) -> None:
    n = 40_000
    t = np.arange(n) / RATE
    noise = 0.1 * np.random.default_rng(9).standard_normal(n)
    x = noise + 0.5 * np.sin(2 * np.pi * 3.3 * t)
    y, step = pp.remove_periodicity(x, RATE, method=method)
    assert step.removed
    assert y.size == n
    assert not pp.find_periodicity(y, RATE).lines[0].significant
    # What is left is the noise: within 2 % of its variance.
    assert np.var(y) == pytest.approx(np.var(noise), rel=0.02)


def test_nothing_significant_is_left_alone() -> None:
    x = ar1(5_000, 0.174, 10)
    y, step = pp.remove_periodicity(x, RATE)
    assert not step.removed
    np.testing.assert_array_equal(y, x)


def test_difference_of_a_random_walk_is_its_steps() -> None:
    steps = np.random.default_rng(11).standard_normal(1_000)
    y, rec = pp.difference(np.cumsum(steps))
    np.testing.assert_allclose(y, steps[1:], atol=1e-9)
    assert rec.to_dict() == {"step": "difference", "order": 1, "lag": 1, "n_in": 1000, "n_out": 999}


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("call", "error", "message"),
    [
        (lambda: pp.remove_outliers([1.0, np.nan, 2.0]), NonFiniteError, "sample 1 is NaN"),
        (lambda: pp.remove_outliers(np.zeros((5, 2))), ShapeError, "1-D"),
        (lambda: pp.remove_outliers(np.ones(9), method="iqr"), InvalidParameterError, "'mad'"),
        (lambda: pp.detrend(np.ones(100), RATE, model="spline"), InvalidParameterError, "auto"),
        (lambda: pp.detrend(np.ones(6), RATE), TooShortError, "at least 8 samples"),
        (lambda: pp.find_periodicity(np.ones(100), RATE), ConstantSeriesError, "constant"),
        (lambda: pp.find_periodicity(np.arange(10.0), RATE), TooShortError, "at least"),
        (lambda: pp.find_periodicity(np.arange(100.0), -1.0), InvalidParameterError, "rate"),
        (
            lambda: pp.remove_periodicity(np.arange(100.0), RATE, method="wavelet"),
            InvalidParameterError,
            "'notch'",
        ),
        (lambda: pp.difference(np.ones(3), order=2, lag=2), TooShortError, "at least 5"),
    ],
)
def test_bad_input_is_named(call: object, error: type[Exception], message: str) -> None:
    with pytest.raises(error, match=message):
        call()  # type: ignore[operator]
