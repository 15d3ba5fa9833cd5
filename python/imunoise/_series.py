"""Checks shared by preprocess, diagnostics and timeseries: one clean 1-D series.

>>> import numpy as np
>>> from imunoise._series import series
>>> series([1.0, 2.0, 4.0], "x", min_length=3).dtype
dtype('float64')
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from imunoise.errors import (
    ConstantSeriesError,
    InvalidParameterError,
    NonFiniteError,
    ShapeError,
    TooShortError,
)

__all__ = ["Vector", "positive_rate", "series"]

Vector = npt.NDArray[np.float64]


def series(
    x: npt.ArrayLike,
    what: str,
    *,
    min_length: int = 2,
    allow_constant: bool = False,
) -> Vector:
    """``x`` as a finite 1-D float64 array, or a clear error.

    Parameters
    ----------
    x : (n,) array_like
        The samples.
    what : str
        What is being done, for the message (``"the AR fit"``).
    min_length : int
        Fewest samples the operation needs.
    allow_constant : bool
        Accept a series that never changes (zero spread).

    """
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1:
        raise ShapeError(
            f"{what} takes one channel, a 1-D array; got shape {a.shape} (pass one column)"
        )
    if a.size < min_length:
        raise TooShortError(f"{what} needs at least {min_length} samples; the series has {a.size}")
    bad = ~np.isfinite(a)
    if bad.any():
        i = int(np.argmax(bad))
        kind = "NaN" if np.isnan(a[i]) else "infinite"
        raise NonFiniteError(
            f"sample {i} is {kind}: {what} needs finite samples; "
            "drop or interpolate non-finite samples first"
        )
    if not allow_constant and float(np.ptp(a)) == 0.0:
        raise ConstantSeriesError(
            f"{what}: the series is constant (every sample is {a[0]:g}); "
            "there is no variation to analyse: check the channel and the units"
        )
    return a


def positive_rate(rate: float) -> float:
    """``rate`` (Hz) as a positive finite float, or :class:`InvalidParameterError`."""
    r = float(rate)
    if not np.isfinite(r) or r <= 0.0:
        raise InvalidParameterError(f"rate {rate!r} Hz is not a positive finite number")
    return r
