r"""The study's comparison made fair: Allan terms of raw and filtered output, and DC gains.

The study (Hu 2019) runs a Kalman and a particle filter on a static gyro
log whose noise it models as an AR(1) state observed in white noise,

.. math::

    x_k = A x_{k-1} + w_k,\ w_k \sim \mathcal N(0, Q) \qquad
    z_k = x_k + v_k,\ v_k \sim \mathcal N(0, R),

and compares the angle random walk N and bias instability B of the raw log
with those of each filter's *output* :math:`\hat x_k = E[x_k | z_0..z_k]`.
Be clear what that output is: the state is the correlated part of the
sensor's *noise*, so :math:`\hat x` is an estimate of noise, not a cleaned
angular rate. It is a linear low-pass of the log: in steady state

.. math::

    \hat x_k = (1 - K) A\, \hat x_{k-1} + K z_k, \qquad
    g = \frac{K}{1 - (1 - K) A} \quad \text{(DC gain)},

with :math:`K` the steady-state Kalman gain. With the study's
:math:`A = 0.174` and :math:`Q = R`, :math:`K = 0.504` and :math:`g = 0.55`:
a constant true rate comes out at 55 % of its value, and the Allan
deviation of the output is scaled by about the same factor at long tau. So
beside the study's table :func:`compare_channel` always reports

* the DC gain :math:`g` of every filter (closed form for the Kalman filter,
  for the others the least-squares gain of the output's block means on the
  input's, :func:`lowfreq_dc_gain`);
* the same terms of the output divided by :math:`g` (unit DC gain): what
  is left of the "reduction" once the scaling is undone;
* two plain baselines of the Kalman filter's bandwidth, both of unit DC
  gain: the first-order IIR with the same pole
  :math:`a = (1-K)A`, :math:`y_k = a y_{k-1} + (1 - a) z_k`, and a moving
  average of length :math:`L = \mathrm{round}((1+a)/(1-a))` (the same
  noise-equivalent bandwidth: :math:`\sum h^2 = (1-a)/(1+a)` for the IIR,
  :math:`1/L` for the moving average).

Rows: ``raw``, ``kf`` (:class:`~imunoise.filters.KalmanFilter`), ``akf``
(:class:`~imunoise.filters.AdaptiveKalmanFilter`, Sage-Husa on R), ``pf``
(:class:`~imunoise.filters.ParticleFilter`, bootstrap, resampling every
step like the study's), ``ma`` and ``iir``. Data in SI (rad/s for a gyro,
m/s^2 for an accelerometer), each channel's mean removed first; the terms
come from :func:`imunoise.allan` and :func:`imunoise.identify`, so they are
reported in deg/sqrt(h) and deg/h for a gyro (``NoiseTerm.unit``).

>>> import numpy as np
>>> from imunoise import StateSpace
>>> from imunoise.compare import kalman_dc_gain, matched_bandwidth
>>> m = StateSpace.ar([0.174], q=1.0, r=1.0)
>>> round(kalman_dc_gain(m), 4)
0.5514
>>> bw = matched_bandwidth(m)
>>> round(bw.pole, 4), bw.ma_length
(0.0863, 1)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.signal import lfilter

from imunoise import timeseries
from imunoise.allan import AllanResult, allan
from imunoise.errors import InvalidParameterError, TooShortError
from imunoise.filters import AdaptiveKalmanFilter, FilterResult, KalmanFilter, ParticleFilter
from imunoise.noise import NoiseModel, NoiseTerm, identify
from imunoise.statespace import StateSpace

__all__ = [
    "FILTERS",
    "ROWS",
    "Bandwidth",
    "ChannelComparison",
    "FilterOutput",
    "Row",
    "compare_channel",
    "fit_model",
    "kalman_dc_gain",
    "lowfreq_dc_gain",
    "matched_bandwidth",
    "moving_average",
    "run_filters",
]

Array = npt.NDArray[np.float64]

#: The filters :func:`compare_channel` can run, in table order.
FILTERS: tuple[str, ...] = ("kf", "akf", "pf", "ma", "iir")
#: Rows of the table: the raw log, then the filters.
ROWS: tuple[str, ...] = ("raw", *FILTERS)
#: Model choices of :func:`fit_model`.
MODELS: tuple[str, ...] = ("study", "ml")

_DESCRIPTION = {
    "raw": "the log, mean removed",
    "kf": "Kalman filter: filtered mean of the AR(1) noise state",
    "akf": "adaptive Kalman filter (Sage-Husa, R estimated): filtered mean of the noise state",
    "pf": "bootstrap particle filter, resampled every step: mean of the noise state",
    "ma": "moving average of the Kalman filter's noise-equivalent bandwidth, DC gain 1",
    "iir": "first-order IIR with the Kalman filter's pole, DC gain 1",
}


@dataclass(frozen=True)
class Bandwidth:
    r"""The bandwidth of a model's steady-state Kalman filter, as plain filters see it.

    Attributes
    ----------
    gain : float
        Steady-state Kalman gain :math:`K` (scalar model).
    pole : float
        :math:`a = (1 - K) A` of the steady-state filter.
    noise_bandwidth : float
        :math:`\sum h^2 = (1 - a)/(1 + a)` of the unit-DC-gain filter with
        that pole (1 for no filtering).
    ma_length : int
        Moving-average length of the same noise-equivalent bandwidth,
        :math:`\max(1, \mathrm{round}((1 + a)/(1 - a)))` samples.

    """

    gain: float
    pole: float
    noise_bandwidth: float
    ma_length: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "kalman_gain": self.gain,
            "pole": self.pole,
            "noise_bandwidth": self.noise_bandwidth,
            "ma_length_samples": self.ma_length,
        }


def _scalar(model: StateSpace) -> None:
    if model.n_obs != 1:
        raise InvalidParameterError(
            f"the comparison takes a model with one measurement a step; this one has "
            f"{model.n_obs}: give a per-axis model such as StateSpace.ar([phi], q, r)"
        )


def _steady_gain(model: StateSpace) -> Array:
    g = KalmanFilter(model).gain
    if g is None:
        raise InvalidParameterError(
            "the model's Riccati recursion does not converge: it has no steady-state "
            "Kalman filter and so no DC gain (check that |A| < 1 and Q, R > 0)"
        )
    return np.asarray(g, dtype=np.float64)


def kalman_dc_gain(model: StateSpace) -> float:
    r"""DC gain from the measurement to :math:`H\hat x` of the steady-state Kalman filter.

    The steady-state filter is :math:`\hat x_k = (I - KH) A \hat x_{k-1} + K z_k`,
    so a constant :math:`z` gives
    :math:`g = H (I - (I - KH) A)^{-1} K`; for a scalar AR(1) this is
    :math:`K / (1 - (1 - K) A)`.

    >>> from imunoise import StateSpace
    >>> round(kalman_dc_gain(StateSpace.ar([0.0], q=1.0, r=1.0)), 12)   # K = Q/(Q+R)
    0.5
    """
    _scalar(model)
    K = _steady_gain(model)
    A, H = np.asarray(model.A), np.asarray(model.H)
    k = A.shape[0]
    M = np.eye(k) - (np.eye(k) - K @ H) @ A
    return float((H @ np.linalg.solve(M, K))[0, 0])


def matched_bandwidth(model: StateSpace) -> Bandwidth:
    """The pole and moving-average length that match a scalar model's Kalman filter."""
    _scalar(model)
    if model.n_states != 1:
        raise InvalidParameterError(
            f"matched baselines need a scalar state (AR(1)); this model has {model.n_states} states"
        )
    K = float(_steady_gain(model)[0, 0])
    a = (1.0 - K) * float(np.asarray(model.A)[0, 0])
    nb = (1.0 - a) / (1.0 + a)
    return Bandwidth(gain=K, pole=a, noise_bandwidth=nb, ma_length=max(1, round(1.0 / nb)))


def moving_average(z: npt.ArrayLike, length: int) -> Array:
    """Causal moving average of ``length`` samples (shorter at the start), DC gain 1.

    >>> moving_average([1.0, 2.0, 3.0, 4.0], 2).tolist()
    [1.0, 1.5, 2.5, 3.5]
    """
    a = np.asarray(z, dtype=np.float64)
    if length < 1:
        raise InvalidParameterError(f"moving-average length {length} must be >= 1")
    c = np.concatenate([[0.0], np.cumsum(a)])
    i = np.arange(1, a.size + 1)
    lo = np.maximum(i - length, 0)
    out: Array = (c[i] - c[lo]) / (i - lo)
    return out


def lowfreq_dc_gain(z: npt.ArrayLike, y: npt.ArrayLike, block: int | None = None) -> float:
    r"""DC gain of a filter measured on its own input and output, at low frequency.

    The record is cut into blocks of ``block`` samples (default
    ``max(100, n // 1000)``, long beside the filters' time constants), and
    :math:`g = \sum_j \bar y_j \bar z_j / \sum_j \bar z_j^2` is the
    least-squares gain of the block means: exact for a pure scaling and, up
    to the start-up transient, for a linear filter whose impulse response is
    short beside a block; for the adaptive and particle filters it is the
    gain they actually apply to the low-frequency content of this log, the
    factor that scales their Allan deviation at long tau. For a white input
    and a linear filter :math:`h` its expectation is
    :math:`\sum_d h_d (1 - d/m)`: low by the mean delay
    :math:`\sum_d d\,h_d / m` (under 0.1 % for the study's Kalman filter).

    >>> import numpy as np
    >>> z = np.random.default_rng(0).standard_normal(10_000)
    >>> round(lowfreq_dc_gain(z, 0.3 * z), 12)
    0.3
    """
    a = np.asarray(z, dtype=np.float64)
    b = np.asarray(y, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 1:
        raise InvalidParameterError(
            f"z and y have shapes {a.shape} and {b.shape}; give two 1-D arrays of one length"
        )
    m = max(100, a.size // 1000) if block is None else int(block)
    k = a.size // m
    if k < 2:
        raise TooShortError(
            f"{a.size} samples make {k} block(s) of {m}; the DC gain needs at least 2"
        )
    zb = a[: k * m].reshape(k, m).mean(axis=1)
    yb = b[: k * m].reshape(k, m).mean(axis=1)
    den = float(zb @ zb)
    if den == 0.0:
        raise InvalidParameterError("the input has no low-frequency content: DC gain undefined")
    return float(zb @ yb) / den


@dataclass(frozen=True)
class FilterOutput:
    """One filter's output on one channel.

    Attributes
    ----------
    name : str
        Row name (``kf``, ``pf``, ...).
    description : str
        What the output is.
    y : (n,) float
        The output, in the unit of the input (rad/s, m/s^2).
    dc_gain : float
        Its DC gain (see ``dc_gain_method``).
    dc_gain_method : str
        ``"closed form"``, ``"low-frequency regression"`` or ``"by construction"``.
    loglik : float or None
        Log-likelihood of the measurements, nats (state-space filters).

    """

    name: str
    description: str
    y: Array = field(repr=False)
    dc_gain: float
    dc_gain_method: str
    loglik: float | None = None


def _xhat(r: Any) -> Array:
    if not isinstance(r, FilterResult):
        raise InvalidParameterError("give one channel (a 1-D z) to the comparison's filters")
    return np.asarray(r.x[:, 0], dtype=np.float64)


def run_filters(
    z: npt.ArrayLike,
    model: StateSpace,
    filters: Sequence[str] = FILTERS,
    *,
    particles: int = 1000,
    seed: int = 0,
    extra: Mapping[str, Callable[[Array], Array]] | None = None,
) -> dict[str, FilterOutput]:
    """Run the chosen filters on one channel ``z`` (n,) and measure their DC gains.

    ``extra`` adds filters of your own (name to a function of ``z``), their
    DC gain measured by :func:`lowfreq_dc_gain`.
    """
    a = np.asarray(z, dtype=np.float64)
    if a.ndim != 1:
        raise InvalidParameterError(f"z has shape {a.shape}; give one channel, shape (n,)")
    unknown = [f for f in filters if f not in FILTERS]
    if unknown:
        raise InvalidParameterError(
            f"unknown filter(s) {', '.join(unknown)}; choose from {', '.join(FILTERS)}"
        )
    out: dict[str, FilterOutput] = {}
    kf = KalmanFilter(model)
    for name in filters:
        if name == "kf":
            r = kf.filter(a)
            out[name] = FilterOutput(
                name,
                _DESCRIPTION[name],
                _xhat(r),
                kalman_dc_gain(model),
                "closed form",
                float(r.loglik),  # type: ignore[union-attr]
            )
        elif name == "akf":
            r = AdaptiveKalmanFilter(model).filter(a)
            y = _xhat(r)
            out[name] = FilterOutput(
                name,
                _DESCRIPTION[name],
                y,
                lowfreq_dc_gain(a, y),
                "low-frequency regression",
                float(r.loglik),  # type: ignore[union-attr]
            )
        elif name == "pf":
            pf = ParticleFilter(model, particles=particles, ess_threshold=1.0, seed=seed)
            r = pf.filter(a)
            y = _xhat(r)
            out[name] = FilterOutput(
                name,
                _DESCRIPTION[name],
                y,
                lowfreq_dc_gain(a, y),
                "low-frequency regression",
                float(r.loglik),  # type: ignore[union-attr]
            )
        elif name == "ma":
            L = matched_bandwidth(model).ma_length
            out[name] = FilterOutput(
                name,
                f"{_DESCRIPTION[name]} (L = {L})",
                moving_average(a, L),
                1.0,
                "by construction",
            )
        else:  # iir
            p = matched_bandwidth(model).pole
            y = np.asarray(lfilter([1.0 - p], [1.0, -p], a), dtype=np.float64)
            out[name] = FilterOutput(
                name, f"{_DESCRIPTION[name]} (a = {p:.4g})", y, 1.0, "by construction"
            )
    for name, fn in (extra or {}).items():
        y = np.asarray(fn(a), dtype=np.float64)
        out[name] = FilterOutput(
            name, "user filter", y, lowfreq_dc_gain(a, y), "low-frequency regression"
        )
    return out


@dataclass(frozen=True)
class Row:
    """The noise terms of one row (raw or a filter's output), as is and gain-normalised.

    ``N`` and ``B`` are :class:`~imunoise.noise.NoiseTerm` (value and
    interval in ``.unit``: deg/sqrt(h) and deg/h for a gyro; None with a
    reason where the data do not support the term); ``N_norm`` and
    ``B_norm`` the same for the output divided by its DC gain.
    """

    name: str
    description: str
    dc_gain: float
    dc_gain_method: str
    N: NoiseTerm
    B: NoiseTerm
    N_norm: NoiseTerm
    B_norm: NoiseTerm
    loglik: float | None
    allan: AllanResult = field(repr=False)
    y: Array = field(repr=False)


@dataclass(frozen=True)
class ChannelComparison:
    """The comparison of one channel: the model, the bandwidth and the rows."""

    name: str
    sensor: str
    rate: float
    n: int
    model: StateSpace
    model_method: str
    bandwidth: Bandwidth
    rows: dict[str, Row]
    particles: int
    seed: int
    ci: float
    notes: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """``{"table", "dc_gain", "normalised", ...}`` (the schema of ``imunoise compare``)."""

        def term(t: NoiseTerm) -> float | None:
            return t.value

        def ci(t: NoiseTerm) -> list[float] | None:
            return None if t.ci is None else list(t.ci)

        any_row = next(iter(self.rows.values()))
        return {
            "sensor": self.sensor,
            "rate_hz": self.rate,
            "samples": self.n,
            "units": {"N": any_row.N.unit, "B": any_row.B.unit},
            "ci": self.ci,
            "table": {
                k: {"N": term(r.N), "B": term(r.B), "N_ci": ci(r.N), "B_ci": ci(r.B)}
                for k, r in self.rows.items()
            },
            "dc_gain": {k: r.dc_gain for k, r in self.rows.items()},
            "dc_gain_method": {k: r.dc_gain_method for k, r in self.rows.items()},
            "normalised": {
                k: {
                    "N": term(r.N_norm),
                    "B": term(r.B_norm),
                    "N_ci": ci(r.N_norm),
                    "B_ci": ci(r.B_norm),
                }
                for k, r in self.rows.items()
            },
            "loglik": {k: r.loglik for k, r in self.rows.items() if r.loglik is not None},
            "description": {k: r.description for k, r in self.rows.items()},
            "model": {"method": self.model_method, **self.model.to_dict()},
            "bandwidth": self.bandwidth.to_dict(),
            "particles": self.particles,
            "seed": self.seed,
            "notes": list(self.notes),
        }


def fit_model(x: npt.ArrayLike, method: str = "study", *, max_samples: int = 50_000) -> StateSpace:
    """The AR(1) state space of a de-meaned channel.

    ``"study"``: AR(1) by conditional least squares, ``A`` its coefficient,
    ``Q`` its residual variance and ``R = Q`` (the study's tuning).
    ``"ml"``: the joint maximum-likelihood fit of the AR(1) state and the
    measurement noise (:func:`imunoise.timeseries.fit_ar_noise`) on the
    first ``max_samples`` samples.
    """
    a = np.asarray(x, dtype=np.float64)
    if method == "study":
        ar = timeseries.fit_ar(a, 1)
        return ar.state_space(ar.noise_variance)
    if method == "ml":
        cap = a.size if max_samples <= 0 else min(a.size, max_samples)
        return timeseries.fit_ar_noise(a[:cap], 1).state_space()
    raise InvalidParameterError(f"unknown model {method!r}; choose one of {', '.join(MODELS)}")


def _terms(
    y: Array, rate: float, sensor: str, ci: float, seed: int
) -> tuple[AllanResult, NoiseModel]:
    res = allan(y, rate, ci=ci)
    assert isinstance(res, AllanResult)
    return res, identify(res, sensor=sensor, ci=ci, seed=seed)


def compare_channel(
    x: npt.ArrayLike,
    rate: float,
    *,
    name: str = "x",
    sensor: str = "gyro",
    filters: Sequence[str] = FILTERS,
    model: StateSpace | str = "study",
    particles: int = 1000,
    seed: int = 0,
    ci: float = 0.683,
    extra: Mapping[str, Callable[[Array], Array]] | None = None,
) -> ChannelComparison:
    """Fit the model, run the filters and tabulate N and B of every row, as is and normalised.

    Parameters
    ----------
    x : (n,) array_like of float
        One static channel in SI (rad/s or m/s^2); its mean is removed.
    rate : float
        Sample rate, Hz.
    name, sensor : str
        Channel name; ``"gyro"`` or ``"accel"`` (units of the terms).
    filters : sequence of str
        Rows to run, from :data:`FILTERS`.
    model : StateSpace or str
        The model, or how to fit it (``"study"`` or ``"ml"``, :func:`fit_model`).
    particles, seed : int
        Particle count and seed of the particle filter (and the bootstrap
        of the intervals).
    ci : float
        Confidence level of the intervals.
    extra : mapping of str to callable, optional
        More filters (name to function of the de-meaned channel).

    """
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1:
        raise InvalidParameterError(f"x has shape {a.shape}; give one channel, shape (n,)")
    if a.size < 100:
        raise TooShortError(
            f"channel {name} has {a.size} samples; the comparison needs at least 100 "
            "(minutes of a static log for bias instability)"
        )
    z = a - float(np.mean(a))
    method = "given" if isinstance(model, StateSpace) else model
    ss = model if isinstance(model, StateSpace) else fit_model(z, model)
    bw = matched_bandwidth(ss)
    outs = run_filters(z, ss, filters, particles=particles, seed=seed, extra=extra)
    rows: dict[str, Row] = {}
    raw = FilterOutput("raw", _DESCRIPTION["raw"], z, 1.0, "by construction")
    for o in (raw, *outs.values()):
        res, nm = _terms(o.y, rate, sensor, ci, seed)
        if o.dc_gain > 0 and math.isfinite(o.dc_gain):
            _, nn = _terms(o.y / o.dc_gain, rate, sensor, ci, seed)
            n_norm, b_norm = nn.terms["N"], nn.terms["B"]
        else:
            n_norm = b_norm = NoiseTerm(
                "N",
                "",
                None,
                None,
                nm.terms["N"].unit,
                None,
                None,
                nm.terms["N"].unit_si,
                None,
                f"DC gain {o.dc_gain:g} cannot be normalised",
            )
        rows[o.name] = Row(
            name=o.name,
            description=o.description,
            dc_gain=o.dc_gain,
            dc_gain_method=o.dc_gain_method,
            N=nm.terms["N"],
            B=nm.terms["B"],
            N_norm=n_norm,
            B_norm=b_norm,
            loglik=o.loglik,
            allan=res,
            y=o.y,
        )
    notes = []
    if ss.n_states == 1:
        A = float(np.asarray(ss.A)[0, 0])
        tc = -1.0 / (rate * math.log(abs(A))) if 0 < abs(A) < 1 else 0.0
        notes.append(
            f"the AR(1) state has A = {A:.4g} (correlation time {tc:.3g} s): it cannot "
            "represent bias instability (a flicker floor over minutes); the filters' output is "
            "their estimate of that state, i.e. of the noise, not a cleaned rate"
        )
    return ChannelComparison(
        name=name,
        sensor=sensor,
        rate=float(rate),
        n=int(a.size),
        model=ss,
        model_method=method,
        bandwidth=bw,
        rows=rows,
        particles=int(particles),
        seed=int(seed),
        ci=float(ci),
        notes=tuple(notes),
    )
