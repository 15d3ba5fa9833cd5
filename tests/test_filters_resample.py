"""Resamplers: offspring counts are right in expectation, and rounding cannot break them.

Each scheme must leave particle ``i`` with ``M w_i / sum(w)`` offspring in
expectation (Douc, Cappé & Moulines 2005). The test draws ``R`` resamplings
of a fixed weight vector and compares each particle's mean count with
``M w_i`` by a z-test on the sample standard error; with a Bonferroni
correction over the ``N`` particles the whole test has a false-alarm rate of
at most ``ALPHA = 1e-3`` per scheme (the z statistic is nearly normal at
``R = 4000`` by the central limit theorem, the counts being bounded).

A popular peer's systematic and stratified resamplers index past the end
when the cumulative sum of normalised weights rounds below 1, and its
residual resampler's offspring do not have the right expectation; both are
checked here.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from imunoise import InvalidParameterError
from imunoise.filters import RESAMPLERS, resample

ALPHA = 1e-3
R = 4000


def _weights(n: int, seed: int) -> np.ndarray:
    """Weights whose expected counts ``n w`` have fractional parts in (0.02, 0.98)."""
    rng = np.random.default_rng(seed)
    while True:
        w = rng.gamma(0.7, size=n)
        w /= w.sum()
        frac = (n * w) % 1.0
        if np.all((frac > 0.02) & (frac < 0.98)):
            return w


@pytest.mark.parametrize("method", RESAMPLERS)
def test_expected_offspring_equal_m_times_the_weights(method: str) -> None:
    n = 40
    w = _weights(n, seed=12)
    counts = np.empty((R, n))
    for r in range(R):
        counts[r] = np.bincount(resample(w, method, seed=r), minlength=n)
    assert np.all(counts.sum(axis=1) == n)
    mean = counts.mean(axis=0)
    se = counts.std(axis=0, ddof=1) / np.sqrt(R)
    assert np.all(se > 0)
    z = (mean - n * w) / se
    z_crit = stats.norm.ppf(1.0 - ALPHA / (2 * n))
    assert np.max(np.abs(z)) < z_crit, (method, np.argmax(np.abs(z)), z.max(), z.min())


@pytest.mark.parametrize("method", RESAMPLERS)
def test_low_variance_schemes_stay_within_one_of_the_expectation(method: str) -> None:
    # Systematic and residual give each particle floor(Mw) or more; systematic
    # never more than ceil(Mw). A property, checked on every draw.
    n = 40
    w = _weights(n, seed=13)
    for r in range(200):
        c = np.bincount(resample(w, method, seed=r), minlength=n)
        if method in ("systematic", "residual"):
            assert np.all(c >= np.floor(n * w))
        if method == "systematic":
            assert np.all(c <= np.ceil(n * w))


@pytest.mark.parametrize("method", RESAMPLERS)
def test_cumulative_sum_rounding_below_one_gives_valid_indices(method: str) -> None:
    # 0.1 ten times adds up to 0.9999999999999999 (< 1).
    w = np.full(10, 0.1)
    assert np.cumsum(w)[-1] < 1.0
    for seed in range(300):
        idx = resample(w, method, seed=seed)
        assert idx.min() >= 0
        assert idx.max() <= 9
    # Trailing zero weights: never drawn, whatever the rounding.
    w2 = np.concatenate([np.full(10, 0.1), [0.0, 0.0, 0.0]])
    for seed in range(300):
        idx = resample(w2, method, seed=seed)
        assert idx.max() <= 9


@pytest.mark.parametrize("method", RESAMPLERS)
def test_zero_weights_are_never_drawn_and_scale_does_not_matter(method: str) -> None:
    rng = np.random.default_rng(3)
    for seed in range(100):
        w = rng.random(30) ** 4
        w[rng.random(30) < 0.4] = 0.0
        w[0] = 1e-300 if seed % 2 else w[0]
        if w.sum() == 0:
            continue
        idx = resample(w, method, seed=seed)
        assert np.all(w[idx] > 0)
        # Unnormalised weights give the same draws as normalised ones when the
        # scale is a power of two (exact in floating point).
        np.testing.assert_array_equal(idx, resample(w * 1024.0, method, seed=seed))


def test_other_sizes_and_degenerate_weights() -> None:
    assert resample([0.0, 1.0, 0.0], "stratified", n=5).tolist() == [1] * 5
    assert resample([2.0, 2.0], "residual", n=4).tolist() == [0, 0, 1, 1]
    assert resample([1.0], "multinomial", n=0).tolist() == []


def test_bad_weights_and_names() -> None:
    with pytest.raises(InvalidParameterError, match="choose one of multinomial, stratified"):
        resample([1.0], "bogus")
    with pytest.raises(InvalidParameterError, match="weight 1 is -1"):
        resample([1.0, -1.0])
    with pytest.raises(InvalidParameterError, match="add up to 0"):
        resample([0.0, 0.0])
    with pytest.raises(InvalidParameterError, match="weight 0 is NaN"):
        resample([np.nan, 1.0])
