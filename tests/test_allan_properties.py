"""Properties of the Allan deviation that must hold for any data.

* Scaling the input by c scales every deviation by |c| (exact up to rounding).
* A constant offset changes nothing (the phase is integrated with the mean
  removed and compensated sums).
* White rate noise has an ADEV slope of -1/2 on log-log axes, a random walk
  of the rate +1/2 (IEEE Std 952 annex C): checked on seeded simulations
  with tolerances from the intervals (VECTORS.md section 8).
* The expected AVAR of white noise plus a bias random walk is exact for
  every m (VECTORS.md section 6): the Monte Carlo mean must match it.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import imunoise

# Magnitudes below 1e-100 are set to 0: their squares (the variance) would
# be subnormal numbers, which carry fewer digits than the tolerances below.
finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False).map(
    lambda v: 0.0 if abs(v) < 1e-100 else v
)
series = hnp.arrays(np.float64, st.integers(16, 400), elements=finite)


@settings(max_examples=60, deadline=None)
@given(y=series, c=st.floats(1e-3, 1e3), kind=st.sampled_from(imunoise.KINDS))
def test_scaling_scales_the_deviation(y: np.ndarray, c: float, kind: str) -> None:
    a = imunoise.allan(y, 10.0, kind=kind, taus="octave", ci=None)
    b = imunoise.allan(-c * y, 10.0, kind=kind, taus="octave", ci=None)
    scale = max(float(np.max(np.abs(y))), 1e-300)
    np.testing.assert_allclose(b.adev, c * a.adev, rtol=1e-9, atol=1e-9 * c * scale)


@settings(max_examples=40, deadline=None)
@given(y=series, offset=st.floats(-1e4, 1e4), kind=st.sampled_from(imunoise.KINDS))
def test_offset_changes_nothing(y: np.ndarray, offset: float, kind: str) -> None:
    a = imunoise.allan(y, 1.0, kind=kind, taus="octave", ci=None)
    b = imunoise.allan(y + offset, 1.0, kind=kind, taus="octave", ci=None)
    scale = float(np.max(np.abs(y))) + abs(offset)
    np.testing.assert_allclose(b.adev, a.adev, rtol=1e-7, atol=1e-9 * scale)


@settings(max_examples=10, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1), sigma=st.floats(1e-4, 1e2))
def test_white_rate_noise_slope_is_minus_half(seed: int, sigma: float) -> None:
    y = sigma * np.random.default_rng(seed).standard_normal(200_000)
    r = imunoise.allan(y, 100.0, taus=[0.01, 0.1, 1.0, 10.0])
    slope = np.polyfit(np.log(r.tau), np.log(r.adev), 1)[0]
    # At m = 1000 the 1-sigma relative half-width is 1.9 % (VECTORS 8) on 1e6
    # samples; here 2e5, so ~4 %: 4 sigma over a 3-decade lever is 0.03.
    assert abs(slope + 0.5) < 0.03, slope
    # And the level: ADEV(tau) = sigma / sqrt(rate tau).
    np.testing.assert_allclose(r.adev[:2], sigma / np.sqrt(100.0 * r.tau[:2]), rtol=0.02)


@settings(max_examples=10, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1), k=st.floats(1e-5, 1e1))
def test_rate_random_walk_slope_is_plus_half(seed: int, k: float) -> None:
    rate = 100.0
    y = np.cumsum(k / np.sqrt(rate) * np.random.default_rng(seed).standard_normal(200_000))
    r = imunoise.allan(y, rate, taus=[1.0, 10.0, 100.0])
    slope = np.polyfit(np.log(r.tau), np.log(r.adev), 1)[0]
    # RRW intervals at m = 1e4 on 2e5 samples are about -18 % / +39 % (one
    # sigma, VECTORS.md section 8): over two decades the slope's standard
    # deviation is about 0.06, so 0.25 is 4 sigma. (Examples are drawn
    # deterministically, so CI runs the same ones every time.)
    assert abs(slope - 0.5) < 0.25, slope


def test_monte_carlo_mean_matches_exact_expectation() -> None:
    # VECTORS.md section 6: E[AVAR(m)] = sd^2/m + sbd^2 (2m^2 + 1)/(6m).
    fs, n_arw, k_rrw = 100.0, 0.002, 2e-4
    sd, sbd = n_arw * np.sqrt(fs), k_rrw / np.sqrt(fs)
    ms = np.array([1, 10, 100, 1000])
    rng = np.random.default_rng(2024)
    runs = np.array(
        [
            imunoise.allan(
                sd * rng.standard_normal(50_000) + np.cumsum(sbd * rng.standard_normal(50_000)),
                fs,
                taus=ms / fs,
                ci=None,
            ).avar
            for _ in range(200)
        ]
    )
    want = sd**2 / ms + sbd**2 * (2 * ms**2 + 1) / (6 * ms)
    mean = runs.mean(axis=0)
    sem = runs.std(axis=0, ddof=1) / np.sqrt(len(runs))
    # Each mean within 4 standard errors of the exact value.
    assert np.all(np.abs(mean - want) < 4 * sem), (mean / want, sem / want)


def test_interval_coverage_on_white_noise() -> None:
    # The 68.3 % interval must cover the true ADEV about 68 % of the time.
    sigma, rate = 1.0, 1.0
    ms = np.array([1, 8, 64, 512])
    rng = np.random.default_rng(11)
    hits = np.zeros(ms.size)
    runs = 300
    for _ in range(runs):
        r = imunoise.allan(sigma * rng.standard_normal(8192), rate, taus=ms, noise=0)
        true = sigma / np.sqrt(ms)
        hits += (r.ci_low <= true) & (true <= r.ci_high)
    cover = hits / runs
    # Binomial sd of a 0.683 proportion over 300 runs: 0.027; allow 4 sd.
    assert np.all(np.abs(cover - 0.683) < 0.11), cover
