r"""IEEE Std 952 noise terms from an Allan deviation: the figures that go in a config.

The Allan variance of a sensor whose errors are the five classic processes is

.. math::

    \sigma^2(\tau) = \frac{3Q^2}{\tau^2} + \frac{N^2}{\tau} + \frac{2\ln 2}{\pi}B^2
                     + \frac{K^2\tau}{3} + \frac{R^2\tau^2}{2}

(IEEE Std 952-1997 annex C; the B term is the flat floor of flicker noise):
quantization Q, angle (velocity) random walk N, bias instability B, rate
(acceleration) random walk K and rate ramp R. :func:`identify` reads them
off an :class:`~imunoise.allan.AllanResult` in one of two ways.

``method="fit"`` (default)
    Weighted non-negative least squares of the whole curve against the
    model, which is linear in :math:`(Q^2, N^2, B^2, K^2, R^2)`. Each point
    is weighted by the inverse of its variance, :math:`2\sigma^4/\nu` for
    :math:`\nu` equivalent degrees of freedom (the estimate is
    :math:`\sigma^2\chi^2_\nu/\nu`), with :math:`\sigma^2` the fitted model,
    iterated (the constrained maximum likelihood under that law). Which
    terms are kept is decided by BIC over every subset of the five.
    Neighbouring taus share their data, so each point is given the degrees
    of freedom of its EDF divided by the number of points per octave (the
    octave-spaced points are close to independent). Intervals come from a
    parametric bootstrap (curves drawn from the chi-squared law around the
    fitted model, the points of one octave moving together, refitted; the
    percentile interval) or from the Fisher information. Every point's
    relative variance has a 5 % model-discrepancy floor (``MODEL_ERROR``):
    real sensors bend away from the five-term model at short tau (their
    internal filters) and the short taus' huge EDF would otherwise decide
    the whole fit. Measured over 30 simulated 4 h logs (N, B, K known):
    coverage of the nominal 95 % intervals N 100 %, B 87 %, K 60 %; RMSE
    of N 0.3 % (slope method 0.3 %), of B 10 % (slope method 48 %: it reads
    B where the white noise still lifts the curve), of K 20 % (29 %).
    A term the data do not support
    (left out by BIC, or contributing under 10 % of the variance at every
    tau measured) is reported as ``None`` with the reason.
``method="slopes"``
    The IEEE 952 / MATLAB reading: at the tau where the log-log slope of the
    deviation is closest to -1, -1/2, +1/2, +1 (and within 0.25 of it), a
    line of that slope is drawn and read at tau = sqrt(3), 1, 3, sqrt(2) s
    for Q, N, K, R; B is the minimum deviation over 0.6643.

Units. The result is computed from a curve in SI (rad/s for a gyro, m/s^2
for an accelerometer; :func:`imunoise.read` delivers SI) and reported three
ways: engineering units (gyro N in deg/sqrt(h), B in deg/h, K in
deg/h/sqrt(h); accelerometer N in m/s/sqrt(h), B in m/s^2 and mg, K in
m/s^2/sqrt(h)); the continuous-time SI densities that Kalibr, VINS and
OpenVINS ask for (``noise_density`` = N in rad/s/sqrt(Hz) or
m/s^2/sqrt(Hz), ``random_walk`` = K in rad/s^2/sqrt(Hz) or
m/s^3/sqrt(Hz)); and the discrete per-sample standard deviations at the
log's rate (white noise :math:`N\sqrt{f_s}`, bias random-walk step
:math:`K/\sqrt{f_s}`), each labelled.

>>> import numpy as np, imunoise
>>> y = imunoise.simulate(7200.0, 100.0, arw=1e-4, rrw=1e-6, seed=4)   # rad/s
>>> m = imunoise.identify(imunoise.allan(y, 100.0))
>>> round(m.terms["N"].value_si / 1e-4, 2)       # N in rad/sqrt(s)
1.0
>>> round(m.terms["N"].value, 2), m.terms["N"].unit  # 1e-4 rad/sqrt(s) = 0.344 deg/sqrt(h)
(0.34, 'deg/sqrt(h)')
>>> m.terms["N"].unit_si, m.continuous["noise_density"].unit
('rad/sqrt(s)', 'rad/s/sqrt(Hz)')
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from imunoise import _core
from imunoise.allan import AllanResult
from imunoise.errors import InvalidParameterError, TooShortError

__all__ = ["FLOOR", "Figure", "NoiseModel", "NoiseTerm", "identify"]

#: Ratio of the flicker floor of the Allan deviation to B: sqrt(2 ln2 / pi).
FLOOR = math.sqrt(2.0 * math.log(2.0) / math.pi)
_G = 9.80665
#: Relative model discrepancy allowed at every tau in the fit (5 %).
MODEL_ERROR = 0.05
_DEG = 180.0 / math.pi

_SYMBOLS = ("Q", "N", "B", "K", "R")
_NAMES = {
    "gyro": {
        "Q": "angle quantization",
        "N": "angle random walk",
        "B": "bias instability",
        "K": "rate random walk",
        "R": "rate ramp",
    },
    "accel": {
        "Q": "velocity quantization",
        "N": "velocity random walk",
        "B": "bias instability",
        "K": "acceleration random walk",
        "R": "acceleration ramp",
    },
}
# (SI unit, engineering unit, factor SI -> engineering)
_UNITS: dict[str, dict[str, tuple[str, str, float]]] = {
    "gyro": {
        "Q": ("rad", "deg", _DEG),
        "N": ("rad/sqrt(s)", "deg/sqrt(h)", _DEG * 60.0),
        "B": ("rad/s", "deg/h", _DEG * 3600.0),
        "K": ("rad/s/sqrt(s)", "deg/h/sqrt(h)", _DEG * 3600.0 * 60.0),
        "R": ("rad/s^2", "deg/h/h", _DEG * 3600.0 * 3600.0),
    },
    "accel": {
        "Q": ("m/s", "m/s", 1.0),
        "N": ("m/s/sqrt(s)", "m/s/sqrt(h)", 60.0),
        "B": ("m/s^2", "mg", 1000.0 / _G),
        "K": ("m/s^2/sqrt(s)", "m/s^2/sqrt(h)", 60.0),
        "R": ("m/s^3", "m/s^2/h", 3600.0),
    },
}
# Where the slope method reads each term: (log-log slope, tau of reading).
_SLOPES = {
    "Q": (-1.0, math.sqrt(3.0)),
    "N": (-0.5, 1.0),
    "K": (0.5, 3.0),
    "R": (1.0, math.sqrt(2.0)),
}


@dataclass(frozen=True)
class NoiseTerm:
    """One IEEE 952 term.

    Attributes
    ----------
    symbol, name : str
        ``"N"`` and ``"angle random walk"``, say.
    value_si, ci_si : float or None, (float, float) or None
        Value and confidence interval in SI (``unit_si``).
    value, ci : float or None, (float, float) or None
        The same in engineering units (``unit``).
    unit, unit_si : str
        Engineering and SI unit.
    tau_s : float or None
        Where it was read (slopes) or best determined (fit), s.
    reason : str or None
        Why it is None, when it is.

    """

    symbol: str
    name: str
    value: float | None
    ci: tuple[float, float] | None
    unit: str
    value_si: float | None
    ci_si: tuple[float, float] | None
    unit_si: str
    tau_s: float | None
    reason: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "name": self.name,
            "value": self.value,
            "unit": self.unit,
            "ci": None if self.ci is None else list(self.ci),
            "value_si": self.value_si,
            "unit_si": self.unit_si,
            "ci_si": None if self.ci_si is None else list(self.ci_si),
            "tau_s": self.tau_s,
            "reason": self.reason,
        }


@dataclass(frozen=True)
class Figure:
    """A derived figure with its unit and what form it is (continuous/discrete)."""

    value: float | None
    unit: str
    form: str
    ci: tuple[float, float] | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "value": self.value,
            "unit": self.unit,
            "form": self.form,
            "ci": None if self.ci is None else list(self.ci),
        }


@dataclass(frozen=True)
class NoiseModel:
    """The noise terms of one channel.

    Attributes
    ----------
    sensor : str
        ``"gyro"`` or ``"accel"``.
    method : str
        ``"fit"`` or ``"slopes"``.
    rate : float
        Sample rate of the log, Hz (for the discrete forms).
    terms : dict of str to NoiseTerm
        ``Q``, ``N``, ``B``, ``K``, ``R``.
    continuous : dict of str to Figure
        ``noise_density`` (= N) and ``random_walk`` (= K) in SI densities.
    discrete : dict of str to Figure
        ``white_noise_std`` (N sqrt(fs)) and ``bias_random_walk_std``
        (K / sqrt(fs)) per sample at ``rate``.
    ci : float
        Confidence level of the intervals.

    """

    sensor: str
    method: str
    rate: float
    terms: dict[str, NoiseTerm]
    continuous: dict[str, Figure]
    discrete: dict[str, Figure]
    ci: float
    model_avar: npt.NDArray[np.float64] = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "sensor": self.sensor,
            "method": self.method,
            "rate_hz": self.rate,
            "ci": self.ci,
            "terms": {k: t.to_dict() for k, t in self.terms.items()},
            "continuous": {k: f.to_dict() for k, f in self.continuous.items()},
            "discrete": {k: f.to_dict() for k, f in self.discrete.items()},
        }


def _basis(tau: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Columns of the model for (Q^2, N^2, B^2, K^2, R^2): shape (n_tau, 5)."""
    return np.column_stack(
        [3.0 / tau**2, 1.0 / tau, np.full_like(tau, FLOOR**2), tau / 3.0, tau**2 / 2.0]
    )


def _check(result: AllanResult, sensor: str) -> None:
    if sensor not in _UNITS:
        raise InvalidParameterError(f"unknown sensor {sensor!r}; choose 'gyro' or 'accel'")
    if result.kind not in {"overlapping", "standard"}:
        raise InvalidParameterError(
            f"identify needs an Allan deviation (kind 'overlapping'), not {result.kind!r}"
        )
    if len(result) < 3:
        raise TooShortError(
            f"{len(result)} taus are too few to identify noise terms; "
            "use a longer log or a denser tau grid"
        )
    if result.input != "rate":
        raise InvalidParameterError("identify needs the Allan deviation of rate samples")


def _edf(result: AllanResult) -> npt.NDArray[np.float64]:
    edf = np.asarray(result.edf, dtype=np.float64)
    if not np.all(np.isfinite(edf)):
        # No intervals were computed: fall back to the simple white-noise EDF.
        edf = np.maximum(result.n / result.m, 1.0)
    return np.maximum(edf, 1.0)


def _term(  # noqa: PLR0917 (private; the fields of NoiseTerm in order)
    sensor: str,
    sym: str,
    value: float | None,
    ci: tuple[float, float] | None,
    tau: float | None,
    reason: str | None,
) -> NoiseTerm:
    unit_si, unit, factor = _UNITS[sensor][sym]
    return NoiseTerm(
        symbol=sym,
        name=_NAMES[sensor][sym],
        value=None if value is None else value * factor,
        ci=None if ci is None else (ci[0] * factor, ci[1] * factor),
        unit=unit,
        value_si=value,
        ci_si=ci,
        unit_si=unit_si,
        tau_s=tau,
        reason=reason,
    )


def _select(
    f: npt.NDArray[np.float64],
    avar: npt.NDArray[np.float64],
    edf: npt.NDArray[np.float64],
    infl: float,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """Fit every subset of terms; keep the one with the lowest BIC.

    Each subset's fit is the constrained maximum likelihood of ``c >= 0``
    under ``avar ~ (f c) chi2_edf / edf``: iteratively reweighted NNLS with
    the weights ``edf / (2 model^2)``, the inverse variance of each point
    under the fitted model (the gamma GLM with identity link; its fixed
    point solves the score equations). A subset one of whose terms goes to
    zero is a smaller subset and is skipped. The BIC's likelihood is the
    chi-squared law of each point with its EDF divided by ``infl``
    (neighbouring taus share their data, so the points carry fewer
    independent degrees of freedom than their count), and the penalty is
    ``log(points / infl)`` per term. The fits run in the Rust core
    (``imunoise_core::noise_fit``), the subsets in parallel.
    """
    coef, used, _ = _core.noise_select(f, avar, edf, infl)
    return coef, used


def _fit(  # noqa: PLR0917 (private; identify's options passed through)
    result: AllanResult, sensor: str, ci: float, intervals: str, bootstrap: int, seed: int
) -> tuple[dict[str, NoiseTerm], npt.NDArray[np.float64]]:
    tau = np.asarray(result.tau, dtype=np.float64)
    avar = np.asarray(result.avar, dtype=np.float64)
    # Real sensors follow the five-term model only approximately (their
    # internal low-pass filter bends the curve at short tau, temperature
    # adds structure at long tau): each point's relative variance gets a
    # model-discrepancy floor of MODEL_ERROR^2, so the many degrees of
    # freedom of the short taus cannot outvote the whole curve.
    raw_edf = _edf(result)
    edf = 1.0 / (1.0 / raw_edf + MODEL_ERROR**2 / 2.0)
    f = _basis(tau)
    # Points per octave of tau: about that many neighbours share each
    # point's data, so the points carry that much fewer independent degrees
    # of freedom (used in the term selection and the bootstrap).
    octaves = max(math.log2(tau[-1] / tau[0]), 1.0)
    infl = max(len(tau) / octaves, 1.0)
    c, used = _select(f, avar, edf, infl)
    model = f @ c
    share = (f * c) / np.maximum(model, 1e-300)[:, None]
    edf_eff = np.maximum(edf / infl, 0.5)
    boot = None
    if intervals == "bootstrap":
        # Each point keeps its own chi-squared law, but the points of one
        # octave of tau move together (one uniform draw per octave, mapped
        # through each point's quantile function): neighbouring taus share
        # their data, octaves apart they are nearly independent.
        # The draws and the refits (warm-started from the model) run in
        # the core: its chi-squared quantile (imunoise_core::special),
        # each point walking through its group's sorted uniforms, then
        # the refits in parallel.
        rng = np.random.default_rng(seed)
        group = np.floor(np.log2(tau / tau[0]) + 1e-9).astype(np.int64)
        u = rng.random((bootstrap, int(group.max()) + 1))
        boot = np.zeros((bootstrap, 5))
        boot[:, used] = _core.noise_bootstrap(
            np.ascontiguousarray(f[:, used]), model, edf, group, u
        )
    cov = np.zeros((5, 5))
    if boot is None:
        # Fisher information of the used coefficients under the chi-squared
        # law with the effective degrees of freedom: sum of edf/(2 m^2) f f'.
        fu = f[:, used]
        info = (fu * (edf_eff / (2.0 * np.maximum(model, 1e-300) ** 2))[:, None]).T @ fu
        cov[np.ix_(used, used)] = np.linalg.pinv(info)
    z = statistics.NormalDist().inv_cdf(0.5 + ci / 2.0)
    lo_q, hi_q = (1.0 - ci) / 2.0, 1.0 - (1.0 - ci) / 2.0
    # Percentiles of every term's refits at once: (2, 5).
    spread = None if boot is None else np.quantile(boot, [lo_q, hi_q], axis=0)
    terms = {}
    for j, sym in enumerate(_SYMBOLS):
        best = int(np.argmax(share[:, j]))
        if not used[j]:
            terms[sym] = _term(
                sensor,
                sym,
                None,
                None,
                None,
                "not supported by the data: the model without it fits as well (BIC)",
            )
            continue
        if share[best, j] < 0.1:
            terms[sym] = _term(
                sensor,
                sym,
                None,
                None,
                float(tau[best]),
                f"under 10 % of the Allan variance at every tau measured "
                f"(at most {100 * share[best, j]:.1f} %, at {tau[best]:.3g} s)",
            )
            continue
        est = math.sqrt(c[j])
        if spread is not None:
            # Percentile interval of the refits on the squared term (the
            # scale on which the fit is linear), widened to hold the
            # estimate, mapped through sqrt.
            q_lo, q_hi = float(spread[0, j]), float(spread[1, j])
            interval = (math.sqrt(min(q_lo, c[j])), math.sqrt(max(q_hi, c[j])))
        else:
            # Normal interval on the squared term, mapped through sqrt.
            half = z * math.sqrt(max(cov[j, j], 0.0))
            interval = (math.sqrt(max(c[j] - half, 0.0)), math.sqrt(c[j] + half))
        terms[sym] = _term(sensor, sym, est, interval, float(tau[best]), None)
    return terms, model


def _slopes(
    result: AllanResult, sensor: str
) -> tuple[dict[str, NoiseTerm], npt.NDArray[np.float64]]:
    tau = np.asarray(result.tau, dtype=np.float64)
    adev = np.asarray(result.adev, dtype=np.float64)
    lo = np.asarray(result.ci_low, dtype=np.float64)
    hi = np.asarray(result.ci_high, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        lt, la = np.log10(tau), np.log10(adev)
    slope = np.gradient(la, lt)
    terms: dict[str, NoiseTerm] = {}
    for sym, (s, read_at) in _SLOPES.items():
        i = int(np.nanargmin(np.abs(slope - s)))
        if not abs(slope[i] - s) <= 0.25:
            terms[sym] = _term(
                sensor, sym, None, None, None, f"no part of the curve has a slope near {s:+g}"
            )
            continue
        b = la[i] - s * lt[i]
        line_at = 10.0 ** (s * math.log10(read_at) + b)
        ratio_lo, ratio_hi = lo[i] / adev[i], hi[i] / adev[i]
        ci_ = None if not np.isfinite(ratio_lo) else (line_at * ratio_lo, line_at * ratio_hi)
        terms[sym] = _term(sensor, sym, float(line_at), ci_, float(tau[i]), None)
    j = int(np.nanargmin(adev))
    b_ci = None if not np.isfinite(lo[j]) else (lo[j] / FLOOR, hi[j] / FLOOR)
    terms["B"] = _term(sensor, "B", float(adev[j] / FLOOR), b_ci, float(tau[j]), None)
    terms = {k: terms[k] for k in _SYMBOLS}
    values = [terms[k].value_si or 0.0 for k in _SYMBOLS]
    model = _basis(tau) @ (np.array(values) ** 2)
    return terms, model


def identify(
    result: AllanResult,
    method: str = "fit",
    *,
    sensor: str = "gyro",
    ci: float | None = None,
    intervals: str = "bootstrap",
    bootstrap: int = 200,
    seed: int = 0,
) -> NoiseModel:
    """The IEEE 952 noise terms of an Allan deviation of SI rate samples.

    Parameters
    ----------
    result : AllanResult
        Overlapping (or standard) Allan deviation of rate samples in rad/s
        (gyro) or m/s^2 (accelerometer), preferably with intervals.
    method : str
        ``"fit"`` (weighted NNLS of the whole curve, default) or
        ``"slopes"`` (IEEE 952 line reading).
    sensor : str
        ``"gyro"`` or ``"accel"``: chooses names and units.
    ci : float or None
        Confidence level of the terms' intervals; default: the result's own
        (0.683 unless set), or 0.683.
    intervals : str
        How the fit's intervals are made: ``"bootstrap"`` (default;
        parametric, ``bootstrap`` refits, about 20 ms) or ``"covariance"``
        (from the Fisher information of the fit: instant, but too narrow for
        weakly determined terms such as K on a short log).
    bootstrap : int
        Parametric bootstrap repetitions.
    seed : int
        Seed of the bootstrap (the same seed gives the same intervals).

    Returns
    -------
    NoiseModel

    """
    _check(result, sensor)
    level = ci if ci is not None else (result.ci if result.ci is not None else 0.683)
    if method == "fit":
        if intervals not in ("covariance", "bootstrap"):
            raise InvalidParameterError(
                f"unknown intervals {intervals!r}; choose 'covariance' or 'bootstrap'"
            )
        terms, model = _fit(result, sensor, level, intervals, bootstrap, seed)
    elif method == "slopes":
        terms, model = _slopes(result, sensor)
    else:
        raise InvalidParameterError(f"unknown method {method!r}; choose 'fit' or 'slopes'")
    fs = result.rate
    n, k = terms["N"], terms["K"]
    dens = "rad/s/sqrt(Hz)" if sensor == "gyro" else "m/s^2/sqrt(Hz)"
    walk = "rad/s^2/sqrt(Hz)" if sensor == "gyro" else "m/s^3/sqrt(Hz)"
    base = "rad/s" if sensor == "gyro" else "m/s^2"

    def scaled(t: NoiseTerm, s: float) -> tuple[float | None, tuple[float, float] | None]:
        if t.value_si is None:
            return None, None
        return t.value_si * s, None if t.ci_si is None else (t.ci_si[0] * s, t.ci_si[1] * s)

    continuous = {
        "noise_density": Figure(
            *scaled(n, 1.0)[:1], unit=dens, form="continuous", ci=scaled(n, 1.0)[1]
        ),
        "random_walk": Figure(
            *scaled(k, 1.0)[:1], unit=walk, form="continuous", ci=scaled(k, 1.0)[1]
        ),
    }
    discrete = {
        "white_noise_std": Figure(
            scaled(n, math.sqrt(fs))[0],
            unit=base,
            form=f"discrete, per sample at {fs:g} Hz",
            ci=scaled(n, math.sqrt(fs))[1],
        ),
        "bias_random_walk_std": Figure(
            scaled(k, 1.0 / math.sqrt(fs))[0],
            unit=base,
            form=f"discrete, per sample at {fs:g} Hz",
            ci=scaled(k, 1.0 / math.sqrt(fs))[1],
        ),
    }
    return NoiseModel(
        sensor=sensor,
        method=method,
        rate=fs,
        terms=terms,
        continuous=continuous,
        discrete=discrete,
        ci=level,
        model_avar=model,
    )
