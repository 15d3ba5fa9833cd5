"""Units of IMU samples: parse a unit's name, convert to SI, guess when none is given.

Inside imunoise every gyro sample is in rad/s and every accelerometer sample
in m/s^2. A log says (or its user declares) the unit it was written in; this
module turns that name into a factor ``f`` so that ``si = f * value``:

========================  ===============================  ============
name (aliases)            factor to SI                     kind
========================  ===============================  ============
rad/s (rps)               1                                gyro
deg/s (dps, °/s)          pi / 180                         gyro
deg/h (dph, °/h)          pi / 180 / 3600                  gyro
rad/h                     1 / 3600                         gyro
mdps (mdeg/s)             pi / 180 / 1000                  gyro
m/s^2 (m/s2, mps2)        1                                accel
g                         9.80665 (standard gravity)       accel
mg                        9.80665e-3                       accel
ug (µg)                   9.80665e-6                       accel
counts:0.05deg/s          0.05 * pi / 180                  gyro
counts:1/2048g            9.80665 / 2048                   accel
========================  ===============================  ============

``counts:SCALE UNIT`` declares raw integer counts (LSBs) and the size of one
count; ``SCALE`` may be a number or a fraction ``a/b``.

>>> from imunoise.units import parse_unit
>>> u = parse_unit("counts:0.05deg/s")
>>> u.kind, u.name, round(u.factor, 12)
('gyro', 'counts:0.05deg/s', 0.000872664626)
>>> parse_unit("g").factor
9.80665

Without a declared unit, :func:`guess_unit` picks the likeliest from the
magnitudes (a static accelerometer reads about 1 g; gyro samples rarely
exceed 0.5 rad/s but often exceed it in deg/s) and says why.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from imunoise.errors import InvalidParameterError

__all__ = ["KINDS", "STANDARD_GRAVITY", "Kind", "Unit", "guess_unit", "parse_unit", "si_unit"]

STANDARD_GRAVITY = 9.80665
"""m/s^2 in one g (the conventional value, CGPM 1901)."""

Kind = Literal["gyro", "accel", "other"]
KINDS: tuple[Kind, ...] = ("gyro", "accel", "other")

_DEG = math.pi / 180.0

# canonical name -> (kind, factor to SI)
_UNITS: dict[str, tuple[Kind, float]] = {
    "rad/s": ("gyro", 1.0),
    "deg/s": ("gyro", _DEG),
    "deg/h": ("gyro", _DEG / 3600.0),
    "rad/h": ("gyro", 1.0 / 3600.0),
    "mdps": ("gyro", _DEG / 1000.0),
    "m/s^2": ("accel", 1.0),
    "g": ("accel", STANDARD_GRAVITY),
    "mg": ("accel", STANDARD_GRAVITY * 1e-3),
    "ug": ("accel", STANDARD_GRAVITY * 1e-6),
}

_ALIASES = {
    "rad/sec": "rad/s",
    "rps": "rad/s",
    "rad_s": "rad/s",
    "rads": "rad/s",
    "deg/sec": "deg/s",
    "dps": "deg/s",
    "°/s": "deg/s",
    "deg_s": "deg/s",
    "degs": "deg/s",
    "deg/hr": "deg/h",
    "dph": "deg/h",
    "°/h": "deg/h",
    "deg_h": "deg/h",
    "rad/hr": "rad/h",
    "mdeg/s": "mdps",
    "m/s2": "m/s^2",
    "m/s/s": "m/s^2",
    "m/s²": "m/s^2",
    "mps2": "m/s^2",
    "m_s2": "m/s^2",
    "ms2": "m/s^2",
    "m/s**2": "m/s^2",
    "µg": "ug",
    "μg": "ug",  # the Greek mu, as some loggers write it
}

_SI_UNIT: dict[Kind, str] = {"gyro": "rad/s", "accel": "m/s^2", "other": ""}


def si_unit(kind: Kind) -> str:
    """The unit imunoise holds a channel of ``kind`` in (``""`` for other channels)."""
    return _SI_UNIT[kind]


@dataclass(frozen=True)
class Unit:
    """A parsed unit: its canonical ``name``, its sensor ``kind`` and ``factor`` to SI."""

    name: str
    kind: Kind
    factor: float

    def to_si(self, values: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``values`` (any shape) times the factor, as float64."""
        out: npt.NDArray[np.float64] = np.multiply(values, self.factor, dtype=np.float64)
        return out


_COUNTS = re.compile(r"^(?:counts?|lsb)\s*:\s*([0-9.eE+\-]+)(?:\s*/\s*([0-9.eE+\-]+))?\s*(.+)$")


def _canonical(text: str) -> str | None:
    t = text.strip().replace(" ", "")
    for candidate in (t, t.lower()):
        if candidate in _UNITS:
            return candidate
        if candidate in _ALIASES:
            return _ALIASES[candidate]
    return None


def parse_unit(text: str, kind: Kind | None = None) -> Unit:
    """Parse a unit name (see the module table); ``kind`` checks it is for that sensor.

    Raises :class:`~imunoise.errors.InvalidParameterError` for an unknown name
    or one of the wrong kind (an accelerometer unit given as a gyro unit).
    """
    m = _COUNTS.match(text.strip())
    if m:
        try:
            scale = float(m.group(1)) / (float(m.group(2)) if m.group(2) else 1.0)
        except (ValueError, ZeroDivisionError):
            scale = math.nan
        base = _canonical(m.group(3))
        if base is None or not math.isfinite(scale) or scale <= 0:
            raise InvalidParameterError(
                f"unit {text!r}: write raw counts as counts:SCALE UNIT, "
                "e.g. counts:0.05deg/s or counts:1/2048g"
            )
        k, f = _UNITS[base]
        name = f"counts:{m.group(1)}{'/' + m.group(2) if m.group(2) else ''}{base}"
        unit = Unit(name, k, scale * f)
    else:
        base = _canonical(text)
        if base is None:
            raise InvalidParameterError(
                f"unknown unit {text!r}; use one of {', '.join(_UNITS)} "
                "or counts:SCALE UNIT (e.g. counts:0.05deg/s)"
            )
        k, f = _UNITS[base]
        unit = Unit(base, k, f)
    if kind is not None and kind not in ("other", unit.kind):
        raise InvalidParameterError(
            f"unit {text!r} is a {unit.kind} unit, given for {kind} channels"
        )
    return unit


_ROUND_STEPS = (0.1, 0.05, 0.025, 0.02, 0.01, 0.005)


def guess_unit(kind: Kind, values: npt.NDArray[np.float64]) -> tuple[Unit, str]:
    """The likeliest unit of ``values`` ((n, k), one sensor's axes) and the reason.

    Accelerometer: the median norm of the axes (1 g at rest) decides between
    g (norm below 3), m/s^2 (below 100) and mg. Gyro: the 99th percentile of
    ``|value|``; below 0.5 it is rad/s (0.5 rad/s is 29 deg/s, fast for a
    still or slowly moving unit), below 1000 deg/s, above that mdps; but
    small values that are all multiples of a round step (0.005 to 0.1, a
    sensor's LSB written in deg/s) are deg/s. Only
    finite samples count, and at most 100 000 of them, evenly spread.
    """
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 1:
        v = v[:, None]
    step = max(1, v.shape[0] // 100_000)
    v = v[::step]
    v = v[np.all(np.isfinite(v), axis=1)]
    if v.size == 0:
        return parse_unit(si_unit(kind) or "rad/s"), "no finite sample to guess from"
    if kind == "accel":
        norm = float(np.median(np.sqrt(np.sum(v * v, axis=1))))
        name = "g" if norm < 3.0 else "m/s^2" if norm < 100.0 else "mg"
        return parse_unit(name), f"median norm of the axes is {norm:.4g}"
    p99 = float(np.percentile(np.abs(v), 99.0))
    if p99 < 0.5:
        for step in _ROUND_STEPS:
            q = v / step
            if p99 >= 2 * step and np.all(np.abs(q - np.round(q)) < 1e-6):
                return parse_unit("deg/s"), (
                    f"99th percentile of |value| is {p99:.4g}, but every value is a multiple "
                    f"of {step:g}, a round step (LSB) in deg/s, not in rad/s"
                )
    name = "rad/s" if p99 < 0.5 else "deg/s" if p99 < 1000.0 else "mdps"
    return parse_unit(name), f"99th percentile of |value| is {p99:.4g}"
