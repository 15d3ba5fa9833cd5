r"""Experiment 3, beyond the study: the dynamic fidelity of each filter.

Does a filter keep a moving angular rate?

On a static log every filter "reduces noise" by scaling its output down;
on a moving gyro the same scaling is an error. This experiment puts known
angular rates :math:`\omega(t)` (sines of 0.1-10 Hz, a square wave of
steps, a ramp) under the static noise of experiment 2 (the built-in study
gyro, 100 Hz), runs every filter on :math:`z = \omega + n` and measures,
from each output :math:`y`, against the truth:

* **gain and phase at each sine frequency** :math:`f`: the least-squares
  fit :math:`y \approx a \sin 2\pi f t + b \cos 2\pi f t + c` over whole
  periods after a start-up time, gain :math:`\sqrt{a^2 + b^2}/\Omega`
  (:math:`\Omega` the sine's amplitude) and phase
  :math:`\arctan(b/a)` (negative: the output lags), with the delay
  :math:`-\text{phase}/2\pi f` (:func:`sine_response`);
* **the step**: the responses to the square wave's edges, averaged (the
  falling edges sign-flipped) so the noise averages out; step gain (final
  value over step height: the measured DC gain), 10-90 % rise time, and
  settling time, the time after which the averaged response stays within a
  band (default 5 % of the step height) of its own final value
  (:func:`step_response`);
* **the ramp** (slope :math:`s` from :math:`t_0`): over its second half,
  the slope gain :math:`\alpha` (the fitted slope of :math:`y` over
  :math:`s`) and the lag :math:`\tau`, the mean tracking error
  :math:`\overline{s (t - t_0) - y}` over :math:`s` (:func:`ramp_response`);
* **the RMSE** of :math:`y - \omega` over the whole record and per kind
  of signal (sine, still: 20 s at rest, step, ramp), deg/s.

Each segment is filtered from the filters' initial state (the sine and
ramp fits skip ``start`` seconds; the first of the 40 averaged edges
carries the start-up).

Two model families are run, so the reader sees which one keeps the signal:

* **noise state** (the study's): :math:`x_k = A x_{k-1} + w_k`,
  :math:`z_k = x_k + v_k`, A = 0.174, Q = R, scaled so the model's
  variance :math:`Q/(1 - A^2) + R` is the static noise's. Its state is the
  *noise*; its filters (``kf``, ``akf``, ``pf``) are low-pass copies of
  :math:`z` of DC gain :math:`K/(1 - (1 - K)A) = 0.551`: a constant rate
  comes out at 55 %. ``ma`` and ``iir`` are the unit-gain baselines of its
  bandwidth (:func:`imunoise.compare.matched_bandwidth`).
* **rate state** (``kf_rate``): the state is :math:`(\omega_k, x_k)`,
  :math:`\omega_k = \omega_{k-1} + u_k` (a random walk of std
  ``rate_walk`` per sample), :math:`x_k` the same AR(1) noise, and
  :math:`z_k = \omega_k + x_k + v_k`; the output is the rate estimate
  :math:`\hat\omega_k`, of unit DC gain.

:func:`kalman_response` gives the steady-state Kalman filter's analytic
frequency response, which the measured gains and phases of ``kf`` and
``kf_rate`` can be set against (``analytic`` in :class:`Dynamic`).

Units: rates in rad/s inside; the results in deg/s (RMSE, tracking
error), s (times), degrees (phase) and plain ratios (gains).

>>> import numpy as np
>>> t = np.arange(1000) / 100.0
>>> y = 0.5 * np.sin(2 * np.pi * 2.0 * t - 0.3)         # gain 0.5, 0.3 rad lag
>>> g, ph = sine_response(y, t, 2.0, 1.0)
>>> round(g, 9), round(ph, 9)
(0.5, -0.3)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.signal import freqz, lfilter

from imunoise.compare import kalman_dc_gain, matched_bandwidth, moving_average
from imunoise.errors import InvalidParameterError, TooShortError
from imunoise.filters import AdaptiveKalmanFilter, FilterResult, KalmanFilter, ParticleFilter
from imunoise.simulate import study_gyro
from imunoise.statespace import StateSpace

__all__ = [
    "DYNAMIC_ROWS",
    "FREQUENCIES",
    "Dynamic",
    "RowDynamics",
    "StepFigures",
    "dynamic",
    "kalman_response",
    "noise_model",
    "ramp_response",
    "rate_model",
    "sine_response",
    "step_response",
]

Array = npt.NDArray[np.float64]

#: Sine frequencies of the experiment, Hz.
FREQUENCIES: tuple[float, ...] = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0)
#: Rows: the raw gyro, the noise-state filters and baselines, the rate-state Kalman filter.
DYNAMIC_ROWS: tuple[str, ...] = ("raw", "kf", "akf", "pf", "ma", "iir", "kf_rate")

_DEG = 180.0 / math.pi
_DESCRIPTION = {
    "raw": "the gyro, unfiltered",
    "kf": "Kalman filter, the study's noise-state AR(1) model",
    "akf": "adaptive Kalman filter (Sage-Husa on R), noise-state model",
    "pf": "bootstrap particle filter resampled every step, noise-state model",
    "ma": "moving average of the noise-state KF's bandwidth, DC gain 1",
    "iir": "first-order IIR with the noise-state KF's pole, DC gain 1",
    "kf_rate": "Kalman filter whose state includes the rate (random walk + AR(1) noise)",
}
_FAMILY = {
    "raw": "none",
    "kf": "noise state",
    "akf": "noise state",
    "pf": "noise state",
    "ma": "baseline",
    "iir": "baseline",
    "kf_rate": "rate state",
}


def sine_response(
    y: npt.ArrayLike, t: npt.ArrayLike, freq: float, amplitude: float
) -> tuple[float, float]:
    r"""Gain and phase (rad) of ``y`` (n,) at ``freq`` Hz, against a sine of ``amplitude``.

    Least squares of ``y`` on :math:`\sin 2\pi f t`, :math:`\cos 2\pi f t`
    and 1 (``t`` (n,) in s): :math:`y \approx G \sin(2\pi f t + \varphi) + c`
    gives ``(G / amplitude, phi)``, phi in (-pi, pi], negative when ``y``
    lags. Give ``t`` over whole periods for the least-squares terms to be
    orthogonal (not required).
    """
    yy = np.asarray(y, dtype=np.float64)
    tt = np.asarray(t, dtype=np.float64)
    w = 2.0 * math.pi * freq * tt
    X = np.column_stack([np.sin(w), np.cos(w), np.ones_like(tt)])
    (a, b, _), *_ = np.linalg.lstsq(X, yy, rcond=None)
    return float(math.hypot(a, b) / amplitude), float(math.atan2(b, a))


@dataclass(frozen=True)
class StepFigures:
    """A step response's figures: ``gain`` (final value / step), times in s.

    ``settling_s`` is None when the response does not stay within the band
    before the end of the half-cycle.
    """

    gain: float
    rise_s: float | None
    settling_s: float | None


def step_response(y: npt.ArrayLike, rate: float, height: float, band: float) -> StepFigures:
    """Figures of one (averaged) step response ``y`` (n,) to a step of ``height``.

    The rate steps from 0 to ``height`` at sample 0 (t = 0) and the output
    before it is 0 (the caller subtracts its prior level). The final value
    is the mean of the last half of ``y``; ``gain`` is it over ``height``.
    Rise: from the first crossing of 10 % of the final value to that of
    90 %, linearly interpolated between samples (from 0 at t = -1/rate).
    Settling: the time from which ``|y - final| <= band * |height|`` holds
    to the end (0: from the first sample). Rise and settling are None when
    the output does not follow the step (``|gain| < 0.1``), settling also
    when the response leaves the band in its last half.

    >>> import numpy as np
    >>> s = step_response(np.r_[0.0, np.full(99, 2.0)], 100.0, 4.0, 0.05)
    >>> s.gain, s.settling_s, round(s.rise_s, 9)
    (0.5, 0.01, 0.008)
    """
    a = np.asarray(y, dtype=np.float64)
    if a.size < 4:
        raise TooShortError(f"a step response of {a.size} samples; give at least 4")
    final = float(np.mean(a[a.size // 2 :]))
    gain = final / height
    if abs(gain) < 0.1:
        return StepFigures(gain=gain, rise_s=None, settling_s=None)
    out = np.flatnonzero(np.abs(a - final) > band * abs(height))
    settle = None if out.size and out[-1] >= a.size // 2 else (out[-1] + 1 if out.size else 0)
    padded = np.r_[0.0, a] * math.copysign(1.0, final)

    def crossing(level: float) -> float:
        i = int(np.argmax(padded >= level))  # >= 1: padded[0] = 0 < level, and final is reached
        frac = float((level - padded[i - 1]) / (padded[i] - padded[i - 1]))
        return (i - 2 + frac) / rate

    f = abs(final)
    return StepFigures(
        gain=gain,
        rise_s=float(crossing(0.9 * f) - crossing(0.1 * f)),
        settling_s=None if settle is None else float(settle / rate),
    )


def ramp_response(
    y: npt.ArrayLike, t: npt.ArrayLike, slope: float, t0: float
) -> tuple[float, float]:
    r"""Slope gain and lag (s) of ``y`` (n,) over ``t`` (n,) against the ramp ``slope (t - t0)``.

    Gain: the slope :math:`b` of the line :math:`y \approx a + b t` over
    ``slope``. Lag: the mean tracking error over the window divided by the
    slope, :math:`\tau = \overline{s (t - t_0) - y} / s`, the time by which
    the output trails the ramp (for a unit-gain linear filter, its mean
    delay :math:`\sum_d d\,h_d`); a filter of gain below 1 trails by a time
    that grows along the ramp, and this is its mean over the window.

    >>> import numpy as np
    >>> t = np.linspace(5.0, 10.0, 501)
    >>> g, lag = ramp_response(2.0 * (t - 1.0 - 0.05), t, 2.0, 1.0)
    >>> round(g, 9), round(lag, 9)
    (1.0, 0.05)
    """
    yy = np.asarray(y, dtype=np.float64)
    u = np.asarray(t, dtype=np.float64) - t0
    b = np.polyfit(u, yy, 1)[0]
    return float(b / slope), float(np.mean(slope * u - yy) / slope)


def noise_model(noise_var: float, phi: float = 0.174) -> StateSpace:
    r"""The study's noise-state AR(1) with Q = R and total variance ``noise_var``.

    :math:`Q/(1 - \phi^2) + R = \sigma^2` with :math:`Q = R`.

    >>> round(float(noise_model(1.0).Q[0, 0]), 4)
    0.4923
    """
    q = noise_var / (1.0 / (1.0 - phi * phi) + 1.0)
    return StateSpace.ar([phi], q=q, r=q)


def rate_model(noise: StateSpace, rate_walk: float, rate_std: float) -> StateSpace:
    r"""The rate-state model: state (rate, AR(1) noise), measurement their sum plus white noise.

    ``rate_walk``: std of the rate's random-walk step per sample;
    ``rate_std``: std of the initial rate (same unit as the noise, rad/s).

    >>> m = rate_model(noise_model(1.0), 0.1, 10.0)
    >>> m.A.tolist(), m.H.tolist()
    ([[1.0, 0.0], [0.0, 0.174]], [[1.0, 1.0]])
    """
    a = float(noise.A[0, 0])
    q = float(noise.Q[0, 0])
    return StateSpace(
        [[1.0, 0.0], [0.0, a]],
        [[1.0, 1.0]],
        np.diag([rate_walk**2, q]),
        noise.R,
        P0=np.diag([rate_std**2, q / (1.0 - a * a)]),
    )


def kalman_response(
    model: StateSpace, freqs: npt.ArrayLike, rate: float, state: int = 0
) -> npt.NDArray[np.complex128]:
    r"""Analytic frequency response from ``z`` to state ``state`` of the steady-state Kalman filter.

    The steady-state filter is :math:`\hat x_k = M \hat x_{k-1} + K z_k`,
    :math:`M = (I - KH) A`, so
    :math:`H(e^{j\omega}) = e_s^T (I - M e^{-j\omega})^{-1} K` with
    :math:`\omega = 2\pi f / f_s`. At f = 0 and for the AR(1) it is
    :func:`imunoise.compare.kalman_dc_gain`.

    >>> m = noise_model(1.0)
    >>> round(float(abs(kalman_response(m, [0.0], 100.0)[0])), 4)
    0.5514
    """
    g = KalmanFilter(model).gain
    if g is None:
        raise InvalidParameterError("the model has no steady-state Kalman filter (Riccati)")
    K = np.asarray(g, dtype=np.float64)
    k = model.n_states
    M = (np.eye(k) - K @ np.asarray(model.H)) @ np.asarray(model.A)
    out = []
    for f in np.atleast_1d(np.asarray(freqs, dtype=np.float64)):
        zi = np.exp(-2j * math.pi * f / rate)
        out.append(np.linalg.solve(np.eye(k) - M * zi, K.astype(np.complex128))[state, 0])
    return np.asarray(out, dtype=np.complex128)


@dataclass(frozen=True)
class RowDynamics:
    r"""The dynamic figures of one row (raw gyro or one filter's output).

    ``gain`` and ``phase_deg`` (one per :data:`FREQUENCIES` entry) are
    measured; ``analytic_gain`` and ``analytic_phase_deg`` are the linear
    filter's frequency response where it has one (else None); ``delay_s``
    is :math:`-\text{phase}/(360 f)`. ``ramp_lag_s`` and
    ``ramp_error_deg_s``: the mean tracking error over the ramp's second
    half, in s and in deg/s. ``rmse_deg_s``: over the whole record;
    ``rmse_by_signal_deg_s``: per signal kind (sine, still, step, ramp).
    """

    name: str
    description: str
    family: str
    gain: tuple[float, ...]
    phase_deg: tuple[float, ...]
    delay_s: tuple[float, ...]
    analytic_gain: tuple[float, ...] | None
    analytic_phase_deg: tuple[float, ...] | None
    step: StepFigures
    ramp_gain: float
    ramp_lag_s: float
    ramp_error_deg_s: float
    rmse_deg_s: float
    rmse_by_signal_deg_s: dict[str, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "description": self.description,
            "model": self.family,
            "gain": list(self.gain),
            "phase_deg": list(self.phase_deg),
            "delay_s": list(self.delay_s),
            "analytic_gain": None if self.analytic_gain is None else list(self.analytic_gain),
            "analytic_phase_deg": (
                None if self.analytic_phase_deg is None else list(self.analytic_phase_deg)
            ),
            "step_gain": self.step.gain,
            "rise_s": self.step.rise_s,
            "settling_s": self.step.settling_s,
            "ramp_gain": self.ramp_gain,
            "ramp_lag_s": self.ramp_lag_s,
            "ramp_error_deg_s": self.ramp_error_deg_s,
            "rmse_deg_s": self.rmse_deg_s,
            "rmse_by_signal_deg_s": dict(self.rmse_by_signal_deg_s),
        }


@dataclass(frozen=True)
class Dynamic:
    """Experiment 3: the signals, the two models and every row's figures.

    ``traces`` holds, for the plots, the step segment's time (s) and, per
    row, its output in deg/s, with ``"truth"``.
    """

    rate: float
    frequencies: tuple[float, ...]
    amplitude_deg_s: float
    step_deg_s: float
    ramp_deg_s2: float
    band: float
    start_s: float
    noise_std_deg_s: float
    rate_walk_deg_s: float
    noise_model: StateSpace
    rate_model: StateSpace
    kf_dc_gain: float
    rows: dict[str, RowDynamics]
    particles: int
    seed: int
    traces: dict[str, Array] = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """The ``dynamic`` entry of ``paper.json``."""
        return {
            "rate_hz": self.rate,
            "frequencies_hz": list(self.frequencies),
            "sine_amplitude_deg_s": self.amplitude_deg_s,
            "step_deg_s": self.step_deg_s,
            "ramp_deg_s2": self.ramp_deg_s2,
            "settling_band": self.band,
            "start_s": self.start_s,
            "noise_std_deg_s": self.noise_std_deg_s,
            "rate_walk_deg_s_per_sample": self.rate_walk_deg_s,
            "noise_model": self.noise_model.to_dict(),
            "rate_model": self.rate_model.to_dict(),
            "kf_analytic_dc_gain": self.kf_dc_gain,
            "particles": self.particles,
            "seed": self.seed,
            "rows": {k: r.to_dict() for k, r in self.rows.items()},
        }


def _x(r: Any, state: int = 0) -> Array:
    if not isinstance(r, FilterResult):  # pragma: no cover - one channel in, one result out
        raise InvalidParameterError("one channel expected")
    return np.asarray(r.x[:, state], dtype=np.float64)


@dataclass(frozen=True)
class _Setup:
    """The two models and the particle filter's settings, shared by every row."""

    noise: StateSpace
    rated: StateSpace
    particles: int
    seed: int

    def run(self, name: str, z: Array) -> Array:
        """Row ``name``'s output for the measurements ``z`` (n,)."""
        if name == "pf":
            pf = ParticleFilter(
                self.noise, particles=self.particles, ess_threshold=1.0, seed=self.seed
            )
            return _x(pf.filter(z))
        if name == "iir":
            p = matched_bandwidth(self.noise).pole
            return np.asarray(lfilter([1.0 - p], [1.0, -p], z), dtype=np.float64)
        runs: dict[str, Callable[[], Array]] = {
            "raw": lambda: z,
            "kf": lambda: _x(KalmanFilter(self.noise).filter(z)),
            "akf": lambda: _x(AdaptiveKalmanFilter(self.noise).filter(z)),
            "ma": lambda: moving_average(z, matched_bandwidth(self.noise).ma_length),
            "kf_rate": lambda: _x(KalmanFilter(self.rated).filter(z)),
        }
        return runs[name]()


def _analytic(
    name: str, noise: StateSpace, rated: StateSpace, freqs: Sequence[float], rate: float
) -> npt.NDArray[np.complex128] | None:
    """Row ``name``'s frequency response at ``freqs`` (Hz) where it is linear, else None."""
    w = 2.0 * math.pi * np.asarray(freqs) / rate
    if name == "kf":
        return kalman_response(noise, freqs, rate)
    if name == "kf_rate":
        return kalman_response(rated, freqs, rate)
    if name == "iir":
        p = matched_bandwidth(noise).pole
        return np.asarray(freqz([1.0 - p], [1.0, -p], worN=w)[1], dtype=np.complex128)
    if name == "ma":
        L = matched_bandwidth(noise).ma_length
        return np.asarray(freqz(np.full(L, 1.0 / L), [1.0], worN=w)[1], dtype=np.complex128)
    if name == "raw":
        return np.ones(len(freqs), dtype=np.complex128)
    return None


@dataclass(frozen=True)
class _Segment:
    """One signal of the record: its kind, sine frequency (Hz, else 0), time (s), truth (rad/s)."""

    kind: str
    freq: float
    t: Array
    truth: Array


def _record(
    frequencies: Sequence[float], rate: float, start: float, cycles: int, omega: dict[str, float]
) -> list[_Segment]:
    """The record's segments, in order.

    Each sine (start-up + whole periods, >= 10 s and >= 3 periods), 20 s
    still, the square wave (``cycles`` of 2 s up, 2 s down), the ramp
    (``start`` at rest, then 20 s).
    """
    ts = 1.0 / rate

    def t_of(seconds: float) -> Array:
        return np.arange(round(seconds * rate), dtype=np.float64) * ts

    out = []
    for f in frequencies:
        t = t_of(start + max(3, math.ceil(10.0 * f)) / f)
        out.append(_Segment("sine", f, t, omega["amp"] * np.sin(2.0 * math.pi * f * t)))
    t = t_of(20.0)
    out.append(_Segment("still", 0.0, t, np.zeros(t.size)))
    t = t_of(4.0 * cycles)
    half = round(2.0 * rate)
    up = (np.arange(t.size) // half) % 2 == 0
    out.append(_Segment("step", 0.0, t, omega["step"] * up.astype(np.float64)))
    t = t_of(start + 20.0)
    out.append(_Segment("ramp", 0.0, t, omega["ramp"] * np.maximum(t - start, 0.0)))
    return out


def _mean_step(y: Array, cycles: int, half: int) -> Array:
    """The square wave's edge responses, averaged.

    Rising edges as they are, falling ones sign-flipped, each less the
    level before it (the mean of the last half of the half-cycle before).
    """
    w = y.reshape(cycles, 2, half)
    q = half // 2
    high = w[:, 0, -q:].mean(axis=1)
    low_before = np.r_[0.0, w[:-1, 1, -q:].mean(axis=1)]
    up = w[:, 0, :] - low_before[:, None]
    down = high[:, None] - w[:, 1, :]
    return np.asarray(np.vstack([up, down]).mean(axis=0), dtype=np.float64)


def _row(
    name: str,
    ys: list[Array],
    segs: list[_Segment],
    h: npt.NDArray[np.complex128] | None,
    *,
    rate: float,
    start: float,
    band: float,
    cycles: int,
    omega: dict[str, float],
) -> RowDynamics:
    """Every figure of one row from its outputs ``ys`` (one per segment)."""
    gains, phases = [], []
    for y, sg in zip(ys, segs, strict=True):
        if sg.kind == "sine":
            keep = sg.t >= start
            g, ph = sine_response(y[keep], sg.t[keep], sg.freq, omega["amp"])
            gains.append(g)
            phases.append(math.degrees(ph))
    freqs = [sg.freq for sg in segs if sg.kind == "sine"]
    i_step = next(i for i, sg in enumerate(segs) if sg.kind == "step")
    i_ramp = next(i for i, sg in enumerate(segs) if sg.kind == "ramp")
    mean_resp = _mean_step(ys[i_step], cycles, round(2.0 * rate))
    sf = step_response(mean_resp, rate, omega["step"], band)
    t_r = segs[i_ramp].t
    late = t_r >= start + 10.0
    rg, lag = ramp_response(ys[i_ramp][late], t_r[late], omega["ramp"], start)
    sq: dict[str, float] = {}
    cnt: dict[str, int] = {}
    for y, sg in zip(ys, segs, strict=True):
        sq[sg.kind] = sq.get(sg.kind, 0.0) + float(np.sum((y - sg.truth) ** 2))
        cnt[sg.kind] = cnt.get(sg.kind, 0) + sg.t.size
    return RowDynamics(
        name=name,
        description=_DESCRIPTION[name],
        family=_FAMILY[name],
        gain=tuple(gains),
        phase_deg=tuple(phases),
        delay_s=tuple(-p / (360.0 * f) for p, f in zip(phases, freqs, strict=True)),
        analytic_gain=None if h is None else tuple(float(v) for v in np.abs(h)),
        analytic_phase_deg=None if h is None else tuple(float(v) for v in np.angle(h, deg=True)),
        step=sf,
        ramp_gain=rg,
        ramp_lag_s=lag,
        ramp_error_deg_s=lag * omega["ramp"] * _DEG,
        rmse_deg_s=math.sqrt(sum(sq.values()) / sum(cnt.values())) * _DEG,
        rmse_by_signal_deg_s={k: math.sqrt(sq[k] / cnt[k]) * _DEG for k in sq},
    )


def dynamic(
    noise: npt.ArrayLike | None = None,
    rate: float = 100.0,
    *,
    frequencies: Sequence[float] = FREQUENCIES,
    amplitude: float = 10.0,
    step: float = 10.0,
    ramp: float = 5.0,
    band: float = 0.05,
    rate_walk: float = 0.1,
    start: float = 2.0,
    cycles: int = 20,
    rows: Sequence[str] = DYNAMIC_ROWS,
    particles: int = 1000,
    seed: int = 0,
) -> Dynamic:
    """Experiment 3: known rates under the static noise, every row's dynamic figures.

    Parameters
    ----------
    noise : (n,) array_like of float, optional
        Static gyro noise in rad/s (its mean is removed; at least as long as
        the record, about 240 s at 100 Hz with the defaults). Default:
        ``np.deg2rad(imunoise.study_gyro(seed))``, experiment 2's gyro.
    rate : float
        Sample rate, Hz (the sines must be below half of it).
    frequencies : sequence of float
        Sine frequencies, Hz.
    amplitude, step, ramp : float
        Sine amplitude (deg/s), step height (deg/s), ramp slope (deg/s^2).
    band : float
        Settling band, a fraction of the step height.
    rate_walk : float
        The rate-state model's random-walk std per sample, deg/s.
    start : float
        Start-up time skipped before the sine and ramp fits, s.
    cycles : int
        Square-wave cycles (each 4 s: 2 s up, 2 s down) averaged for the step.
    rows : sequence of str
        Rows from :data:`DYNAMIC_ROWS`.
    particles, seed : int
        Particle filter size and seed.

    """
    unknown = [r for r in rows if r not in DYNAMIC_ROWS]
    if unknown:
        raise InvalidParameterError(
            f"unknown row(s) {', '.join(unknown)}; choose from {', '.join(DYNAMIC_ROWS)}"
        )
    if any(not 0.0 < f < rate / 2.0 for f in frequencies) or not frequencies:
        raise InvalidParameterError(
            f"sine frequencies {list(frequencies)} Hz must lie in (0, {rate / 2:g}) (Nyquist)"
        )
    if not 0.0 < band < 1.0 or cycles < 1 or start < 0.0:
        raise InvalidParameterError(
            f"band {band} must be in (0, 1), cycles {cycles} >= 1 and start {start} s >= 0"
        )
    n0 = np.deg2rad(study_gyro(seed=seed)) if noise is None else np.asarray(noise, np.float64)
    n0 = n0 - float(np.mean(n0))
    omega = {"amp": math.radians(amplitude), "step": math.radians(step), "ramp": math.radians(ramp)}
    segs = _record(frequencies, rate, start, cycles, omega)
    total = sum(sg.t.size for sg in segs)
    if n0.size < total:
        raise TooShortError(
            f"the noise has {n0.size} samples; experiment 3 needs {total} "
            f"({total / rate:g} s at {rate:g} Hz)"
        )
    var = float(np.var(n0))
    noise_ss = noise_model(var)
    rated = rate_model(noise_ss, math.radians(rate_walk), math.radians(max(amplitude, step)))
    setup = _Setup(noise_ss, rated, int(particles), int(seed))
    bounds = np.cumsum([0] + [sg.t.size for sg in segs])
    zs = [sg.truth + n0[b0:b1] for sg, b0, b1 in zip(segs, bounds[:-1], bounds[1:], strict=True)]
    i_step = next(i for i, sg in enumerate(segs) if sg.kind == "step")
    half = round(2.0 * rate)
    traces = {"t": segs[i_step].t[: 2 * half], "truth": segs[i_step].truth[: 2 * half] * _DEG}
    result: dict[str, RowDynamics] = {}
    for r in rows:
        ys = [setup.run(r, z) for z in zs]
        h = _analytic(r, noise_ss, rated, frequencies, rate)
        result[r] = _row(
            r, ys, segs, h, rate=rate, start=start, band=band, cycles=cycles, omega=omega
        )
        traces[r] = ys[i_step][: 2 * half] * _DEG
    return Dynamic(
        rate=float(rate),
        frequencies=tuple(float(f) for f in frequencies),
        amplitude_deg_s=float(amplitude),
        step_deg_s=float(step),
        ramp_deg_s2=float(ramp),
        band=float(band),
        start_s=float(start),
        noise_std_deg_s=math.sqrt(var) * _DEG,
        rate_walk_deg_s=float(rate_walk),
        noise_model=noise_ss,
        rate_model=rated,
        kf_dc_gain=kalman_dc_gain(noise_ss),
        rows=result,
        particles=int(particles),
        seed=int(seed),
        traces=traces,
    )
