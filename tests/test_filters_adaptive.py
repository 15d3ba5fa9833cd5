"""AdaptiveKalmanFilter: R recovered from a tenfold wrong start; no adaptation is the KF.

Simulated AR(1) + white noise with known truth (phi 0.9, q 0.1, r 1.0), 40 000
steps. Both estimators average about 1000-2000 innovations, so their
estimate of R has a relative standard error of a few percent: 10 % is the
tolerance (more than 3 standard errors).
"""

from __future__ import annotations

import numpy as np
import pytest

from imunoise import AdaptiveKalmanFilter, InvalidParameterError, KalmanFilter, StateSpace

PHI, Q, R = 0.9, 0.1, 1.0


@pytest.fixture(scope="module")
def z() -> np.ndarray:
    rng = np.random.default_rng(0)
    x = np.zeros(40_000)
    for t in range(1, x.size):
        x[t] = PHI * x[t - 1] + np.sqrt(Q) * rng.standard_normal()
    return x + np.sqrt(R) * rng.standard_normal(x.size)


@pytest.mark.parametrize("r0", [10.0, 0.1])
@pytest.mark.parametrize(
    ("method", "kwargs"), [("sage_husa", {"forgetting": 0.999}), ("innovation", {"window": 2000})]
)
def test_r_recovered_from_a_tenfold_wrong_start(
    z: np.ndarray, method: str, kwargs: dict, r0: float
) -> None:
    wrong = StateSpace.ar([PHI], q=Q, r=r0)
    res = AdaptiveKalmanFilter(wrong, method, **kwargs).filter(z)
    assert res.R_trace is not None
    assert res.R_trace.shape == (z.size, 1, 1)
    if method == "innovation":  # the start holds until the window is full
        assert res.R_trace[1998, 0, 0] == r0
    tail = res.R_trace[-10_000:, 0, 0]
    assert tail.mean() == pytest.approx(R, rel=0.1)
    # Once R is right, the filter is the Kalman filter of the true model.
    true_kf = KalmanFilter(StateSpace.ar([PHI], q=Q, r=R)).filter(z)
    assert np.sqrt(np.mean((res.x[-10_000:] - true_kf.x[-10_000:]) ** 2)) < 0.02
    # ... and its log-likelihood beats the wrong fixed filter's.
    assert res.loglik > KalmanFilter(wrong).filter(z).loglik


def test_sage_husa_q_moves_from_a_tenfold_wrong_start(z: np.ndarray) -> None:
    res = AdaptiveKalmanFilter(
        StateSpace.ar([PHI], q=10 * Q, r=R), forgetting=0.999, estimate="Q"
    ).filter(z)
    assert res.Q_trace is not None
    assert res.Q_trace[-10_000:, 0, 0].mean() == pytest.approx(Q, rel=0.25)
    assert np.all(res.Q_trace >= 0)


def test_without_adaptation_it_is_the_kalman_filter(z: np.ndarray) -> None:
    m = StateSpace.ar([PHI], q=Q, r=R)
    kf = KalmanFilter(m).filter(z[:2000])
    # A window longer than the record never fills: R, Q stay as given.
    res = AdaptiveKalmanFilter(m, "innovation", window=5000).filter(z[:2000])
    np.testing.assert_allclose(res.x, kf.x, rtol=1e-12, atol=1e-14)
    assert res.loglik == pytest.approx(kf.loglik, rel=1e-12)
    assert res.R_trace is not None
    assert np.all(res.R_trace == R)


def test_missing_and_channels(z: np.ndarray) -> None:
    m = StateSpace.ar([PHI], q=Q, r=5.0)
    zz = np.column_stack([z[:3000], z[3000:6000]])
    zz[100, 1] = np.nan
    a = AdaptiveKalmanFilter(m, skip_missing=True).filter(zz)
    assert isinstance(a, tuple)
    assert a[1].missing[100]
    assert not a[0].missing.any()
    np.testing.assert_array_equal(a[0].x, AdaptiveKalmanFilter(m).filter(z[:3000]).x)
    # The trace holds still over a missing step.
    assert a[1].R_trace[100, 0, 0] == a[1].R_trace[99, 0, 0]


def test_bad_options() -> None:
    m = StateSpace.ar([PHI], q=Q, r=R)
    with pytest.raises(InvalidParameterError, match="choose one of sage_husa, innovation"):
        AdaptiveKalmanFilter(m, "mehra")
    with pytest.raises(InvalidParameterError, match=r"outside \(0, 1\)"):
        AdaptiveKalmanFilter(m, forgetting=1.0)
    with pytest.raises(InvalidParameterError, match="window 0"):
        AdaptiveKalmanFilter(m, "innovation", window=0)
    with pytest.raises(InvalidParameterError, match="choose one of R, Q, RQ"):
        AdaptiveKalmanFilter(m, estimate="S")
