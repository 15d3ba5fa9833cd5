"""Bad input to the filters: a clear imunoise error naming the problem, never a panic."""

from __future__ import annotations

import numpy as np
import pytest

from imunoise import (
    AdaptiveKalmanFilter,
    InvalidParameterError,
    KalmanFilter,
    NonFiniteError,
    ParticleFilter,
    ShapeError,
    StateSpace,
    TooShortError,
)
from imunoise.filters import RESAMPLERS

AR1 = StateSpace.ar([0.5], q=1.0, r=1.0)
TWO_OBS = StateSpace(A=np.eye(2) * 0.5, H=np.eye(2), Q=np.eye(2), R=np.eye(2))


def _filters(m: StateSpace, **kw: bool) -> list:
    return [
        KalmanFilter(m, **kw),
        AdaptiveKalmanFilter(m, **kw),
        ParticleFilter(m, 50, seed=0, **kw),
    ]


@pytest.mark.parametrize("make", [0, 1, 2])
def test_wrong_shapes(make: int) -> None:
    f = _filters(AR1)[make]
    with pytest.raises(ShapeError, match=r"z has shape \(4, 2, 2\); a model with one"):
        f.filter(np.zeros((4, 2, 2)))
    with pytest.raises(TooShortError, match="no steps"):
        f.filter(np.zeros(0))
    with pytest.raises(ShapeError, match="no channels"):
        f.filter(np.zeros((5, 0)))
    g = _filters(TWO_OBS)[make]
    with pytest.raises(ShapeError, match=r"\(5, 3\); a model with 2 measurements .* \(n, 2\)"):
        g.filter(np.zeros((5, 3)))
    with pytest.raises(ShapeError, match="cannot be read as an array"):
        f.filter(["a", "b"])


@pytest.mark.parametrize("make", [0, 1, 2])
def test_nan_is_an_error_unless_skipping_and_inf_always(make: int) -> None:
    z = np.array([0.1, 0.2, np.nan, 0.4])
    with pytest.raises(NonFiniteError, match=r"measurement 2 is NaN.*skip_missing=True"):
        _filters(AR1)[make].filter(z)
    r = _filters(AR1, skip_missing=True)[make].filter(z)
    assert r.missing.tolist() == [False, False, True, False]
    with pytest.raises(NonFiniteError, match="measurement 1 is inf"):
        _filters(AR1, skip_missing=True)[make].filter([0.0, np.inf])
    # Several channels: the message names the channel.
    zz = np.zeros((6, 3))
    zz[4, 2] = np.nan
    with pytest.raises(NonFiniteError, match="channel 2: measurement 4 is NaN"):
        _filters(AR1)[make].filter(zz)


def test_non_positive_definite_covariances() -> None:
    with pytest.raises(InvalidParameterError, match="R is not positive semi-definite"):
        StateSpace(A=[[0.5]], H=[[1.0]], Q=[[1.0]], R=[[-1.0]])
    # R = 0 is a valid model for the Kalman filter, not for the particle
    # filter's likelihood.
    exact = StateSpace.ar([0.5], q=1.0, r=0.0)
    r = KalmanFilter(exact).filter([1.0, 2.0])
    np.testing.assert_allclose(r.x[:, 0], [1.0, 2.0])
    with pytest.raises(InvalidParameterError, match="R is not positive definite"):
        ParticleFilter(exact, 10, seed=0).filter([1.0, 2.0])
    # Nothing to stop the covariance collapsing: S = H P H' + R singular.
    blind = StateSpace(A=[[0.5]], H=[[1.0]], Q=[[0.0]], R=[[0.0]], P0=[[0.0]])
    with pytest.raises(InvalidParameterError, match=r"innovation covariance .* step 0"):
        KalmanFilter(blind).filter([1.0])


def test_particle_filter_options() -> None:
    for bad in (0, -3, 2.5, True):
        with pytest.raises(InvalidParameterError, match="at least 1 particle"):
            ParticleFilter(AR1, bad)
    with pytest.raises(InvalidParameterError) as e:
        ParticleFilter(AR1, resampler="bogus")
    assert str(e.value) == ("unknown resampler 'bogus'; choose one of " + ", ".join(RESAMPLERS))
    assert RESAMPLERS == ("multinomial", "stratified", "systematic", "residual")
    with pytest.raises(InvalidParameterError, match="choose one of bootstrap, optimal"):
        ParticleFilter(AR1, proposal="auxiliary")
    with pytest.raises(InvalidParameterError, match="choose one of gaussian, student_t"):
        ParticleFilter(AR1, likelihood="cauchy")
    with pytest.raises(InvalidParameterError, match=r"outside \[0, 1\]"):
        ParticleFilter(AR1, ess_threshold=1.5)
    with pytest.raises(InvalidParameterError, match="Gaussian likelihood only"):
        ParticleFilter(AR1, proposal="optimal", likelihood="student_t")
    with pytest.raises(InvalidParameterError, match="df 0"):
        ParticleFilter(AR1, likelihood="student_t", df=0.0)
    with pytest.raises(InvalidParameterError, match="seed -1"):
        ParticleFilter(AR1, seed=-1)
    with pytest.raises(InvalidParameterError, match="runs 0"):
        ParticleFilter(AR1, seed=1).filter([0.0], runs=0)


def test_model_must_be_a_statespace() -> None:
    with pytest.raises(InvalidParameterError, match=r"give an imunoise\.StateSpace"):
        KalmanFilter([[0.5]])  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="skip_missing must be True or False"):
        KalmanFilter(AR1, skip_missing="yes")  # type: ignore[arg-type]


def test_core_rejects_bad_models_itself() -> None:
    # The bindings check what they are given, even bypassing StateSpace.
    from imunoise import _core

    a = np.array([[0.5]])
    z = np.zeros((3, 1, 1))
    with pytest.raises(ShapeError, match="A is 1x1 and H is 1x2"):
        _core.kalman_filter(z, a, np.ones((1, 2)), a, a, np.zeros(1), a)
    with pytest.raises(InvalidParameterError, match="Q is not positive semi-definite"):
        _core.kalman_filter(z, a, a, -a, a, np.zeros(1), a)
    with pytest.raises(ShapeError, match="x0 has 2 entries"):
        _core.kalman_filter(z, a, a, a, a, np.zeros(2), a)
