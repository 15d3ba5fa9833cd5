"""KalmanFilter: the filter and smoother equal statsmodels' on the same model.

statsmodels' ``KalmanSmoother`` (statsmodels.tsa.statespace) is the oracle:
it is given the same matrices and, since its first state is the predicted
one, ``a1 = A x0``, ``P1 = A P0 A' + Q``. Its steady-state shortcut is off
(``tolerance=0``) so that both run the exact recursion; they then agree to
rounding (1e-9 is the tolerance asked; the observed gap is ~1e-15).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import linalg
from statsmodels.tsa.statespace.kalman_smoother import KalmanSmoother

from imunoise import KalmanFilter, StateSpace

TOL = 1e-9


def _simulate(m: StateSpace, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    k, p = m.n_states, m.n_obs
    lam, v = np.linalg.eigh(m.Q)  # Q may be singular (companion form)
    lq = v * np.sqrt(np.clip(lam, 0.0, None))
    x = m.x0.copy()
    z = np.empty((n, p))
    for t in range(n):
        x = m.A @ x + lq @ rng.standard_normal(k)
        z[t] = m.H @ x + np.linalg.cholesky(m.R) @ rng.standard_normal(p)
    return z


def _statsmodels(m: StateSpace, z: np.ndarray):
    k, p = m.n_states, m.n_obs
    ks = KalmanSmoother(p, k, k_posdef=k, tolerance=0)
    ks.bind(np.asarray(z, dtype=float).reshape(len(z), p))  # (n, p), C order
    ks.design = m.H
    ks.obs_cov = m.R
    ks.transition = m.A
    ks.selection = np.eye(k)
    ks.state_cov = m.Q
    ks.initialize_known(m.A @ m.x0, m.A @ m.P0 @ m.A.T + m.Q)
    return ks.smooth()


MODELS = {
    # The study's AR(1) with equal Q and R (Hu 2019).
    "ar1_study": StateSpace.ar([0.174], q=1.0, r=1.0),
    # An AR(2) in companion form (singular Q), a non-zero start.
    "ar2": StateSpace.ar([0.5, -0.2], q=2.0, r=0.5, x0=[0.3, -0.1]),
    # Three states, two measurements, full covariances.
    "general": StateSpace(
        A=[[0.9, 0.1, 0.0], [-0.2, 0.7, 0.3], [0.0, 0.1, 0.5]],
        H=[[1.0, 0.0, 0.5], [0.0, 1.0, -1.0]],
        Q=[[0.5, 0.1, 0.0], [0.1, 0.4, 0.05], [0.0, 0.05, 0.3]],
        R=[[0.8, 0.2], [0.2, 0.6]],
        x0=[1.0, -1.0, 0.5],
        P0=np.eye(3) * 2.0,
    ),
}


def _check_against(m: StateSpace, z: np.ndarray, res, skip: bool = False) -> None:
    f = KalmanFilter(m, skip_missing=skip).filter(z)
    s = KalmanFilter(m, skip_missing=skip).smooth(z)
    np.testing.assert_allclose(f.x, res.filtered_state.T, rtol=TOL, atol=TOL)
    np.testing.assert_allclose(f.P, np.moveaxis(res.filtered_state_cov, 2, 0), rtol=TOL, atol=TOL)
    np.testing.assert_allclose(f.innovations, res.forecasts_error.T, rtol=TOL, atol=TOL)
    np.testing.assert_allclose(
        f.innovation_var, np.moveaxis(res.forecasts_error_cov, 2, 0), rtol=TOL, atol=TOL
    )
    assert f.loglik == pytest.approx(float(res.llf_obs.sum()), rel=TOL, abs=TOL)
    np.testing.assert_allclose(s.x, res.smoothed_state.T, rtol=TOL, atol=TOL)
    np.testing.assert_allclose(s.P, np.moveaxis(res.smoothed_state_cov, 2, 0), rtol=TOL, atol=TOL)
    assert s.loglik == f.loglik


@pytest.mark.parametrize("name", list(MODELS))
def test_filter_and_smoother_equal_statsmodels(name: str) -> None:
    m = MODELS[name]
    z = _simulate(m, 400, seed=1)
    z_in = z[:, 0] if m.n_obs == 1 else z
    _check_against(m, z_in, _statsmodels(m, z))


@pytest.mark.parametrize("name", ["ar2", "general"])
def test_missing_measurements_equal_statsmodels(name: str) -> None:
    m = MODELS[name]
    z = _simulate(m, 300, seed=2)
    z[[0, 7, 8, 150, 299]] = np.nan
    z_in = z[:, 0] if m.n_obs == 1 else z
    res = _statsmodels(m, z)
    _check_against(m, z_in, res, skip=True)
    r = KalmanFilter(m, skip_missing=True).filter(z_in)
    assert r.missing.tolist() == [t in {0, 7, 8, 150, 299} for t in range(300)]


def test_steady_state_gain_solves_the_riccati_equation() -> None:
    for m in MODELS.values():
        kf = KalmanFilter(m)
        assert kf.gain is not None
        # scipy's DARE gives the predicted covariance P of the filter.
        p = linalg.solve_discrete_are(m.A.T, m.H.T, m.Q, m.R)
        k = p @ m.H.T @ np.linalg.inv(m.H @ p @ m.H.T + m.R)
        np.testing.assert_allclose(kf.gain, k, rtol=1e-9, atol=1e-12)


def test_study_model_is_a_first_order_lowpass_with_dc_gain_055() -> None:
    # EVALUATION.md: A = 0.174 with equal Q and R gives DC gain K / (1 - (1-K) A) ~ 0.55.
    kf = KalmanFilter(MODELS["ar1_study"], steady_state=True)
    assert kf.gain is not None
    k = float(kf.gain[0, 0])
    dc = k / (1.0 - (1.0 - k) * 0.174)
    assert dc == pytest.approx(0.55, abs=0.005)
    # The steady filter is exactly x_t = (1 - K) A x_{t-1} + K z_t.
    z = np.random.default_rng(3).standard_normal(200)
    r = kf.filter(z)
    x, want = 0.0, []
    for v in z:
        x = (1.0 - k) * 0.174 * x + k * v
        want.append(x)
    np.testing.assert_allclose(r.x[:, 0], want, rtol=1e-12, atol=1e-14)
    assert r.method == "kalman_steady_state"


def test_steady_state_mode_joins_the_time_varying_filter() -> None:
    m = MODELS["general"]
    z = _simulate(m, 300, seed=4)
    a = KalmanFilter(m).filter(z)
    b = KalmanFilter(m, steady_state=True).filter(z)
    np.testing.assert_allclose(a.x[200:], b.x[200:], atol=1e-10)
    np.testing.assert_allclose(a.P[-1], b.P[0], rtol=1e-10)


def test_no_steady_state_for_an_unobservable_unstable_model() -> None:
    m = StateSpace(A=[[1.1]], H=[[0.0]], Q=[[1.0]], R=[[1.0]], P0=[[1.0]])
    assert KalmanFilter(m).gain is None


def test_channels_are_filtered_independently() -> None:
    m = MODELS["ar1_study"]
    z = np.random.default_rng(5).standard_normal((500, 3))
    rs = KalmanFilter(m).filter(z)
    assert isinstance(rs, tuple)
    assert len(rs) == 3
    for c in range(3):
        one = KalmanFilter(m).filter(z[:, c])
        np.testing.assert_array_equal(rs[c].x, one.x)
        assert rs[c].loglik == one.loglik
    # Vector measurements, several channels: (n, channels, p).
    g = MODELS["general"]
    zg = np.stack([_simulate(g, 100, seed=s) for s in (6, 7)], axis=1)
    both = KalmanFilter(g).filter(zg)
    np.testing.assert_array_equal(both[1].x, KalmanFilter(g).filter(zg[:, 1]).x)


def test_covariances_stay_symmetric_positive() -> None:
    # A stiff model: tiny R, large Q; Joseph form keeps P symmetric PSD.
    m = StateSpace(A=[[1.0, 1.0], [0.0, 1.0]], H=[[1.0, 0.0]], Q=np.diag([1e-8, 1e4]), R=[[1e-10]])
    z = np.cumsum(np.random.default_rng(8).standard_normal(2000))
    r = KalmanFilter(m).filter(z)
    np.testing.assert_array_equal(r.P, np.swapaxes(r.P, 1, 2))
    assert np.linalg.eigvalsh(r.P).min() >= -1e-12 * np.abs(r.P).max()


def test_result_is_frozen_and_json_ready() -> None:
    r = KalmanFilter(MODELS["ar2"], skip_missing=True).filter([0.1, np.nan, 0.3])
    with pytest.raises(ValueError, match="read-only"):
        r.x[0, 0] = 1.0
    d = r.to_dict()
    assert d["method"] == "kalman"
    assert d["innovations"][1] == [None]
    assert d["missing"] == [False, True, False]
    assert len(r) == 3
