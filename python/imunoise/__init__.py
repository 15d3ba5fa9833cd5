"""imunoise: characterise and reduce the random errors of MEMS gyros and accelerometers.

The public API:

* :func:`allan` and :class:`AllanResult`: the Allan family of deviations,
  with confidence intervals, computed in the Rust core.
* :func:`simulate`: synthetic sensors with known noise terms (Rust core).
* :class:`StateSpace`: the linear Gaussian model the filters take.
* :mod:`imunoise.preprocess`, :mod:`imunoise.diagnostics`,
  :mod:`imunoise.timeseries`: the study's identification steps (outliers,
  bias, trend, periodicity; stationarity, normality, whiteness; ACF/PACF,
  AR/ARMA fits and the state space built from them).
* :func:`read` and :class:`Recording`: any IMU log (CSV, NumPy, MATLAB,
  Parquet, ROS bags, PX4 ULog, R) as time, SI samples and a timing report.
* :class:`KalmanFilter`, :class:`AdaptiveKalmanFilter`,
  :class:`ParticleFilter` and their :class:`FilterResult`
  (:mod:`imunoise.filters`), run in the Rust core.
* :mod:`imunoise.errors`: the exceptions, all subclasses of
  :class:`ImunoiseError`.

>>> import imunoise
>>> r = imunoise.allan(imunoise.simulate(100.0, 100.0, arw=0.01, seed=0), 100.0)
>>> r.kind, float(r.tau[0]), r.adev.shape == r.tau.shape
('overlapping', 0.01, True)
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from imunoise._core import __version__
from imunoise.allan import KINDS, NOISE_TYPES, AllanResult, allan
from imunoise.errors import (
    ImunoiseError,
    InputError,
    InvalidParameterError,
    NonFiniteError,
    ShapeError,
    TooShortError,
)
from imunoise.filters import (
    AdaptiveKalmanFilter,
    FilterResult,
    KalmanFilter,
    ParticleFilter,
)
from imunoise.io import read
from imunoise.noise import NoiseModel, NoiseTerm, identify
from imunoise.recording import Channel, Recording
from imunoise.simulate import simulate, study_gyro
from imunoise.statespace import StateSpace
from imunoise.stream import allan_stream

if TYPE_CHECKING:
    from imunoise import diagnostics, preprocess, timeseries

#: The study's identification steps, imported when first used: they bring
#: in scipy.stats and scipy.signal (most of a second), which the readers,
#: the Allan deviation and the noise fit do not need.
_LAZY = ("diagnostics", "preprocess", "timeseries")


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return importlib.import_module(f"imunoise.{name}")
    raise AttributeError(f"module 'imunoise' has no attribute {name!r}")


__all__ = [
    "KINDS",
    "NOISE_TYPES",
    "AdaptiveKalmanFilter",
    "AllanResult",
    "Channel",
    "FilterResult",
    "ImunoiseError",
    "InputError",
    "InvalidParameterError",
    "KalmanFilter",
    "NoiseModel",
    "NoiseTerm",
    "NonFiniteError",
    "ParticleFilter",
    "Recording",
    "ShapeError",
    "StateSpace",
    "TooShortError",
    "__version__",
    "allan",
    "allan_stream",
    "diagnostics",
    "identify",
    "preprocess",
    "read",
    "simulate",
    "study_gyro",
    "timeseries",
]
