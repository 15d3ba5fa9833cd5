"""Signals on their own time bases (MDF channel groups, CAN frames), put on one raster.

An MDF file keeps each channel group on its own time channel (its
*raster*: 1 ms, 10 ms, 100 ms); a CAN log times each signal by the frames
that carry it. :class:`Series` is one such signal: its (n,) times in
seconds and (n,) values in the file's unit. :func:`to_table` makes the
:class:`~imunoise.io._common.Table` that :func:`~imunoise.io._common.build`
turns into a Recording:

* series on the same time base (the same group, the same frame) share it;
* series on different time bases are refused with a
  :class:`~imunoise.errors.MixedRasterError` naming each one's rate, unless
  ``raster`` says which raster to resample onto: a period in seconds
  (``0.01``: a uniform grid over the time all series cover) or the name
  of one series (its own times). Each other series is interpolated
  linearly onto it (``numpy.interp``). Interpolation is a filter: it
  lowers and correlates white noise between the samples (a sample halfway
  between two keeps half the variance), so noise figures of a resampled
  channel are biased; analyse one raster at a time when you can.

The sensor kind of a series comes from its unit when the file states one
(deg/s, rad/s: gyro; m/s^2, g: accelerometer, see :mod:`imunoise.units`),
else from its name (``gx``, ``AccelX``).

>>> import numpy as np
>>> t = np.arange(5) / 100.0
>>> table = to_table("log.mf4", "mdf", [Series("YawRate", t, np.zeros(5), "deg/s", "group 1")])
>>> table.names, table.kinds, table.rate
(['time', 'YawRate'], {'YawRate': 'gyro'}, None)
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from imunoise.errors import InvalidParameterError, MixedRasterError, ReadError
from imunoise.io._common import Table, recognise
from imunoise.units import parse_unit

if TYPE_CHECKING:
    from collections.abc import Sequence

    from imunoise.units import Kind

__all__ = ["Series", "kind_of", "near_names", "rate_of", "to_table"]

F64 = npt.NDArray[np.float64]


@dataclass
class Series:
    """One signal: ``time`` (n,) s, ``values`` (n,) in ``unit``, ``origin`` (group, frame)."""

    name: str
    time: F64
    values: F64
    unit: str
    origin: str


def kind_of(name: str, unit: str) -> Kind:
    """The sensor kind a unit (else the name) implies: ``"gyro"``, ``"accel"`` or ``"other"``.

    >>> kind_of("YawRate", "deg/s"), kind_of("LatAcc", "m/s^2"), kind_of("Speed", "km/h")
    ('gyro', 'accel', 'other')
    """
    if unit.strip():
        try:
            return parse_unit(unit.strip()).kind
        except InvalidParameterError:
            pass
    r = recognise(name)
    return r[0] if r is not None else "other"


def rate_of(time: F64) -> float:
    """The rate of a time base, Hz: 1 / the median step (NaN with fewer than 2 distinct times)."""
    d = np.diff(time)
    d = d[d > 0]
    return 1.0 / float(np.median(d)) if d.size else math.nan


def near_names(ref: str, names: Sequence[str], n: int = 6) -> list[str]:
    """The names like ``ref`` (difflib, and those holding it case-blind), likest first."""
    low = ref.lower()
    close = difflib.get_close_matches(ref, names, n=n, cutoff=0.5)
    close += difflib.get_close_matches(low, [x.lower() for x in names], n=n, cutoff=0.6)
    lowered = {x.lower(): x for x in names}
    out: list[str] = []
    for found in [*close, *(x for x in names if low in x.lower())]:
        x = lowered.get(found, found)
        if x in names and x not in out:
            out.append(x)
    return out[:n]


def _describe(s: Series) -> str:
    r = rate_of(s.time)
    return f"{s.name} ({s.origin}: {s.time.size} samples at {r:.6g} Hz)"


def _raster(path: str, series: list[Series], raster: float | str) -> tuple[F64, str]:
    """(grid, what it is) for ``raster``."""
    start = max(float(s.time[0]) for s in series)
    end = min(float(s.time[-1]) for s in series)
    period: float | None = None
    if isinstance(raster, int | float):
        period = float(raster)
    else:
        try:
            period = float(raster)
        except ValueError:
            period = None
    if period is not None:
        if not (math.isfinite(period) and period > 0):
            raise InvalidParameterError(f"raster {raster!r}: give a period > 0 in seconds")
        m = math.floor((end - start) / period + 1e-9) + 1
        grid = start + np.arange(max(m, 0), dtype=np.float64) * period
        return grid, f"a uniform {period:.6g} s raster ({1 / period:.6g} Hz)"
    names = [s.name for s in series]
    if raster not in names:
        near = near_names(str(raster), names)
        raise InvalidParameterError(
            f"{path}: raster {raster!r} is neither a period in seconds nor one of the channels "
            f"read ({', '.join(names)})" + (f"; near: {', '.join(near)}" if near else "")
        )
    t = series[names.index(str(raster))].time
    grid = t[(t >= start) & (t <= end)]
    return grid.astype(np.float64), f"the raster of {raster} ({rate_of(t):.6g} Hz)"


def _resample(
    path: str, series: list[Series], raster: float | str, notes: list[str]
) -> tuple[F64, list[F64]]:
    """Every series interpolated linearly onto ``raster`` (those already on it kept)."""
    time, what = _raster(path, series, raster)
    if time.size < 2:
        raise ReadError(f"{path}: the channels asked for share no stretch of time to resample")
    values = []
    moved = []
    for s in series:
        if np.array_equal(s.time, time):
            values.append(s.values)
        else:
            values.append(np.interp(time, s.time, s.values))
            moved.append(s.name)
    if moved:
        notes.append(
            f"resampled {', '.join(moved)} linearly onto {what}, {time.size} samples "
            f"from {time[0]:.6g} s to {time[-1]:.6g} s; interpolation filters noise, so "
            "their noise figures are biased low"
        )
    return time, values


def to_table(
    path: str,
    fmt: str,
    series: list[Series],
    raster: float | str | None = None,
    *,
    option: str = "raster= (--raster SECONDS or --raster CHANNEL)",
) -> Table:
    """The table of ``series`` on one time base (see the module's docstring)."""
    bases: list[F64] = []
    for s in series:
        if s.time.size < 2:
            raise ReadError(f"{path}: {s.name} ({s.origin}) holds {s.time.size} sample(s)")
        if not any(b is s.time or np.array_equal(b, s.time) for b in bases):
            bases.append(s.time)
    notes: list[str] = []
    if raster is None and len(bases) > 1:
        raise MixedRasterError(
            f"{path}: the channels asked for are on {len(bases)} rasters: "
            f"{'; '.join(_describe(s) for s in series)}; read one raster at a time, or "
            f"resample onto one with {option}"
        )
    if raster is None:
        time = series[0].time
        values = [s.values for s in series]
    else:
        time, values = _resample(path, series, raster, notes)
    arrays: list[Any] = [np.asarray(time, dtype=np.float64)]
    arrays += [np.asarray(v, dtype=np.float64) for v in values]
    table = Table(
        path=path,
        format=fmt,
        names=["time", *(s.name for s in series)],
        arrays=arrays,
        time_index=0,
        time_unit="s",
        notes=notes,
    )
    for s in series:
        if s.unit:
            table.units[s.name] = s.unit
        kind = kind_of(s.name, s.unit)
        if kind != "other":
            table.kinds[s.name] = kind
    return table
