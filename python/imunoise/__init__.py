"""imunoise: characterise and reduce the random errors of MEMS gyros and accelerometers.

The public API:

* :func:`allan` and :class:`AllanResult`: the Allan family of deviations,
  with confidence intervals, computed in the Rust core.
* :mod:`imunoise.simulate`: synthetic gyros with known noise terms.
* :class:`StateSpace`: the linear Gaussian model the filters take.
* :class:`KalmanFilter`, :class:`AdaptiveKalmanFilter`,
  :class:`ParticleFilter` and their :class:`FilterResult`
  (:mod:`imunoise.filters`), run in the Rust core.
* :mod:`imunoise.errors`: the exceptions, all subclasses of
  :class:`ImunoiseError`.

>>> import imunoise
>>> r = imunoise.allan(imunoise.simulate.gyro(100.0, 100.0, arw=0.01, seed=0), 100.0)
>>> r.kind, float(r.tau[0]), r.adev.shape == r.tau.shape
('overlapping', 0.01, True)
"""

from __future__ import annotations

from imunoise import simulate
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
from imunoise.statespace import StateSpace

__all__ = [
    "KINDS",
    "NOISE_TYPES",
    "AdaptiveKalmanFilter",
    "AllanResult",
    "FilterResult",
    "ImunoiseError",
    "InputError",
    "InvalidParameterError",
    "KalmanFilter",
    "NonFiniteError",
    "ParticleFilter",
    "ShapeError",
    "StateSpace",
    "TooShortError",
    "__version__",
    "allan",
    "simulate",
]
