"""The :class:`Recording`: one IMU log, in SI units, with a report on its timing.

Every reader (:func:`imunoise.read`) returns a Recording; every analysis takes
one (or a plain array). It holds

* ``time``: (n,) float64, seconds, as the log stamped them (ROS bags: from
  the first message, whose epoch time is ``meta["start_time_s"]``), or
  ``k / rate`` for a log without timestamps;
* ``values``: (n, k) float64, one column per channel (as read, each column is
  contiguous: column-major), gyro channels in rad/s,
  accelerometer channels in m/s^2, other channels as they were;
* ``channels``: k :class:`Channel` records (name such as ``gx`` or ``az``,
  sensor kind, the unit held, the unit the log was written in, where in the
  log the column came from);
* ``rate``: the nominal sample rate, Hz;
* ``timing``: a :class:`Timing` report (nominal rate and where it came from,
  jitter, gaps, repeated and backward timestamps, non-finite samples, and
  what ``fill`` did about them).

The timing report works on the steps ``dt[i] = time[i+1] - time[i]`` against
the nominal period ``T = 1 / rate``: a step above ``1.5 T`` is a *gap* (about
``round(dt / T) - 1`` samples are missing, ``dt - T`` seconds); a step of 0 a
*repeat*; a negative step a *backward* step; the other steps are regular and
their spread about ``T`` is the *jitter* (standard deviation and largest
``|dt - T|``, in seconds). A recording is *uniform* when it has no gap,
repeat, backward step or non-finite sample and its largest jitter is at most
``JITTER_TOLERANCE * T``: the analyses that assume a uniform grid of finite
samples (Allan, filters) call :meth:`Recording.require_uniform`.

>>> import numpy as np
>>> from imunoise.recording import Channel, Recording
>>> t = np.arange(5) / 10.0
>>> rec = Recording.from_arrays(t, np.zeros((5, 1)), [Channel("gx", "gyro", "rad/s", "deg/s")])
>>> len(rec), rec.rate, rec["gx"].shape, rec.timing.uniform
(5, 10.0, (5,), True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import numpy.typing as npt

from imunoise import _core
from imunoise.errors import (
    InvalidParameterError,
    MissingDataError,
    NonFiniteError,
    NonUniformError,
    ShapeError,
)

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator, Mapping, Sequence

    from imunoise.units import Kind

__all__ = [
    "FILLS",
    "GAP_FACTOR",
    "JITTER_TOLERANCE",
    "Channel",
    "Recording",
    "StepSummary",
    "Timing",
    "analyse_timing",
    "step_summary",
    "uniform_error",
]

FILLS = ("keep", "interpolate", "drop")
"""What :func:`imunoise.read` may do about gaps, repeats and non-finite samples."""

GAP_FACTOR = 1.5
"""A step longer than ``GAP_FACTOR`` nominal periods is a gap."""

JITTER_TOLERANCE = 0.1
"""Largest ``|dt - T| / T`` of a regular step for a recording to count as uniform."""

F64 = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Channel:
    """One column of a recording.

    ``name``: ``gx``..``gz`` for gyro axes, ``ax``..``az`` for accelerometer
    axes, the log's own name otherwise. ``kind``: ``"gyro"``, ``"accel"`` or
    ``"other"``. ``unit``: the unit the values are held in (rad/s, m/s^2, or
    the log's own for other channels). ``source_unit``: the unit the log was
    written in (``""`` when unknown). ``source``: where in the log it came
    from (a column name, a message field).
    """

    name: str
    kind: Kind
    unit: str
    source_unit: str = ""
    source: str = ""

    def to_dict(self) -> dict[str, str]:
        """JSON-ready fields."""
        return {
            "name": self.name,
            "kind": self.kind,
            "unit": self.unit,
            "source_unit": self.source_unit,
            "source": self.source,
        }


@dataclass(frozen=True)
class Timing:
    """What the timestamps (and the values) of a recording look like.

    Times are in seconds, rates in Hz; ``first_*`` are 0-based sample indices
    (``first_gap = i``: the gap opens between samples ``i`` and ``i + 1``),
    ``None`` when there is none.
    """

    n: int
    rate: float
    rate_source: str  # "given", "file" (an attribute of the log) or "timestamps"
    timestamps: bool  # False: the log has none and time is k / rate
    duration: float
    mean_rate: float  # (n - 1) / duration
    jitter: float  # std of dt - T over the regular steps, s
    max_jitter: float  # largest |dt - T| over the regular steps, s
    gaps: int
    missing_time: float  # sum of dt - T over the gaps, s
    largest_gap: float  # the longest gap step dt, s (0 without gaps)
    first_gap: int | None
    repeats: int
    first_repeat: int | None
    backward: int
    first_backward: int | None
    nonfinite: int  # samples (rows) holding a NaN or an infinity
    first_nonfinite: int | None
    first_nonfinite_channel: str | None
    actions: tuple[str, ...] = ()  # what fill="interpolate"/"drop" did

    @property
    def period(self) -> float:
        """The nominal sample period ``1 / rate``, s."""
        return 1.0 / self.rate

    @property
    def uniform(self) -> bool:
        """True when no problem is found (see :meth:`problems`)."""
        return not self.problems()

    def problems(self) -> list[str]:
        """The timing and value problems found, most serious first, each one sentence."""
        out = []
        if self.nonfinite:
            out.append(
                f"{self.nonfinite} sample(s) hold NaN or Inf, the first at sample "
                f"{self.first_nonfinite} (channel {self.first_nonfinite_channel})"
            )
        if self.backward:
            out.append(
                f"{self.backward} timestamp(s) step backwards, the first after sample "
                f"{self.first_backward}"
            )
        if self.gaps:
            out.append(
                f"{self.gaps} gap(s) in the timestamps ({self.missing_time:.6g} s missing, "
                f"the largest step {self.largest_gap:.6g} s), the first after sample "
                f"{self.first_gap}"
            )
        if self.repeats:
            out.append(
                f"{self.repeats} repeated timestamp(s), the first at sample {self.first_repeat}"
            )
        if self.max_jitter > JITTER_TOLERANCE * self.period:
            out.append(
                f"the sample period jitters by up to {self.max_jitter:.3g} s "
                f"({100 * self.max_jitter / self.period:.3g} % of {self.period:.6g} s; "
                f"std {self.jitter:.3g} s)"
            )
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (units in the key names)."""
        return {
            "samples": self.n,
            "rate_hz": self.rate,
            "rate_source": self.rate_source,
            "timestamps": self.timestamps,
            "duration_s": self.duration,
            "mean_rate_hz": self.mean_rate if math.isfinite(self.mean_rate) else None,
            "jitter_std_s": self.jitter,
            "jitter_max_s": self.max_jitter,
            "gaps": {
                "count": self.gaps,
                "missing_s": self.missing_time,
                "largest_s": self.largest_gap,
                "first_after_sample": self.first_gap,
            },
            "repeats": {"count": self.repeats, "first_sample": self.first_repeat},
            "backward": {"count": self.backward, "first_after_sample": self.first_backward},
            "nonfinite": {
                "count": self.nonfinite,
                "first_sample": self.first_nonfinite,
                "first_channel": self.first_nonfinite_channel,
            },
            "uniform": self.uniform,
            "problems": self.problems(),
            "actions": list(self.actions),
        }


def _first(mask: Any) -> int | None:
    i = int(np.argmax(mask)) if mask.size else 0
    return i if mask.size and mask[i] else None


def _nonfinite_rows(values: F64, n: int) -> npt.NDArray[np.bool_]:
    """Rows holding a NaN or an infinity: a parallel pass in the core, numpy where it finds one."""
    if not values.size or (
        values.ndim == 2 and values.dtype == np.float64 and _core.all_finite(values)
    ):
        return np.zeros(n, dtype=bool)
    sums = values.sum(axis=1)  # NaN or +-inf wherever a row holds one (or overflows)
    suspect: npt.NDArray[np.bool_] = ~np.isfinite(sums)
    if suspect.any():
        suspect[suspect] = ~np.isfinite(values[suspect]).all(axis=1)
    return suspect


class StepSummary(NamedTuple):
    """One pass over a time column ``t`` (n,): what the timing report needs of the usual log.

    ``steps``: ``n - 1``; ``first_nonfinite``: the first NaN or infinite
    stamp (None: all finite; the step figures are meaningless otherwise);
    ``min``, ``max``: the smallest and largest step ``t[i+1] - t[i]``, in
    the unit of ``t``; ``backward``, ``first_backward``: steps below zero
    and the first (``i``: from sample ``i`` to ``i + 1``); ``std``: the
    standard deviation of the steps (population; the same as
    ``np.std(np.diff(t))`` to rounding: shifted sums in the core, see
    ``imunoise_core::timing``).

    >>> s = step_summary(np.array([0.0, 0.1, 0.2, 0.25]))
    >>> s.steps, s.first_nonfinite, round(s.min, 9), round(s.max, 9), s.backward
    (3, None, 0.05, 0.1, 0)
    """

    steps: int
    first_nonfinite: int | None
    min: float
    max: float
    backward: int
    first_backward: int | None
    std: float


def step_summary(time: F64) -> StepSummary:
    """The :class:`StepSummary` of ``time`` (n,), on all cores, with no array of steps made."""
    t = np.ascontiguousarray(time, dtype=np.float64)
    return StepSummary(*_core.step_summary(t))


def analyse_timing(
    time: F64,
    values: F64,
    names: Sequence[str],
    rate: float,
    *,
    rate_source: str,
    timestamps: bool,
    actions: Sequence[str] = (),
    dt: F64 | None = None,
    summary: StepSummary | None = None,
    finite: bool = False,
) -> Timing:
    """The :class:`Timing` of ``time`` ((n,), s) and ``values`` ((n, k)) at nominal ``rate`` Hz.

    ``dt``: ``np.diff(time)`` when the caller has it already; ``summary``:
    :func:`step_summary` of ``time``, when the caller has it: a log whose
    steps are all regular is then reported from it alone, with no array of
    steps made. ``finite``: the caller knows ``values`` hold no NaN nor
    infinity (the text parser saw every one), so they are not looked at.
    """
    n = int(time.shape[0])
    T = 1.0 / rate
    steps = None
    if summary is not None and summary.steps and _all_regular(summary.min, summary.max, T):
        steps = _regular(summary.min, summary.max, summary.std, T)
    if steps is None:
        steps = _steps(np.diff(time) if dt is None else dt, T)
    # The parser saw every value: no rows to look for.
    bad_rows = None if finite else _nonfinite_rows(values, n)
    first_bad = None if bad_rows is None else _first(bad_rows)
    bad_channel = None
    if first_bad is not None:
        bad_channel = names[int(np.argmax(~np.isfinite(values[first_bad])))]
    duration = float(time[-1] - time[0]) if n else 0.0
    return Timing(
        n=n,
        rate=float(rate),
        rate_source=rate_source,
        timestamps=timestamps,
        duration=duration,
        mean_rate=(n - 1) / duration if n > 1 and duration > 0 else math.nan,
        **steps,
        nonfinite=0 if bad_rows is None else int(np.count_nonzero(bad_rows)),
        first_nonfinite=first_bad,
        first_nonfinite_channel=bad_channel,
        actions=tuple(actions),
    )


def _all_regular(lo: float, hi: float, T: float) -> bool:
    """Steps between ``lo`` and ``hi`` s hold no gap, repeat nor backward step at period ``T`` s."""
    return lo > 0 and hi <= GAP_FACTOR * T


def _regular(lo: float, hi: float, jitter: float, T: float) -> dict[str, Any]:
    """The Timing fields of steps that are all regular: ``lo`` to ``hi`` s, std ``jitter`` s."""
    return {
        "jitter": jitter,
        "max_jitter": max(hi - T, T - lo),
        "gaps": 0,
        "missing_time": 0.0,
        "largest_gap": 0.0,
        "first_gap": None,
        "repeats": 0,
        "first_repeat": None,
        "backward": 0,
        "first_backward": None,
    }


def _steps(dt: F64, T: float) -> dict[str, Any]:
    """The Timing fields of the steps ``dt`` (s) at nominal period ``T`` (s)."""
    if not dt.size:
        return _regular(T, T, 0.0, T)
    lo, hi = float(dt.min()), float(dt.max())
    if _all_regular(lo, hi, T):
        # The usual log: two passes show no gap, repeat nor backward step, so
        # every step is regular and the jitter is the spread of them all.
        return _regular(lo, hi, float(np.std(dt)), T)
    gap = dt > GAP_FACTOR * T
    rep = dt == 0
    back = dt < 0
    dev = dt[~(gap | rep | back)] - T
    gap_steps = dt[gap]
    first_repeat = _first(rep)
    return {
        "jitter": float(np.std(dev)) if dev.size else 0.0,
        "max_jitter": float(np.max(np.abs(dev))) if dev.size else 0.0,
        "gaps": int(gap_steps.size),
        "missing_time": float(np.sum(gap_steps - T)),
        "largest_gap": float(gap_steps.max()) if gap_steps.size else 0.0,
        "first_gap": _first(gap),
        "repeats": int(np.count_nonzero(rep)),
        "first_repeat": None if first_repeat is None else first_repeat + 1,
        "backward": int(np.count_nonzero(back)),
        "first_backward": _first(back),
    }


def _readonly(a: F64) -> F64:
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Recording:
    """One IMU log: ``time`` (n,) s, ``values`` (n, k) SI, ``channels``, ``rate`` Hz, ``timing``.

    ``source`` names the file (and topic), ``format`` the reader used;
    ``notes`` say what was guessed or done while reading; ``meta`` holds what
    the format adds (topics, variables, columns of the file). The arrays are
    read-only. ``rec["gx"]`` is one channel's (n,) column, ``len(rec)`` the
    number of samples.
    """

    time: F64
    values: F64
    channels: tuple[Channel, ...]
    rate: float
    timing: Timing
    source: str = ""
    format: str = ""
    notes: tuple[str, ...] = ()
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Check the shapes agree and make the arrays read-only."""
        if self.values.ndim != 2 or self.time.shape != (self.values.shape[0],):
            raise ShapeError(
                f"time {self.time.shape} and values {self.values.shape} do not agree: "
                "give time (n,) and values (n, k)"
            )
        if len(self.channels) != self.values.shape[1]:
            raise ShapeError(
                f"{len(self.channels)} channel(s) named for {self.values.shape[1]} column(s)"
            )
        _readonly(self.time)
        _readonly(self.values)

    @classmethod
    def from_arrays(
        cls,
        time: npt.ArrayLike | None,
        values: npt.ArrayLike,
        channels: Sequence[Channel],
        *,
        rate: float | None = None,
        source: str = "",
    ) -> Recording:
        """A recording of arrays already in SI units (``time`` None: ``k / rate``)."""
        v = np.array(values, dtype=np.float64, copy=True)
        if v.ndim == 1:
            v = v[:, None]
        if time is None:
            if rate is None:
                raise InvalidParameterError("give time or rate")
            t = np.arange(v.shape[0], dtype=np.float64) / rate
        else:
            t = np.array(time, dtype=np.float64, copy=True)
        names = [c.name for c in channels]
        source_of_rate = "given"
        if rate is None:
            dt = np.diff(t)
            pos = dt[dt > 0]
            if pos.size == 0:
                raise InvalidParameterError("cannot derive a rate from the time given: give rate")
            rate = float(f"{1.0 / float(np.median(pos)):.9g}")  # no float noise
            source_of_rate = "timestamps"
        timing = analyse_timing(
            t, v, names, rate, rate_source=source_of_rate, timestamps=time is not None
        )
        return cls(t, v, tuple(channels), float(rate), timing, source=source)

    def __len__(self) -> int:
        """The number of samples."""
        return int(self.time.shape[0])

    def __getitem__(self, name: str) -> F64:
        """One channel's (n,) samples by name (a read-only view)."""
        for i, c in enumerate(self.channels):
            if c.name == name:
                return self.values[:, i]
        raise MissingDataError(
            f"{self.source or 'recording'}: no channel {name!r}; it has {', '.join(self.names)}"
        )

    def __iter__(self) -> Iterator[str]:
        """The channel names."""
        return iter(self.names)

    @property
    def names(self) -> tuple[str, ...]:
        """The channel names, in column order."""
        return tuple(c.name for c in self.channels)

    @property
    def duration(self) -> float:
        """``time[-1] - time[0]``, s."""
        return self.timing.duration

    def select(self, names: Sequence[str]) -> Recording:
        """The recording with only the channels ``names``, in that order."""
        idx = []
        for n in names:
            self[n]  # raises MissingDataError naming those that exist
            idx.append(self.names.index(n))
        return Recording(
            self.time.copy(),
            np.ascontiguousarray(self.values[:, idx]),
            tuple(self.channels[i] for i in idx),
            self.rate,
            self.timing,
            self.source,
            self.format,
            self.notes,
            self.meta,
        )

    def require_uniform(self, what: str = "this analysis") -> None:
        """Raise unless the samples are finite and uniformly spaced (see :class:`Timing`).

        The message names the first problem (sample index, channel, time)
        and the way out: read again with ``fill="interpolate"`` (``--fill
        interpolate``), or, for NaN/Inf samples, ``fill="drop"``.
        """
        error = uniform_error(
            self.timing,
            self.names,
            self.source,
            what,
            lambda i, c: (float(self.values[i, c]), float(self.time[i])),
        )
        if error is not None:
            raise error

    def to_dict(self, samples: bool = False) -> dict[str, Any]:
        """JSON-ready summary (channels, rate, timing); with the arrays when ``samples``."""
        d: dict[str, Any] = {
            "source": self.source,
            "format": self.format,
            "samples": len(self),
            "duration_s": self.duration,
            "rate_hz": self.rate,
            "channels": [c.to_dict() for c in self.channels],
            "timing": self.timing.to_dict(),
            "notes": list(self.notes),
            "meta": _jsonable(self.meta),
        }
        if samples:
            d["time_s"] = self.time.tolist()
            d["values"] = {c.name: self.values[:, i].tolist() for i, c in enumerate(self.channels)}
        return d


def uniform_error(
    timing: Timing,
    names: Sequence[str],
    source: str,
    what: str,
    sample: Callable[[int, int], tuple[float, float]],
) -> NonFiniteError | NonUniformError | None:
    """The error :meth:`Recording.require_uniform` raises for ``timing`` (None: no problem).

    ``sample(i, c)`` is ``(value, time)`` of sample ``i`` of channel ``c``
    (the first non-finite one, for the message).
    """
    problems = timing.problems()
    if not problems:
        return None
    where = f"{source}: " if source else ""
    advice = (
        f"{what} needs finite, uniformly spaced samples; read the log with "
        "fill='interpolate' (--fill interpolate) to mend it"
    )
    if timing.nonfinite:
        i = timing.first_nonfinite
        assert i is not None
        c = list(names).index(timing.first_nonfinite_channel or names[0])
        v, t = sample(i, c)
        more = f" ({timing.nonfinite} such samples)" if timing.nonfinite > 1 else ""
        advice += ", or fill='drop' (--fill drop) to drop them"
        return NonFiniteError(
            f"{where}channel {names[c]}: sample {i} is {'NaN' if math.isnan(v) else v} "
            f"(t = {t:.6g} s){more}: {advice}"
        )
    return NonUniformError(f"{where}{problems[0]}: {advice}")


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    return obj


def fill_samples(
    time: F64,
    values: F64,
    rate: float,
    how: str,
    where: Callable[[int], str] = lambda i: f"sample {i}",
) -> tuple[F64, F64, list[str]]:
    """Mend ``time`` (n,) and ``values`` (n, k) by ``how`` (``"drop"`` or ``"interpolate"``).

    Both drop the samples whose timestamp steps back (below the latest so
    far) or repeats the one before. ``"drop"`` then drops the samples
    holding a NaN or an infinity; gaps stay. ``"interpolate"`` replaces each
    non-finite sample by linear interpolation in time between the finite
    neighbours of its channel (the nearest finite value at the ends), then,
    unless the steps are already uniform, resamples every channel linearly
    onto the grid ``time[0] + j / rate`` up to the last sample. Returns the
    new arrays and one sentence per action taken.
    """
    time, values, actions = _drop_time_faults(time, values, where)
    finite = np.isfinite(values)
    if how == "drop":
        rows = finite.all(axis=1)
        if not rows.all():
            actions.append(f"dropped {int((~rows).sum())} sample(s) holding NaN or Inf")
            time, values = time[rows], values[rows]
        return time, values, actions
    if not finite.all():
        values = values.copy()
        for c in range(values.shape[1]):
            ok = finite[:, c]
            if not ok.any():
                raise NonFiniteError(
                    f"channel {c} holds no finite sample: nothing to interpolate from"
                )
            if not ok.all():
                values[~ok, c] = np.interp(time[~ok], time[ok], values[ok, c])
        actions.append(f"interpolated {int((~finite).sum())} NaN/Inf value(s) linearly in time")
    return _resample(time, values, rate, actions)


def _drop_time_faults(
    time: F64, values: F64, where: Callable[[int], str]
) -> tuple[F64, F64, list[str]]:
    """Drop the samples whose timestamp steps back below the latest so far, or repeats it."""
    actions: list[str] = []
    if time.size < 2:
        return time, values, actions
    running = np.maximum.accumulate(time)
    back = np.zeros(time.shape[0], dtype=bool)
    back[1:] = time[1:] < running[:-1]
    rep = np.zeros_like(back)
    rep[1:] = time[1:] == running[:-1]
    for mask, what in ((back, "whose timestamp steps back"), (rep, "repeating a timestamp")):
        if mask.any():
            actions.append(
                f"dropped {int(mask.sum())} sample(s) {what} "
                f"(the first at {where(int(np.argmax(mask)))})"
            )
    keep = ~(back | rep)
    if keep.all():
        return time, values, actions
    return time[keep], values[keep], actions


def _resample(
    time: F64, values: F64, rate: float, actions: list[str]
) -> tuple[F64, F64, list[str]]:
    """Linear resampling onto ``time[0] + j / rate`` unless the steps are uniform already."""
    T = 1.0 / rate
    dt = np.diff(time)
    if not dt.size or (
        np.max(np.abs(dt - T)) <= JITTER_TOLERANCE * T and not np.any(dt > GAP_FACTOR * T)
    ):
        return time, values, actions
    m = math.floor((time[-1] - time[0]) * rate + 1e-9) + 1
    grid = time[0] + np.arange(m, dtype=np.float64) * T
    out = np.empty((m, values.shape[1]), dtype=np.float64)
    for c in range(values.shape[1]):
        out[:, c] = np.interp(grid, time, values[:, c])
    n_gaps = int(np.count_nonzero(dt > GAP_FACTOR * T))
    actions.append(
        f"resampled {time.shape[0]} samples linearly onto a uniform {rate:.6g} Hz grid of "
        f"{m} samples ({n_gaps} gap(s) bridged)"
    )
    return grid, out, actions
