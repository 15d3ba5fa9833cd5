"""ParticleFilter: converges to the Kalman filter, estimates the likelihood, is seeded.

On a linear Gaussian model the Kalman filter is the exact posterior mean, so
a particle filter's error against it is pure Monte Carlo error, which falls
like ``N^-1/2`` (Del Moral 2004, ch. 7). The log-likelihood estimate
``ln p_hat`` is unbiased in the exponential; by the central limit theorem
for it (Bérard, Del Moral & Doucet 2014), ``ln p_hat`` is near-normal with
mean ``ln p - s^2/2`` and variance ``s^2``, which is what is checked.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from scipy import stats

from imunoise import KalmanFilter, ParticleFilter, StateSpace

MODEL = StateSpace.ar([0.9], q=0.25, r=1.0)


def _ar1(n: int, seed: int, phi: float = 0.9, q: float = 0.25, r: float = 1.0) -> tuple:
    rng = np.random.default_rng(seed)
    x = np.empty(n)
    prev = 0.0
    for t in range(n):
        prev = phi * prev + np.sqrt(q) * rng.standard_normal()
        x[t] = prev
    return x, x + np.sqrt(r) * rng.standard_normal(n)


@pytest.mark.parametrize("proposal", ["bootstrap", "optimal"])
def test_error_against_the_kalman_filter_falls_like_one_over_root_n(proposal: str) -> None:
    _, z = _ar1(200, seed=0)
    kf = KalmanFilter(MODEL).filter(z)
    ns = [250, 1000, 4000, 16000]
    rms = []
    for n in ns:
        runs = ParticleFilter(MODEL, n, ess_threshold=1.0, proposal=proposal, seed=1).filter(
            z, runs=12
        )
        rms.append(np.sqrt(np.mean([(r.x[:, 0] - kf.x[:, 0]) ** 2 for r in runs])))
    slope = np.polyfit(np.log(ns), np.log(rms), 1)[0]
    # The fitted exponent of 4 sizes x 12 runs x 200 steps: -0.5 within 0.1.
    assert slope == pytest.approx(-0.5, abs=0.1), (slope, rms)
    # Posterior sd is 0.6 here: 16000 particles are within 2 % of it.
    assert rms[-1] < 0.012


def test_log_likelihood_estimate_is_consistent_with_the_exact_one() -> None:
    _, z = _ar1(200, seed=2)
    exact = KalmanFilter(MODEL).filter(z).loglik
    runs = ParticleFilter(MODEL, 4000, ess_threshold=0.5, seed=3).filter(z, runs=24)
    ll = np.array([r.loglik for r in runs])
    s2 = ll.var(ddof=1)
    # mean(ln p_hat) = ln p - s^2 / 2, to 4 standard errors.
    assert abs(ll.mean() + s2 / 2 - exact) < 4 * np.sqrt(s2 / ll.size) + 1e-3
    assert s2 < 0.5  # a few particles' worth of spread, not a broken estimate


def test_variance_and_ess_are_sane() -> None:
    _, z = _ar1(300, seed=4)
    kf = KalmanFilter(MODEL).filter(z)
    pf = ParticleFilter(MODEL, 20_000, ess_threshold=1.0, seed=5).filter(z)
    # Weighted particle variance estimates the exact posterior variance.
    np.testing.assert_allclose(pf.P[:, 0, 0], kf.P[:, 0, 0], rtol=0.08)
    assert pf.ess.shape == (300,)
    assert np.all((pf.ess >= 1.0) & (pf.ess <= 20_000.0 * (1 + 1e-12)))
    np.testing.assert_allclose(pf.innovations[:, 0], kf.innovations[:, 0], atol=0.05)
    np.testing.assert_allclose(pf.innovation_var[:, 0, 0], kf.innovation_var[:, 0, 0], rtol=0.05)


def test_ess_threshold_decides_when_to_resample() -> None:
    _, z = _ar1(200, seed=6)
    every = ParticleFilter(MODEL, 500, ess_threshold=1.0, seed=1).filter(z)
    never = ParticleFilter(MODEL, 500, ess_threshold=0.0, seed=1).filter(z)
    half = ParticleFilter(MODEL, 500, ess_threshold=0.5, seed=1).filter(z)
    assert every.resampled.all()
    assert not never.resampled.any()
    assert 0 < half.resampled.sum() < 200
    # Resampling happened exactly where the ESS fell below half the particles.
    np.testing.assert_array_equal(half.resampled, half.ess < 250.0)


def test_general_path_and_vector_measurements_track_the_kalman_filter() -> None:
    m = StateSpace(
        A=[[0.9, 0.1], [-0.1, 0.8]],
        H=[[1.0, 0.0], [0.5, 1.0]],
        Q=[[0.3, 0.05], [0.05, 0.2]],
        R=[[0.5, 0.1], [0.1, 0.4]],
    )
    rng = np.random.default_rng(7)
    x = np.zeros(2)
    z = np.empty((150, 2))
    for t in range(150):
        x = m.A @ x + np.linalg.cholesky(m.Q) @ rng.standard_normal(2)
        z[t] = m.H @ x + np.linalg.cholesky(m.R) @ rng.standard_normal(2)
    kf = KalmanFilter(m).filter(z)
    for proposal in ("bootstrap", "optimal"):
        pf = ParticleFilter(m, 10_000, proposal=proposal, seed=8).filter(z)
        err = np.sqrt(np.mean((pf.x - kf.x) ** 2))
        assert err < 0.02, (proposal, err)  # posterior sd ~ 0.4
        assert abs(pf.loglik - kf.loglik) < 1.0


@pytest.mark.parametrize("df", [1.0, 3.0, 30.0, 1e7])
def test_likelihoods_are_the_scipy_densities(df: float) -> None:
    # One particle: it moves by the same draws whatever the likelihood, and
    # the log-likelihood estimate is the sum of ln g(z_t | x_t) exactly.
    _, z = _ar1(50, seed=9)
    g = ParticleFilter(MODEL, 1, seed=10).filter(z)
    t = ParticleFilter(MODEL, 1, likelihood="student_t", df=df, seed=10).filter(z)
    np.testing.assert_allclose(g.x, t.x, rtol=1e-14, atol=1e-15)  # mean = (w x) / w
    x = g.x[:, 0]
    assert g.loglik == pytest.approx(stats.norm.logpdf(z, loc=x).sum(), rel=1e-12)
    assert t.loglik == pytest.approx(stats.t.logpdf(z, df, loc=x).sum(), rel=1e-12)
    # The innovation variance carries the t's variance df / (df - 2) (R = 1).
    want = df / (df - 2.0) if df > 2 else np.inf
    assert t.innovation_var[5, 0, 0] - g.innovation_var[5, 0, 0] == pytest.approx(want - 1.0)


def test_student_t_resists_spikes() -> None:
    truth, z = _ar1(400, seed=9)
    # Twenty spikes of 30 sigma: the heavy tails ignore them.
    spiky = z.copy()
    spiky[np.arange(10, 400, 20)] += 30.0
    g_s = ParticleFilter(MODEL, 4000, seed=11).filter(spiky)
    t_s = ParticleFilter(MODEL, 4000, likelihood="student_t", df=3.0, seed=11).filter(spiky)
    rmse_g = np.sqrt(np.mean((g_s.x[:, 0] - truth) ** 2))
    rmse_t = np.sqrt(np.mean((t_s.x[:, 0] - truth) ** 2))
    assert rmse_t < 0.6 * rmse_g, (rmse_t, rmse_g)


def test_missing_measurements_are_predicted_through() -> None:
    _, z = _ar1(100, seed=12)
    z[[20, 21, 60]] = np.nan
    pf = ParticleFilter(MODEL, 20_000, seed=13, skip_missing=True).filter(z)
    kf = KalmanFilter(MODEL, skip_missing=True).filter(z)
    assert pf.missing.tolist() == kf.missing.tolist()
    assert np.isnan(pf.innovations[[20, 21, 60]]).all()
    np.testing.assert_allclose(pf.x[:, 0], kf.x[:, 0], atol=0.05)
    assert abs(pf.loglik - kf.loglik) < 0.5


def test_same_seed_same_numbers_and_streams_per_channel_and_run() -> None:
    _, z = _ar1(100, seed=14)
    zz = np.column_stack([z, z])
    pf = ParticleFilter(MODEL, 300, seed=42)
    a = pf.filter(zz)
    b = pf.filter(zz)
    assert isinstance(a, tuple)
    assert isinstance(b, tuple)
    np.testing.assert_array_equal(a[0].x, b[0].x)
    # The two channels hold the same data but draw from different streams.
    assert not np.array_equal(a[0].x, a[1].x)
    # Channel 0's numbers do not depend on how many channels or runs there are.
    one = pf.filter(z)
    np.testing.assert_array_equal(one.x, a[0].x)
    runs = pf.filter(z, runs=3)
    np.testing.assert_array_equal(runs[0].x, one.x)
    assert not np.array_equal(runs[1].x, runs[0].x)
    assert one.seed == 42
    # No seed: a fresh one each call, recorded so the run can be repeated.
    fresh = ParticleFilter(MODEL, 300).filter(z)
    assert fresh.seed is not None
    again = ParticleFilter(MODEL, 300, seed=fresh.seed).filter(z)
    np.testing.assert_array_equal(fresh.x, again.x)


def test_thread_count_does_not_change_the_numbers() -> None:
    # This process uses rayon's default pool (one thread a core); a child
    # with RAYON_NUM_THREADS=1 runs the same 12 jobs one after another.
    code = (
        "import numpy as np, imunoise\n"
        "m = imunoise.StateSpace.ar([0.9], 0.25, 1.0)\n"
        "z = np.sin(np.arange(200) / 7.0)[:, None] * np.arange(1, 5)\n"
        "rs = imunoise.ParticleFilter(m, 200, seed=5).filter(z, runs=3)\n"
        "print(repr(float(sum(r.x.sum() for run in rs for r in run))))\n"
    )
    env = {**os.environ, "RAYON_NUM_THREADS": "1"}
    child = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout
    z = np.sin(np.arange(200) / 7.0)[:, None] * np.arange(1, 5)
    rs = ParticleFilter(MODEL, 200, seed=5).filter(z, runs=3)
    here = repr(float(sum(r.x.sum() for run in rs for r in run)))
    assert child.strip() == here
