r"""The study's experiments (Hu 2019), reproduced and examined.

Experiment 1, artificial (the study's Figs. 5-7). The AR(1) state
:math:`x_n = 0.174\,x_{n-1} + w_n` observed as :math:`z_n = x_n + v_n`,
:math:`w, v \sim \mathcal N(0, 1)` (Q = R = 1), 100 points; the Kalman
filter and the study's bootstrap particle filter (resampling every step)
estimate :math:`x`. :func:`artificial` repeats it over ``runs``
independent seeds (a new truth and new noise each) and reports the RMSE
of each filter against the truth: the mean over runs with its 95 %
interval (mean :math:`\pm 1.96\,s/\sqrt{runs}`), the paired difference
PF - KF with its interval, and a particle-count sweep of the PF's RMSE and
of its rms distance from the Kalman mean (which falls as
:math:`N^{-1/2}`: on this model the Kalman filter is the exact posterior
mean, and the particle filter converges to it).

Experiment 2, static gyro (Figs. 8-9, Table I). :func:`static` runs
:func:`imunoise.compare.compare_channel` on a static gyro: by default the
built-in simulated gyro whose raw terms are the study's raw row
(:func:`imunoise.study_gyro`: ARW 1.426 deg/sqrt(h), bias instability
16.726 deg/h, 100 Hz, 0.5 h), and sets the study's published numbers
(:data:`PUBLISHED`) beside ours, with the DC gains and gain-normalised
terms that say how much of each "reduction" is the output scaled down.

>>> from imunoise.paper import artificial
>>> a = artificial(runs=20, particles=200, sweep=(), seed=1)
>>> a.runs, bool(a.kf_rmse < 1.0), bool(abs(a.pf_rmse - a.kf_rmse) < 0.05)
(20, True, True)
"""

from __future__ import annotations

import math
import platform
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.signal import lfilter

from imunoise import _core
from imunoise.compare import FILTERS, ChannelComparison, compare_channel
from imunoise.errors import InvalidParameterError
from imunoise.filters import FilterResult, KalmanFilter, ParticleFilter
from imunoise.simulate import study_gyro
from imunoise.statespace import StateSpace

__all__ = [
    "PHI",
    "PUBLISHED",
    "Artificial",
    "SweepPoint",
    "artificial",
    "static",
    "versions",
]

Array = npt.NDArray[np.float64]

#: The study's AR(1) coefficient.
PHI = 0.174
#: Table I of Hu (2019): ARW N (deg/sqrt(h)) and bias instability B (deg/h).
PUBLISHED: dict[str, dict[str, float]] = {
    "raw": {"N": 1.426, "B": 16.726},
    "kf": {"N": 0.353, "B": 4.138},
    "pf": {"N": 0.121, "B": 0.744},
}


def _mean_ci(v: Array) -> tuple[float, tuple[float, float]]:
    m = float(np.mean(v))
    h = 1.96 * float(np.std(v, ddof=1)) / math.sqrt(v.size) if v.size > 1 else math.inf
    return m, (m - h, m + h)


@dataclass(frozen=True)
class SweepPoint:
    """The particle filter at one particle count, over the Monte Carlo runs.

    ``pf_rmse``: mean RMSE against the truth with its 95 % interval;
    ``distance_to_kf``: mean rms distance of the PF mean from the Kalman
    mean, with its 95 % interval.
    """

    particles: int
    pf_rmse: float
    pf_rmse_ci: tuple[float, float]
    distance_to_kf: float
    distance_to_kf_ci: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "particles": self.particles,
            "pf_rmse": self.pf_rmse,
            "pf_rmse_ci": list(self.pf_rmse_ci),
            "distance_to_kf": self.distance_to_kf,
            "distance_to_kf_ci": list(self.distance_to_kf_ci),
        }


@dataclass(frozen=True)
class Artificial:
    """Experiment 1 over the Monte Carlo runs (RMSE in the unit of the state, Q = R = 1).

    ``first`` holds run 0's ``truth``, ``z``, ``kf`` and ``pf`` (n,) for the plots.
    """

    runs: int
    steps: int
    particles: int
    measurement_std: float
    kf_rmse: float
    kf_rmse_ci: tuple[float, float]
    pf_rmse: float
    pf_rmse_ci: tuple[float, float]
    difference: float
    difference_ci: tuple[float, float]
    sweep: tuple[SweepPoint, ...]
    seed: int
    first: dict[str, Array] = field(repr=False)

    @property
    def differ(self) -> bool:
        """Whether PF and KF RMSE differ beyond the Monte Carlo spread (95 %)."""
        lo, hi = self.difference_ci
        return not lo <= 0.0 <= hi

    def to_dict(self) -> dict[str, Any]:
        """The ``artificial`` entry of ``paper.json``."""
        return {
            "runs": self.runs,
            "steps": self.steps,
            "particles": self.particles,
            "measurement_std": self.measurement_std,
            "kf_rmse": self.kf_rmse,
            "pf_rmse": self.pf_rmse,
            "kf_rmse_ci": list(self.kf_rmse_ci),
            "pf_rmse_ci": list(self.pf_rmse_ci),
            "pf_minus_kf_rmse": self.difference,
            "pf_minus_kf_rmse_ci": list(self.difference_ci),
            "differ_beyond_spread": self.differ,
            "sweep": [s.to_dict() for s in self.sweep],
            "seed": self.seed,
        }


def _x(r: Any) -> Array:
    rs = (r,) if isinstance(r, FilterResult) else r
    return np.column_stack([np.asarray(q.x[:, 0]) for q in rs])


def artificial(
    *,
    runs: int = 200,
    steps: int = 100,
    particles: int = 1000,
    sweep: Sequence[int] = (10, 30, 100, 300, 1000, 3000),
    q: float = 1.0,
    r: float = 1.0,
    seed: int = 0,
) -> Artificial:
    r"""Experiment 1: KF and PF on ``runs`` independent AR(1)-in-noise series of ``steps``.

    Run ``j`` draws its truth and noise from ``numpy.random.default_rng([seed, j])``
    (:math:`x_0 \sim \mathcal N(0, q/(1 - \phi^2))`, stationary) and its
    particle filter from stream ``(seed, j)`` of the Rust core.
    """
    if runs < 2 or steps < 2:
        raise InvalidParameterError(f"runs {runs} and steps {steps} must both be >= 2")
    x = np.empty((steps, runs))
    z = np.empty((steps, runs))
    for j in range(runs):
        rng = np.random.default_rng([seed, j])
        w = math.sqrt(q) * rng.standard_normal(steps)
        x0 = math.sqrt(q / (1.0 - PHI**2)) * rng.standard_normal()
        x[:, j] = lfilter([1.0], [1.0, -PHI], w, zi=[PHI * x0])[0]
        z[:, j] = x[:, j] + math.sqrt(r) * rng.standard_normal(steps)
    model = StateSpace.ar([PHI], q=q, r=r, P0=q / (1.0 - PHI**2))
    kf = _x(KalmanFilter(model).filter(z))

    def pf_run(n: int) -> Array:
        return _x(ParticleFilter(model, particles=n, ess_threshold=1.0, seed=seed).filter(z))

    def rmse(e: Array) -> Array:
        return np.asarray(np.sqrt(np.mean(e**2, axis=0)), dtype=np.float64)

    pf = pf_run(particles)
    kf_r, pf_r = rmse(kf - x), rmse(pf - x)
    km, kci = _mean_ci(kf_r)
    pm, pci = _mean_ci(pf_r)
    dm, dci = _mean_ci(pf_r - kf_r)
    points = []
    for n in sweep:
        y = pf_run(int(n))
        m1, c1 = _mean_ci(rmse(y - x))
        m2, c2 = _mean_ci(rmse(y - kf))
        points.append(SweepPoint(int(n), m1, c1, m2, c2))
    return Artificial(
        runs=runs,
        steps=steps,
        particles=particles,
        measurement_std=math.sqrt(r),
        kf_rmse=km,
        kf_rmse_ci=kci,
        pf_rmse=pm,
        pf_rmse_ci=pci,
        difference=dm,
        difference_ci=dci,
        sweep=tuple(points),
        seed=seed,
        first={"truth": x[:, 0], "z": z[:, 0], "kf": kf[:, 0], "pf": pf[:, 0]},
    )


def static(
    data: Array | None = None,
    rate: float = 100.0,
    *,
    name: str = "gz",
    filters: Sequence[str] = FILTERS,
    particles: int = 1000,
    seed: int = 0,
    model: str = "study",
) -> ChannelComparison:
    """Experiment 2 on one static gyro channel in rad/s (default: the study's simulated gyro).

    The default gyro is ``np.deg2rad(imunoise.study_gyro(seed))``.
    """
    x = np.deg2rad(study_gyro(seed=seed)) if data is None else np.asarray(data, dtype=np.float64)
    return compare_channel(
        x, rate, name=name, filters=filters, model=model, particles=particles, seed=seed
    )


def versions() -> dict[str, str]:
    """Versions of imunoise, Python, numpy and scipy used by a run."""
    import scipy  # noqa: PLC0415

    return {
        "imunoise": _core.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }
