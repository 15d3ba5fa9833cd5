r"""Kalman, adaptive Kalman and particle filters on a linear Gaussian state space.

Every filter takes a :class:`~imunoise.statespace.StateSpace`

.. math::

    X_k = A X_{k-1} + w_k,\ w_k \sim \mathcal N(0, Q) \qquad
    Z_k = H X_k + v_k,\ v_k \sim \mathcal N(0, R) \qquad
    X_0 \sim \mathcal N(x_0, P_0)

and measurements ``z``, and returns a :class:`FilterResult`. The first
measurement ``z[0]`` is of :math:`X_1`: the filters predict before their
first update (statsmodels' convention: :math:`a_1 = A x_0`,
:math:`P_1 = A P_0 A' + Q`). Everything runs in the Rust core, the GIL
released, the channels of multi-channel ``z`` in parallel.

* :class:`KalmanFilter`: the exact posterior mean and covariance of this
  model. Joseph-form update
  :math:`P = (I - KH) P^- (I - KH)' + K R K'`, which keeps :math:`P`
  symmetric positive semi-definite; the log-likelihood
  :math:`\sum_t \ln \mathcal N(v_t; 0, S_t)` of the innovations
  :math:`v_t = z_t - H x^-_t`, :math:`S_t = H P^-_t H' + R`; the
  steady-state gain; ``.smooth`` (Rauch-Tung-Striebel).
* :class:`AdaptiveKalmanFilter`: the same filter with :math:`R` (and
  :math:`Q`) estimated online from the innovations: Sage-Husa with a
  forgetting factor, or the windowed innovation covariance of Mehra (1970)
  and Mohamed & Schwarz (1999), :math:`\hat R = \hat C_v - H P^- H'`.
* :class:`ParticleFilter`: the bootstrap filter of the study (Hu 2019; sample
  :math:`x_k \sim p(x_k | x_{k-1})`, weight by :math:`p(z_k | x_k)`,
  resample), with log-weights, resampling when the effective sample size
  drops below ``ess_threshold * particles`` (``1.0``: every step, the
  study's filter), the optimal proposal :math:`p(x_k | x_{k-1}, z_k)` of the
  linear Gaussian model, a Student-t likelihood for spiky logs, and an
  estimate of the log-likelihood. For this model it converges to the Kalman
  filter as the particles grow (error :math:`\propto N^{-1/2}`): it cannot do
  better.

Shapes (``n`` steps, ``k`` states, ``p`` measurements a step): ``z`` is
``(n,)`` or ``(n, channels)`` for a model with one measurement (a gyro
axis), ``(n, p)`` or ``(n, channels, p)`` for ``p`` measurements. One
channel gives one :class:`FilterResult`, several a tuple of them. Units are
those of ``z`` (rad/s, deg/s, m/s^2): the state and its square root of
variance in the same unit.

NaN marks a missing measurement: with ``skip_missing=True`` the filter
predicts through it (no update, no log-likelihood term), otherwise it is an
error, as is any infinite value.

>>> import numpy as np
>>> from imunoise import StateSpace, KalmanFilter, ParticleFilter
>>> model = StateSpace.ar([0.174], q=1.0, r=1.0)       # the study's AR(1), equal Q and R
>>> z = np.array([0.3, -1.2, 0.8, 0.1, 2.0])
>>> kf = KalmanFilter(model).filter(z)
>>> kf.x.shape, kf.P.shape, np.round(kf.gain, 4)
((5, 1), (5, 1, 1), array([[0.5038]]))
>>> pf = ParticleFilter(model, particles=20_000, ess_threshold=1.0, seed=1).filter(z)
>>> bool(np.max(np.abs(pf.x - kf.x)) < 0.02), bool(abs(pf.loglik - kf.loglik) < 0.05)
(True, True)
"""

from __future__ import annotations

import math
import secrets
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from imunoise import _core
from imunoise.errors import InvalidParameterError, ShapeError, TooShortError
from imunoise.statespace import StateSpace

__all__ = [
    "ADAPTIVE_METHODS",
    "LIKELIHOODS",
    "PROPOSALS",
    "RESAMPLERS",
    "AdaptiveKalmanFilter",
    "FilterResult",
    "KalmanFilter",
    "ParticleFilter",
    "resample",
]

Array = npt.NDArray[np.float64]

#: Resampling schemes of :class:`ParticleFilter`, each O(N).
RESAMPLERS: tuple[str, ...] = tuple(_core.resamplers())
#: Proposals of :class:`ParticleFilter`.
PROPOSALS: tuple[str, ...] = ("bootstrap", "optimal")
#: Measurement densities of :class:`ParticleFilter`.
LIKELIHOODS: tuple[str, ...] = ("gaussian", "student_t")
#: Estimators of :class:`AdaptiveKalmanFilter`.
ADAPTIVE_METHODS: tuple[str, ...] = ("sage_husa", "innovation")

_ESTIMATE = {"R": (True, False), "Q": (False, True), "RQ": (True, True)}


def _frozen(a: npt.ArrayLike, shape: tuple[int, ...] | None = None) -> npt.NDArray[Any]:
    out = np.asarray(a)
    if shape is not None:
        out = out.reshape(shape)
    out.setflags(write=False)
    return out


def _clean(v: Any) -> Any:
    """JSON-ready: arrays to lists, NaN and inf to None."""
    if isinstance(v, np.ndarray):
        return _clean(v.tolist())
    if isinstance(v, list):
        return [_clean(e) for e in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


@dataclass(frozen=True)
class FilterResult:
    """What a filter (or smoother) made of one channel.

    All arrays are read-only; ``n`` steps, ``k`` states, ``p`` measurements
    a step, in the unit of the measurements (variances in its square).

    Attributes
    ----------
    method : str
        ``"kalman"``, ``"kalman_steady_state"``, ``"rts_smoother"``,
        ``"sage_husa"``, ``"innovation"`` or ``"particle"``.
    x : (n, k) float
        State estimates: filtered means :math:`E[X_t | z_0..z_t]` (smoothed
        means :math:`E[X_t | z]` for the smoother; the weighted particle mean
        before resampling for the particle filter).
    P : (n, k, k) float
        Their covariances.
    innovations : (n, p) float
        :math:`v_t = z_t - H x^-_t` (NaN where the measurement is missing).
    innovation_var : (n, p, p) float
        :math:`S_t = H P^-_t H' + R` (the particle filter: from the previous
        step's weighted moments, with the covariance of its likelihood).
    loglik : float
        Log-likelihood of the measurements (an estimate for the particle
        filter), nats.
    missing : (n,) bool
        Steps whose measurement was missing and predicted through.
    gain : (k, p) float or None
        Steady-state Kalman gain of the model (None where the Riccati
        recursion does not converge, and for the adaptive and particle
        filters).
    ess : (n,) float or None
        Effective sample size at each step before resampling (particle
        filter).
    resampled : (n,) bool or None
        Whether each step resampled (particle filter).
    R_trace : (n, p, p) float or None
        :math:`R` in force at each step (adaptive filters).
    Q_trace : (n, k, k) float or None
        :math:`Q` in force at each step (adaptive filters).
    particles : int or None
        Number of particles (particle filter).
    seed : int or None
        Seed of the particle filter's random stream (give it back as
        ``seed=`` to repeat the run exactly).

    """

    method: str
    x: Array
    P: Array
    innovations: Array
    innovation_var: Array
    loglik: float
    missing: npt.NDArray[np.bool_]
    gain: Array | None = None
    ess: Array | None = None
    resampled: npt.NDArray[np.bool_] | None = None
    R_trace: Array | None = None
    Q_trace: Array | None = None
    particles: int | None = None
    seed: int | None = None

    def __len__(self) -> int:
        """Number of steps."""
        return int(self.x.shape[0])

    def to_dict(self) -> dict[str, Any]:
        """Plain lists and scalars (JSON-ready; NaN becomes None)."""
        return {
            "method": self.method,
            "x": _clean(self.x),
            "P": _clean(self.P),
            "innovations": _clean(self.innovations),
            "innovation_var": _clean(self.innovation_var),
            "loglik": _clean(float(self.loglik)),
            "missing": self.missing.tolist(),
            "gain": None if self.gain is None else _clean(self.gain),
            "ess": None if self.ess is None else _clean(self.ess),
            "resampled": None if self.resampled is None else self.resampled.tolist(),
            "R_trace": None if self.R_trace is None else _clean(self.R_trace),
            "Q_trace": None if self.Q_trace is None else _clean(self.Q_trace),
            "particles": self.particles,
            "seed": self.seed,
        }


ModelArgs = tuple[Array, Array, Array, Array, Array, Array]


def _model(model: Any) -> ModelArgs:
    if not isinstance(model, StateSpace):
        raise InvalidParameterError(
            f"model is a {type(model).__name__}; give an imunoise.StateSpace "
            "(StateSpace(A, H, Q, R, x0, P0) or StateSpace.ar(phi, q, r))"
        )
    return tuple(  # type: ignore[return-value]
        np.ascontiguousarray(m, dtype=np.float64)
        for m in (model.A, model.H, model.Q, model.R, model.x0, model.P0)
    )


def _measurements(z: npt.ArrayLike, p: int) -> tuple[Array, bool]:
    """``z`` as ``(n, channels, p)`` float64 and whether it is one channel."""
    try:
        a = np.asarray(z, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ShapeError(f"z cannot be read as an array of floats: {e}") from None
    if p == 1:
        if a.ndim == 1:
            a3, single = a[:, None, None], True
        elif a.ndim == 2:
            a3, single = a[:, :, None], False
        else:
            raise ShapeError(
                f"z has shape {a.shape}; a model with one measurement takes (n,) or (n, channels)"
            )
    elif a.ndim == 2 and a.shape[1] == p:
        a3, single = a[:, None, :], True
    elif a.ndim == 3 and a.shape[2] == p:
        a3, single = a, False
    else:
        raise ShapeError(
            f"z has shape {a.shape}; a model with {p} measurements a step (H has {p} rows) "
            f"takes (n, {p}) or (n, channels, {p})"
        )
    if a3.shape[0] == 0:
        raise TooShortError("z has no steps: give at least one measurement")
    if a3.shape[1] == 0:
        raise ShapeError(f"z has shape {a.shape}: no channels")
    return np.ascontiguousarray(a3), single


def _one_or_many(
    results: list[FilterResult], single: bool
) -> FilterResult | tuple[FilterResult, ...]:
    return results[0] if single else tuple(results)


def _bool(name: str, value: Any) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise InvalidParameterError(f"{name} must be True or False, not {value!r}")
    return bool(value)


def _kalman_result(
    raw: tuple[Any, ...], *, n: int, k: int, p: int, method: str, gain: Array | None
) -> FilterResult:
    x, cov, v, s, ll, miss = raw[:6]
    return FilterResult(
        method=method,
        x=_frozen(x, (n, k)),
        P=_frozen(cov, (n, k, k)),
        innovations=_frozen(v, (n, p)),
        innovation_var=_frozen(s, (n, p, p)),
        loglik=float(ll),
        missing=_frozen(miss),
        gain=gain,
    )


class KalmanFilter:
    r"""The Kalman filter (and RTS smoother) of a linear Gaussian model.

    Parameters
    ----------
    model : StateSpace
        The model.
    steady_state : bool
        Use the steady-state gain and covariances from the first step (a
        fixed linear filter: for a scalar AR(1) with :math:`|A| < 1`, the
        first-order low-pass :math:`x_t = (1 - K) A x_{t-1} + K z_t`)
        instead of the time-varying recursion. A missing step then keeps the
        steady covariances.
    skip_missing : bool
        Predict through NaN measurements instead of raising
        :class:`~imunoise.errors.NonFiniteError`.

    Attributes
    ----------
    gain : (k, p) float or None
        The steady-state gain (the limit of the time-varying gain), or None
        when the Riccati recursion does not converge (a model that is not
        detectable or not stabilisable).

    Examples
    --------
    >>> import numpy as np
    >>> from imunoise import StateSpace, KalmanFilter
    >>> kf = KalmanFilter(StateSpace.ar([0.5], q=1.0, r=1.0))
    >>> r = kf.filter([2.0])          # P1 = 0.25 * 4/3 + 1 = 4/3, K = 4/7
    >>> round(float(r.x[0, 0]), 12), round(float(r.P[0, 0, 0]), 12)
    (1.142857142857, 0.571428571429)
    >>> s = kf.smooth(np.array([2.0, -1.0]))
    >>> s.method, bool(s.P[0, 0, 0] < kf.filter([2.0, -1.0]).P[0, 0, 0])
    ('rts_smoother', True)

    """

    def __init__(
        self, model: StateSpace, *, steady_state: bool = False, skip_missing: bool = False
    ) -> None:
        """Check the model and work out its steady-state gain."""
        self.model = model
        self._args = _model(model)
        self.steady_state = _bool("steady_state", steady_state)
        self.skip_missing = _bool("skip_missing", skip_missing)
        g = _core.kalman_gain(*self._args)
        self.gain: Array | None = (
            None if g is None else _frozen(np.array(g), (model.n_states, model.n_obs))
        )

    def _run(self, z: npt.ArrayLike, smooth: bool) -> FilterResult | tuple[FilterResult, ...]:
        m = self.model
        z3, single = _measurements(z, m.n_obs)
        raw = _core.kalman_filter(z3, *self._args, self.skip_missing, self.steady_state, smooth)
        if smooth:
            method = "rts_smoother"
        else:
            method = "kalman_steady_state" if self.steady_state else "kalman"
        n = z3.shape[0]
        out = [
            _kalman_result(r, n=n, k=m.n_states, p=m.n_obs, method=method, gain=self.gain)
            for r in raw
        ]
        return _one_or_many(out, single)

    def filter(self, z: npt.ArrayLike) -> FilterResult | tuple[FilterResult, ...]:
        """Filtered means and covariances of every step.

        Parameters
        ----------
        z : (n,), (n, channels), (n, p) or (n, channels, p) array_like of float
            Measurements (see the module documentation for the shapes).

        Returns
        -------
        FilterResult or tuple of FilterResult
            One per channel.

        """
        return self._run(z, smooth=False)

    def smooth(self, z: npt.ArrayLike) -> FilterResult | tuple[FilterResult, ...]:
        r"""Rauch-Tung-Striebel smoothed means and covariances, given all of ``z``.

        :math:`x^s_t = x_t + C_t (x^s_{t+1} - x^-_{t+1})`,
        :math:`P^s_t = P_t + C_t (P^s_{t+1} - P^-_{t+1}) C_t'`,
        :math:`C_t = P_t A' (P^-_{t+1})^{-1}`; innovations and log-likelihood
        are the forward filter's.
        """
        return self._run(z, smooth=True)


class AdaptiveKalmanFilter:
    r"""A Kalman filter that estimates its noise covariances from the innovations.

    Parameters
    ----------
    model : StateSpace
        The model; its ``R`` and ``Q`` are the starting values.
    method : str
        ``"sage_husa"``: at update :math:`j`, with
        :math:`d_j = (1 - b) / (1 - b^{j+1})`,
        :math:`R_j = (1 - d_j) R_{j-1} + d_j (v v' - H P^- H')` and
        :math:`Q_j = (1 - d_j) Q_{j-1} + d_j (K v v' K' + P - A P_{j-1} A')`
        (falling back to the biased, positive :math:`(1 - d) R + d v v'`
        when the estimate is not positive definite).
        ``"innovation"``: :math:`\hat C_v` the mean of :math:`v v'` over the
        last ``window`` steps, :math:`R = \hat C_v - H P^- H'` (kept only
        when positive definite), :math:`Q = K \hat C_v K'`.
    forgetting : float
        Sage-Husa's forgetting factor :math:`b` in (0, 1): a memory of about
        :math:`1 / (1 - b)` steps.
    window : int
        The innovation window, steps.
    estimate : str
        ``"R"`` (default), ``"Q"`` or ``"RQ"``: which covariances adapt.
        Estimating both at once is poorly conditioned (Mehra 1970): prefer
        one with the other known. The innovation method's
        :math:`Q = K \hat C_v K'` can collapse towards 0 (a small Q gives a
        small gain, which gives a smaller Q); for Q prefer Sage-Husa.
    skip_missing : bool
        Predict through NaN measurements.

    Examples
    --------
    >>> import numpy as np
    >>> from imunoise import StateSpace, AdaptiveKalmanFilter
    >>> rng = np.random.default_rng(0)
    >>> x = np.zeros(20_000)
    >>> for t in range(1, x.size):
    ...     x[t] = 0.9 * x[t - 1] + np.sqrt(0.1) * rng.standard_normal()
    >>> z = x + rng.standard_normal(x.size)                 # true R = 1
    >>> wrong = StateSpace.ar([0.9], q=0.1, r=10.0)          # ten times too large
    >>> r = AdaptiveKalmanFilter(wrong, forgetting=0.999).filter(z)
    >>> bool(abs(float(r.R_trace[-5000:, 0, 0].mean()) - 1.0) < 0.1)
    True

    """

    def __init__(
        self,
        model: StateSpace,
        method: str = "sage_husa",
        *,
        forgetting: float = 0.99,
        window: int = 100,
        estimate: str = "R",
        skip_missing: bool = False,
    ) -> None:
        """Check the options."""
        self.model = model
        self._args = _model(model)
        if method not in ADAPTIVE_METHODS:
            raise InvalidParameterError(
                f"unknown adaptive method {method!r}; choose one of {', '.join(ADAPTIVE_METHODS)}"
            )
        if estimate not in _ESTIMATE:
            raise InvalidParameterError(
                f"unknown estimate {estimate!r}; choose one of {', '.join(_ESTIMATE)}"
            )
        f = float(forgetting)
        if not 0.0 < f < 1.0:
            raise InvalidParameterError(
                f"forgetting factor {forgetting!r} is outside (0, 1); 0.95 to 0.999 "
                "remembers about 20 to 1000 steps"
            )
        if isinstance(window, bool) or not isinstance(window, int | np.integer) or window < 1:
            raise InvalidParameterError(
                f"window {window!r} is not a whole number of steps >= 1 (tens to hundreds "
                "for a useful estimate)"
            )
        self.method = method
        self.forgetting = f
        self.window = int(window)
        self.estimate = estimate
        self.skip_missing = _bool("skip_missing", skip_missing)

    def filter(self, z: npt.ArrayLike) -> FilterResult | tuple[FilterResult, ...]:
        """Filter ``z`` (shapes as :meth:`KalmanFilter.filter`), adapting R and/or Q."""
        m = self.model
        k, p = m.n_states, m.n_obs
        z3, single = _measurements(z, p)
        est_r, est_q = _ESTIMATE[self.estimate]
        raw = _core.adaptive_filter(
            z3,
            *self._args,
            self.method,
            self.forgetting,
            self.window,
            est_r,
            est_q,
            self.skip_missing,
        )
        n = z3.shape[0]
        out = []
        for r in raw:
            base = _kalman_result(r, n=n, k=k, p=p, method=self.method, gain=None)
            out.append(
                FilterResult(
                    **{
                        **base.__dict__,
                        "R_trace": _frozen(r[6], (n, p, p)),
                        "Q_trace": _frozen(r[7], (n, k, k)),
                    }
                )
            )
        return _one_or_many(out, single)


def _seed(seed: Any) -> int | None:
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed < 2**64:
        raise InvalidParameterError(
            f"seed {seed!r} is not an integer from 0 to 2**64 - 1 (or None for a fresh one)"
        )
    return int(seed)


class ParticleFilter:
    r"""The particle filter (sequential importance resampling).

    Parameters
    ----------
    model : StateSpace
        The model (``R`` must be positive definite: it weighs the particles).
    particles : int
        Number of particles :math:`N` >= 1.
    resampler : str
        One of :data:`RESAMPLERS`: ``"multinomial"``, ``"stratified"``,
        ``"systematic"`` (default), ``"residual"``.
    ess_threshold : float
        Resample when the effective sample size
        :math:`(\sum w)^2 / \sum w^2` falls below ``ess_threshold * N``;
        ``1.0`` resamples every step (the study's filter), ``0.0`` never.
    proposal : str
        ``"bootstrap"`` (the transition :math:`p(x_k | x_{k-1})`) or
        ``"optimal"`` (:math:`p(x_k | x_{k-1}, z_k)`, exact for this model;
        Gaussian likelihood only).
    likelihood : str
        ``"gaussian"`` (:math:`\mathcal N(Hx, R)`) or ``"student_t"``
        (multivariate t with ``df`` degrees of freedom and scale ``R``,
        whose heavy tails tolerate spikes in a log).
    seed : int or None
        Seed of the random streams; channel ``c``, run ``r`` draw from the
        stream ``(seed, c, r)``, so the same seed gives the same numbers
        whatever the thread count. ``None`` draws a fresh seed each call and
        records it in the result.
    df : float
        Degrees of freedom of the Student-t likelihood.
    skip_missing : bool
        Predict through NaN measurements (the particles move, the weights
        stay).

    Examples
    --------
    >>> import numpy as np
    >>> from imunoise import StateSpace, ParticleFilter
    >>> pf = ParticleFilter(StateSpace.ar([0.174], 1.0, 1.0), particles=500, seed=3)
    >>> r = pf.filter(np.array([0.5, -0.3, 1.2]))
    >>> r.x.shape, r.ess.shape, r.seed, r.particles
    ((3, 1), (3,), 3, 500)
    >>> bool(np.array_equal(r.x, pf.filter(np.array([0.5, -0.3, 1.2])).x))   # seeded
    True

    """

    def __init__(
        self,
        model: StateSpace,
        particles: int = 1000,
        *,
        resampler: str = "systematic",
        ess_threshold: float = 0.5,
        proposal: str = "bootstrap",
        likelihood: str = "gaussian",
        seed: int | None = None,
        df: float = 4.0,
        skip_missing: bool = False,
    ) -> None:
        """Check the options."""
        self.model = model
        self._args = _model(model)
        if (
            isinstance(particles, bool)
            or not isinstance(particles, int | np.integer)
            or particles < 1
        ):
            raise InvalidParameterError(
                f"particles {particles!r} is not a whole number >= 1; the particle filter "
                "needs at least 1 particle (hundreds to thousands for a useful estimate)"
            )
        if resampler not in RESAMPLERS:
            raise InvalidParameterError(
                f"unknown resampler {resampler!r}; choose one of {', '.join(RESAMPLERS)}"
            )
        if proposal not in PROPOSALS:
            raise InvalidParameterError(
                f"unknown proposal {proposal!r}; choose one of {', '.join(PROPOSALS)}"
            )
        if likelihood not in LIKELIHOODS:
            raise InvalidParameterError(
                f"unknown likelihood {likelihood!r}; choose one of {', '.join(LIKELIHOODS)}"
            )
        thr = float(ess_threshold)
        if not 0.0 <= thr <= 1.0:
            raise InvalidParameterError(
                f"ess_threshold {ess_threshold!r} is outside [0, 1]: resample when "
                "ESS < ess_threshold * particles (1 every step, 0 never)"
            )
        d = float(df)
        if not (math.isfinite(d) and d > 0.0):
            raise InvalidParameterError(f"df {df!r} is not a positive number of degrees of freedom")
        if proposal == "optimal" and likelihood != "gaussian":
            raise InvalidParameterError(
                "the optimal proposal is exact for a Gaussian likelihood only; use "
                "proposal='bootstrap' with likelihood='student_t'"
            )
        self.particles = int(particles)
        self.resampler = resampler
        self.ess_threshold = thr
        self.proposal = proposal
        self.likelihood = likelihood
        self.seed = _seed(seed)
        self.df = d
        self.skip_missing = _bool("skip_missing", skip_missing)

    def filter(
        self, z: npt.ArrayLike, *, runs: int | None = None
    ) -> FilterResult | tuple[Any, ...]:
        """Filter ``z`` (shapes as :meth:`KalmanFilter.filter`).

        Parameters
        ----------
        z : array_like of float
            Measurements.
        runs : int or None
            ``None``: one run, the result as :meth:`KalmanFilter.filter`
            gives it. An int: that many independent Monte Carlo runs on the
            same ``z`` (streams ``(seed, channel, run)``), all in parallel,
            returned as a tuple over runs of those results.

        """
        m = self.model
        k, p = m.n_states, m.n_obs
        z3, single = _measurements(z, p)
        if runs is not None and (
            isinstance(runs, bool) or not isinstance(runs, int | np.integer) or runs < 1
        ):
            raise InvalidParameterError(f"runs {runs!r} is not a whole number >= 1")
        n_runs = 1 if runs is None else int(runs)
        seed = secrets.randbits(64) if self.seed is None else self.seed
        raw = _core.particle_filter(
            z3,
            *self._args,
            self.particles,
            self.resampler,
            self.ess_threshold,
            self.proposal,
            self.likelihood,
            self.df,
            seed,
            n_runs,
            self.skip_missing,
        )
        n, channels = z3.shape[0], z3.shape[1]
        results = [
            FilterResult(
                method="particle",
                x=_frozen(x, (n, k)),
                P=_frozen(cov, (n, k, k)),
                innovations=_frozen(v, (n, p)),
                innovation_var=_frozen(s, (n, p, p)),
                loglik=float(ll),
                missing=_frozen(miss),
                ess=_frozen(ess),
                resampled=_frozen(res),
                particles=self.particles,
                seed=seed,
            )
            for x, cov, v, s, ess, res, ll, miss in raw
        ]
        # Channel-major: results[c * n_runs + r].
        per_run = [
            _one_or_many([results[c * n_runs + r] for c in range(channels)], single)
            for r in range(n_runs)
        ]
        return per_run[0] if runs is None else tuple(per_run)


def resample(
    weights: npt.ArrayLike, method: str = "systematic", *, n: int | None = None, seed: int = 0
) -> npt.NDArray[np.int64]:
    """Ancestor indices drawn from weighted particles (the particle filter's resamplers).

    Parameters
    ----------
    weights : (N,) array_like of float
        Non-negative weights, not necessarily normalised (not all zero).
    method : str
        One of :data:`RESAMPLERS`.
    n : int or None
        Number of indices to draw (default ``N``).
    seed : int
        Seed of the random stream.

    Returns
    -------
    (n,) int64
        Indices into ``weights``; particle ``i`` appears ``n * w_i / sum(w)``
        times in expectation, and never when its weight is 0.

    Examples
    --------
    >>> from imunoise.filters import resample
    >>> resample([0.25, 0.5, 0.25], "systematic", n=4, seed=1).tolist()   # 4 w = 1, 2, 1
    [0, 1, 1, 2]
    >>> resample([0.0, 1.0, 0.0], "multinomial", n=4).tolist()
    [1, 1, 1, 1]

    """
    if method not in RESAMPLERS:
        raise InvalidParameterError(
            f"unknown resampler {method!r}; choose one of {', '.join(RESAMPLERS)}"
        )
    w = np.ascontiguousarray(weights, dtype=np.float64)
    if w.ndim != 1:
        raise ShapeError(f"weights have shape {w.shape}; give a 1-D array (N,)")
    count = w.size if n is None else n
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 0:
        raise InvalidParameterError(f"n {n!r} is not a whole number >= 0")
    s = _seed(seed)
    return _core.resample_indices(w, int(count), method, 0 if s is None else s).astype(np.int64)
