"""The timing report of a log that passes chunk by chunk: :class:`TimingScan`.

:func:`imunoise.read` checks a log's timestamps on the whole time column
(:func:`imunoise.recording.analyse_timing`): the rate is ``1 / median``
step, the steps are sorted against the nominal period ``T`` into gaps
(``> 1.5 T``), repeats (0), backward steps (< 0) and regular ones, whose
spread is the jitter. The period is known only once every step is seen, so
the scan keeps the *distinct* steps, each with its count and the index of
its first occurrence: a log sampled on a clock has few (steps of whole
nanoseconds or microseconds, and their float rounding), and from them the
median, the sorting, the counts and the first indices come out as the
in-memory ones (sums and the jitter's standard deviation to rounding).

Where the steps take more than :data:`DISTINCT` values (timestamps with
real jitter), the period is fixed at that point: the rate given or stated,
else the median of the steps seen so far (a note says so), and the later
steps are sorted against it as they come. Non-finite timestamps and
samples are found as they pass, with their index; the errors are those
:func:`imunoise.read` and :meth:`Recording.require_uniform` raise.

>>> import numpy as np
>>> from imunoise.io._common import Table
>>> scan = TimingScan(Table("log", "text", ["t", "gx"], []), time_index=0, rate=None)
>>> t = np.arange(1000) / 100.0
>>> for i in range(0, 1000, 300):
...     scan.add(t[i : i + 300], np.zeros((t[i : i + 300].size, 1)))
>>> rate, source, timing = scan.finish(["gx"])
>>> rate, source, timing.n, timing.gaps, timing.uniform
(100.0, 'timestamps', 1000, 0, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from imunoise.io._common import _bad_stamp, backward_error, rate_of_steps
from imunoise.recording import GAP_FACTOR, Timing, _nonfinite_rows

if TYPE_CHECKING:
    from collections.abc import Sequence

    from imunoise.io._common import Table

__all__ = ["DISTINCT", "TimingScan"]

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]

DISTINCT = 1 << 16
"""Distinct steps kept before the period is fixed (see the module's docstring)."""


@dataclass
class _Steps:
    """Steps sorted against the period ``T``, s: counts, sums, extremes, first indices."""

    T: float
    gaps: int = 0
    missing: float = 0.0
    largest: float = 0.0
    first_gap: int | None = None
    repeats: int = 0
    first_repeat: int | None = None
    backward: int = 0
    first_backward: int | None = None
    regular: int = 0
    mean: float = 0.0
    m2: float = 0.0
    max_dev: float = 0.0

    def add(self, v: F64, count: I64, first: I64) -> None:
        """Add the steps ``v``, each ``count`` times, first at step ``first``."""
        T = self.T
        gap = v > GAP_FACTOR * T
        rep = v == 0
        back = v < 0
        reg = ~(gap | rep | back)
        if gap.any():
            self.gaps += int(count[gap].sum())
            self.missing += float(np.sum((v[gap] - T) * count[gap]))
            self.largest = max(self.largest, float(v[gap].max()))
            self.first_gap = _least(self.first_gap, first[gap])
        if rep.any():
            self.repeats += int(count[rep].sum())
            self.first_repeat = _least(self.first_repeat, first[rep])
        if back.any():
            self.backward += int(count[back].sum())
            self.first_backward = _least(self.first_backward, first[back])
        if reg.any():  # Chan et al.'s merge of (count, mean, sum of squared deviations)
            dev, c = v[reg] - T, count[reg].astype(np.float64)
            nb = float(c.sum())
            mb = float(np.sum(dev * c)) / nb
            m2b = float(np.sum(c * (dev - mb) ** 2))
            na = float(self.regular)
            delta = mb - self.mean
            self.mean += delta * nb / (na + nb)
            self.m2 += m2b + delta * delta * na * nb / (na + nb)
            self.regular += int(nb)
            self.max_dev = max(self.max_dev, float(np.abs(dev).max()))


def _least(a: int | None, b: I64) -> int:
    m = int(b.min())
    return m if a is None else min(a, m)


@dataclass
class TimingScan:
    """Timestamps and samples, chunk by chunk, into a :class:`~imunoise.recording.Timing`.

    ``table``: the log's layout (path, column names, where sample ``i`` is,
    for the messages); ``time_index``: its time column (None: no
    timestamps, time is ``k / rate``); ``rate``: the rate given or stated
    (None: from the steps).
    """

    table: Table
    time_index: int | None
    rate: float | None
    n: int = 0
    first: float = math.nan
    last: float = math.nan
    notes: list[str] = field(default_factory=list)
    _values: F64 = field(default_factory=lambda: np.empty(0))
    _counts: I64 = field(default_factory=lambda: np.empty(0, dtype=np.int64))
    _firsts: I64 = field(default_factory=lambda: np.empty(0, dtype=np.int64))
    _steps: _Steps | None = None
    _back: tuple[int, float, float] | None = None
    _bad: list[int] = field(default_factory=list)
    _bad_first: tuple[int, int, float, float] | None = None
    _frozen: tuple[float, str] | None = None

    def add(self, time: F64 | None, values: F64) -> None:
        """The next chunk: ``time`` (r,) s (None: no timestamps) and ``values`` (r, k)."""
        r = values.shape[0]
        if r == 0:
            return
        if time is None:
            nominal = self.rate if self.rate is not None else self.table.rate
            assert nominal is not None
            time = np.arange(self.n, self.n + r, dtype=np.float64) / nominal
        bad = ~np.isfinite(time)
        if bad.any() and self.time_index is not None:
            i = int(np.argmax(bad))
            raise _bad_stamp(self.table, self.time_index, self.n + i, time[i])
        joined = time if self.n == 0 else np.concatenate(([self.last], time))
        dt = np.diff(joined)
        start = self.n - 1 if self.n else 0  # global index of dt[0]
        if dt.size:
            self._add_steps(dt, start)
            if self._back is None and dt.min() < 0:
                j = int(np.argmax(dt < 0))
                self._back = (start + j, float(joined[j]), float(joined[j + 1]))
        rows = _nonfinite_rows(values, r)
        if rows.any():
            self._bad.append(int(rows.sum()))
            if self._bad_first is None:
                i = int(np.argmax(rows))
                c = int(np.argmax(~np.isfinite(values[i])))
                self._bad_first = (self.n + i, c, float(values[i, c]), float(time[i]))
        if self.n == 0:
            self.first = float(time[0])
        self.last = float(time[-1])
        self.n += r

    def _add_steps(self, dt: F64, start: int) -> None:
        if self._steps is not None:
            idx = start + np.arange(dt.size, dtype=np.int64)
            self._steps.add(dt, np.ones(dt.size, dtype=np.int64), idx)
            return
        u, first, count = np.unique(dt, return_index=True, return_counts=True)
        pos = np.searchsorted(self._values, u)
        known = pos < self._values.size
        known[known] = self._values[pos[known]] == u[known]
        if known.all():
            self._counts[pos] += count
            return
        values = np.concatenate((self._values, u))
        counts = np.concatenate((self._counts, count))
        firsts = np.concatenate((self._firsts, start + first))
        order = np.argsort(values, kind="stable")
        values, counts, firsts = values[order], counts[order], firsts[order]
        keep = np.ones(values.size, dtype=bool)
        keep[1:] = values[1:] != values[:-1]
        groups = np.cumsum(keep) - 1
        self._values = values[keep]
        self._counts = np.bincount(groups, weights=counts).astype(np.int64)
        self._firsts = np.minimum.reduceat(firsts, np.flatnonzero(keep))
        if self._values.size > DISTINCT:
            self._freeze()

    def _median(self) -> float:
        """The median positive step (NaN: none), as ``np.median`` of them all."""
        pos = self._values > 0
        v, c = self._values[pos], self._counts[pos]
        total = int(c.sum())
        if total == 0:
            return math.nan
        cum = np.cumsum(c)
        lo = float(v[np.searchsorted(cum, (total - 1) // 2 + 1)])
        hi = float(v[np.searchsorted(cum, total // 2 + 1)])
        return lo if total % 2 else float(np.mean([lo, hi]))

    def _freeze(self) -> None:
        """Fix the period now (too many distinct steps) and sort the later ones as they come."""
        median = self._median()
        if self.rate is not None:
            self._frozen = (self.rate, "given")
        elif self.table.rate is not None:
            self._frozen = (self.table.rate, "file")
        else:
            self._frozen = (float(f"{1.0 / median:.9g}"), "timestamps")
            self.notes.append(
                f"{self.table.path}: the steps take more than {DISTINCT} distinct values, so "
                f"the rate is the median of the first {int(self._counts.sum())} steps "
                f"({1.0 / median:.9g} Hz); give rate= (--rate) to fix it"
            )
        self._steps = _Steps(1.0 / self._frozen[0])
        self._steps.add(self._values, self._counts, self._firsts)
        self._values = np.empty(0)

    def finish(self, names: Sequence[str]) -> tuple[float, str, Timing]:
        """``(rate Hz, where it came from, Timing)``; the errors :func:`imunoise.read` raises."""
        timestamps = self.time_index is not None
        steps = self._steps
        if steps is None or self._frozen is None:
            median = self._median() if timestamps else None
            rate, source = rate_of_steps(self.table, median, self.rate, self.notes)
            steps = _Steps(1.0 / rate)
            steps.add(self._values, self._counts, self._firsts)
        else:
            rate, source = self._frozen
        if self._back is not None:
            i, before, after = self._back
            raise backward_error(self.table, i, before, after, steps.backward)
        n = self.n
        duration = self.last - self.first if n else 0.0
        bad = self._bad_first
        timing = Timing(
            n=n,
            rate=float(rate),
            rate_source=source,
            timestamps=timestamps,
            duration=duration,
            mean_rate=(n - 1) / duration if n > 1 and duration > 0 else math.nan,
            jitter=math.sqrt(steps.m2 / steps.regular) if steps.regular else 0.0,
            max_jitter=steps.max_dev,
            gaps=steps.gaps,
            missing_time=steps.missing,
            largest_gap=steps.largest,
            first_gap=steps.first_gap,
            repeats=steps.repeats,
            first_repeat=None if steps.first_repeat is None else steps.first_repeat + 1,
            backward=steps.backward,
            first_backward=steps.first_backward,
            nonfinite=sum(self._bad),
            first_nonfinite=None if bad is None else bad[0],
            first_nonfinite_channel=None if bad is None else names[bad[1]],
        )
        return float(rate), source, timing

    @property
    def finite(self) -> bool:
        """Whether every sample so far was finite."""
        return self._bad_first is None

    def first_nonfinite(self) -> tuple[float, float]:
        """``(value, time)`` of the first non-finite sample (for the uniformity error)."""
        assert self._bad_first is not None
        return self._bad_first[2], self._bad_first[3]
