"""Experiment 3 (``imunoise.dynamic``): measured responses against the analytic ones."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from imunoise import KalmanFilter
from imunoise.compare import kalman_dc_gain, matched_bandwidth
from imunoise.dynamic import (
    FREQUENCIES,
    dynamic,
    kalman_response,
    noise_model,
    ramp_response,
    sine_response,
    step_response,
)
from imunoise.errors import InvalidParameterError, TooShortError

RATE = 100.0


@pytest.fixture(scope="module")
def exp3():
    return dynamic(rows=("raw", "kf", "iir", "kf_rate", "pf"), particles=200, seed=0)


def _iir(a: float, f: float) -> complex:
    """First-order IIR y = a y[-1] + (1 - a) z, its H(e^jw) in closed form."""
    w = 2 * math.pi * f / RATE
    return (1 - a) / (1 - a * complex(math.cos(w), -math.sin(w)))


def test_sine_response_of_a_noise_free_iir_is_its_frequency_response() -> None:
    a = 0.6
    t = np.arange(3000) / RATE
    for f in (0.3, 2.0, 7.0, 20.0):
        y = lfilter([1 - a], [1, -a], np.sin(2 * math.pi * f * t))
        keep = t >= 1.0  # transient a^100 gone
        g, ph = sine_response(y[keep], t[keep], f, 1.0)
        h = _iir(a, f)
        assert g == pytest.approx(abs(h), rel=1e-9)
        assert ph == pytest.approx(math.atan2(h.imag, h.real), abs=1e-9)


def test_measured_iir_gain_and_phase_under_the_study_noise(exp3) -> None:
    # Under the study gyro's noise (0.24 deg/s per sample) and 10 deg/s sines, the
    # least-squares gain has a std of about 0.24 / (10 sqrt(n/2)) < 1.1e-3 (n >= 1000)
    # and the phase about the same in rad (0.06 deg): tolerances 5e-3 and 0.3 deg.
    a = matched_bandwidth(exp3.noise_model).pole
    r = exp3.rows["iir"]
    for f, g, ph in zip(FREQUENCIES, r.gain, r.phase_deg, strict=True):
        h = _iir(a, f)
        assert g == pytest.approx(abs(h), abs=5e-3)
        assert ph == pytest.approx(math.degrees(math.atan2(h.imag, h.real)), abs=0.3)


def test_noise_state_kf_dc_gain_is_its_steady_state_gain(exp3) -> None:
    r = exp3.rows["kf"]
    g = kalman_dc_gain(exp3.noise_model)
    assert g == pytest.approx(0.5514, abs=1e-4)  # EVALUATION.md section 2: about 0.55
    # The averaged step (40 edges, 100 samples of plateau each): noise std < 1e-3 of the step.
    assert r.step.gain == pytest.approx(g, abs=3e-3)
    assert r.ramp_gain == pytest.approx(g, abs=3e-3)
    # Measured at every frequency against K / (1 - (1 - K) A e^-jw), same tolerances as the IIR.
    k = float(exp3.noise_model.A[0, 0])
    kk = float(np.asarray(KalmanFilter(exp3.noise_model).gain)[0, 0])
    for f, gm, ph in zip(FREQUENCIES, r.gain, r.phase_deg, strict=True):
        w = 2 * math.pi * f / RATE
        h = kk / (1 - (1 - kk) * k * complex(math.cos(w), -math.sin(w)))
        assert gm == pytest.approx(abs(h), abs=5e-3)
        assert ph == pytest.approx(math.degrees(math.atan2(h.imag, h.real)), abs=0.3)
    assert r.analytic_gain is not None
    assert r.analytic_gain[0] == pytest.approx(g, rel=1e-3)  # 0.1 Hz is DC for this pole


def test_rate_state_kf_keeps_the_signal(exp3) -> None:
    r, kf, raw = exp3.rows["kf_rate"], exp3.rows["kf"], exp3.rows["raw"]
    # Unit DC gain (step and ramp), within the noise.
    assert r.step.gain == pytest.approx(1.0, abs=3e-3)
    assert r.ramp_gain == pytest.approx(1.0, abs=3e-3)
    # Its measured response equals its steady-state analytic one.
    assert r.analytic_gain is not None
    assert r.analytic_phase_deg is not None
    assert np.allclose(r.gain, r.analytic_gain, atol=5e-3)
    assert np.allclose(r.phase_deg, r.analytic_phase_deg, atol=0.5)
    # At rest it lowers the noise (its noise bandwidth is below 1) ...
    assert r.rmse_by_signal_deg_s["still"] < 0.6 * raw.rmse_by_signal_deg_s["still"]
    # ... and on the ramp it is far nearer the truth than the noise-state KF.
    assert r.rmse_by_signal_deg_s["ramp"] < 0.05 * kf.rmse_by_signal_deg_s["ramp"]
    assert r.step.settling_s is not None
    assert kf.ramp_lag_s > 1.0  # the 0.55 gain makes it trail the ramp by seconds
    # The raw gyro: unit gain, no phase, RMSE = its noise std (1 %: n = 2.4e4).
    assert np.allclose(raw.gain, 1.0, atol=5e-3)
    assert raw.rmse_deg_s == pytest.approx(exp3.noise_std_deg_s, rel=0.02)


def test_the_particle_filter_loses_a_moving_rate(exp3) -> None:
    # Its bootstrap particles come from the noise state's prior, std sqrt(Q) ~ 0.17 deg/s:
    # a 10 deg/s rate is dozens of sigma out, the weights degenerate and the mean lags
    # far below the Kalman filter's 0.55 (measured here, not assumed: a finding).
    assert exp3.rows["pf"].step.gain < 0.5 * exp3.rows["kf"].step.gain


def test_step_and_ramp_of_a_noise_free_iir() -> None:
    a = 0.8
    n = 400
    y = lfilter([1 - a], [1, -a], np.full(n, 2.0))  # 2 (1 - a^(k+1))
    s = step_response(y, RATE, 2.0, 0.05)
    assert s.gain == pytest.approx(1.0, abs=1e-12)
    # Within the band from the first k with a^(k+1) <= 0.05: k + 1 = ceil(ln 0.05 / ln 0.8)
    # = 14, so sample k = 13, at t = 0.13 s (the step's first sample is at t = 0).
    k = math.ceil(math.log(0.05) / math.log(a)) - 1
    assert s.settling_s == pytest.approx(k / RATE, abs=1e-12)
    assert s.rise_s is not None
    assert 0.0 < s.rise_s < 0.15
    t = np.arange(2000) / RATE
    ramp = lfilter([1 - a], [1, -a], 3.0 * t)
    g, lag = ramp_response(ramp[500:], t[500:], 3.0, 0.0)
    assert g == pytest.approx(1.0, abs=1e-9)
    assert lag == pytest.approx(a / (1 - a) / RATE, rel=1e-9)  # the IIR's mean delay


def test_kalman_response_at_dc_is_the_closed_form() -> None:
    m = noise_model(2.5e-5)
    assert abs(kalman_response(m, [0.0], RATE)[0]) == pytest.approx(kalman_dc_gain(m), rel=1e-12)


def test_bad_input() -> None:
    with pytest.raises(InvalidParameterError, match="Nyquist"):
        dynamic(frequencies=(60.0,), rows=("raw",))
    with pytest.raises(InvalidParameterError, match="unknown row"):
        dynamic(rows=("xx",))
    with pytest.raises(TooShortError, match="needs"):
        dynamic(np.zeros(1000), rows=("raw",))
