"""What every reader shares: recognising column names, and turning a table into a Recording.

A format module reads its file into a :class:`Table` (every numeric column
the file holds, in the file's own units, plus what the file says about
them) and :func:`build` does the rest the same way for every format: pick
the time column and the channels, resolve units (declared > stated in the
file > guessed, with a :class:`~imunoise.errors.GuessWarning`), convert to
SI, find the rate, check and mend the timing.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from imunoise.errors import (
    GuessWarning,
    InvalidParameterError,
    MissingDataError,
    ReadError,
    TimestampError,
)
from imunoise.recording import (
    FILLS,
    Channel,
    Recording,
    StepSummary,
    analyse_timing,
    fill_samples,
    step_summary,
)
from imunoise.units import Kind, Unit, guess_unit, parse_unit, si_unit

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping, Sequence

__all__ = [
    "TIME_UNITS",
    "Table",
    "build",
    "parse_columns",
    "recognise",
    "recognise_time",
]

F64 = npt.NDArray[np.float64]

TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
_TIME_ALIASES = {"sec": "s", "secs": "s", "msec": "ms", "µs": "us", "usec": "us", "nsec": "ns"}

_GYRO_WORDS = (
    r"gyroscope|gyros|gyro|gyr|omega|angular_?velocity|angular_?rate|ang_?vel|angvel|rate|w|g"
)
_ACCEL_WORDS = r"accelerometer|acceleration|linear_?acceleration|lin_?acc|accel|accl|acc|a"
_CHANNEL = re.compile(
    rf"^(?:(?P<gyro>{_GYRO_WORDS})|(?P<accel>{_ACCEL_WORDS}))_?(?P<axis>[xyz])?(?:_(?P<unit>.+))?$"
)
_TIME = re.compile(r"^(?:t|time|times|timestamp|timestamps|stamp|sec|secs)(?:_(?P<unit>\w+))?$")
_BRACKET = re.compile(r"\s*[\[(](?P<inside>[^\])]*)[\])]\s*")
_UNIT_WORDS = {"rad": "rad/s", "deg": "deg/s", "m_s2": "m/s^2", "ms2": "m/s^2", "mps2": "m/s^2"}


def _split(name: str) -> tuple[str, str | None, str | None]:
    """``name`` lower-cased with words joined by ``_``; an index [0..2] as axis; a unit."""
    axis = None
    unit = None
    text = name.strip()
    for m in list(_BRACKET.finditer(text)):
        inside = m.group("inside").strip()
        if inside in ("0", "1", "2"):
            axis = "xyz"[int(inside)]
        elif inside:
            unit = inside
    text = _BRACKET.sub("_", text).lower()
    text = text.removeprefix("field.")  # rostopic echo -p
    words = [w for w in re.split(r"[^a-z0-9µ]+", text) if w]
    return "_".join(words), axis, unit


def recognise(name: str) -> tuple[Kind, str, str | None] | None:
    """``(kind, canonical name, unit written in the name)`` of a channel column, or None.

    ``gx``, ``gyro_x``, ``wx``, ``omega_x``, ``Gyro. X``, ``angular_velocity.x``,
    ``gyro_rad[0]`` are gyro x (``gx``); ``ax``, ``acc_x``, ``accel_y [g]``,
    ``accelerometer_m_s2[2]``, ``linear_acceleration.z`` accelerometer axes.

    >>> recognise("Gyro. X"), recognise("acc_z [mg]"), recognise("temp")
    (('gyro', 'gx', None), ('accel', 'az', 'mg'), None)
    """
    text, axis, unit = _split(name)
    m = _CHANNEL.match(text)
    if m is None:
        return None
    axis = m.group("axis") or axis
    if axis is None:
        return None
    kind: Kind = "gyro" if m.group("gyro") else "accel"
    in_name = m.group("unit")
    if unit is None and in_name:
        unit = _UNIT_WORDS.get(in_name, in_name.replace("_", "/"))
    return kind, ("g" if kind == "gyro" else "a") + axis, unit


def recognise_time(name: str) -> tuple[bool, str | None]:
    """Whether ``name`` names a time column, and the time unit it states (s/ms/us/ns)."""
    text, _, unit = _split(name)
    m = _TIME.match(text)
    if m is None:
        return False, None
    u = unit or m.group("unit")
    if u is not None:
        u = _TIME_ALIASES.get(u.lower(), u.lower())
        if u not in TIME_UNITS:
            return False, None
    return True, u


def _kind_of_word(name: str) -> Kind | None:
    low = name.lower()
    if re.search(r"gyr|omega|angular", low):
        return "gyro"
    if re.search(r"acc", low):
        return "accel"
    return None


class Chunked:
    """A column kept as the blocks a reader parsed (pyarrow's chunks), joined only on demand.

    ``shape`` is ``(n,)``; ``np.asarray(col)`` joins the blocks; :meth:`into`
    writes ``factor * col`` straight into a column of the output, so a large
    CSV is copied once, not twice.
    """

    def __init__(self, chunks: list[F64]) -> None:
        """Hold ``chunks``, (m_i,) float64 each, in order."""
        self.chunks = chunks
        self.shape = (sum(c.shape[0] for c in chunks),)

    def __array__(self, dtype: Any = None, copy: bool | None = None) -> F64:
        """The whole column, (n,) float64."""
        if len(self.chunks) == 1:
            return self.chunks[0]
        if not self.chunks:
            return np.empty(0, dtype=np.float64)
        return np.concatenate(self.chunks)

    def every(self, step: int) -> F64:
        """About every ``step``-th sample (for guessing units from the magnitudes)."""
        return np.concatenate([c[::step] for c in self.chunks]) if self.chunks else np.empty(0)

    def into(self, out: F64, factor: float) -> None:
        """``out[:] = factor * column``, block by block (``out`` may be a strided view)."""
        pos = 0
        for c in self.chunks:
            np.multiply(c, factor, out=out[pos : pos + c.shape[0]])
            pos += c.shape[0]


def _full(col: F64 | Chunked) -> F64:
    return np.asarray(col, dtype=np.float64)


def _sample(col: F64 | Chunked, n: int) -> F64:
    step = max(1, n // 100_000)
    return col.every(step) if isinstance(col, Chunked) else col[::step]


@dataclass
class Table:
    """What a format module hands to :func:`build`.

    ``names`` and ``arrays``: every numeric column of the file, (n,) each, in
    the file's order and units. ``headerless``: the columns have no names of
    their own (then ``names`` are their indices). ``units``: units the file
    states, by column name. ``kinds``: sensor kinds the file implies (an
    (n, 3) variable named ``gyroReading``), by column name. ``time_index``,
    ``time_unit``: a time column the format knows (ROS stamps in ns).
    ``rate``: a rate the file states (an R ``freq`` attribute), Hz.
    ``where(i)``: where sample ``i`` is in the file, for messages.
    ``owned``: the arrays are buffers the reader made (not a caller's memory
    nor a file's map), so the Recording may keep them without a copy.
    ``finite``: the reader knows every array holds only finite values (the
    text parser sees each one), so the timing report need not look.
    """

    path: str
    format: str
    names: list[str]
    arrays: list[F64 | Chunked]
    headerless: bool = False
    units: dict[str, str] = field(default_factory=dict)
    kinds: dict[str, Kind] = field(default_factory=dict)
    canonical: dict[str, str] = field(default_factory=dict)
    time_index: int | None = None
    time_unit: str | None = None
    rate: float | None = None
    where: Callable[[int], str] = field(default=lambda i: f"sample {i}")
    notes: list[str] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)
    owned: bool = False
    finite: bool = False


@dataclass
class _Pick:
    index: int
    name: str
    kind: Kind
    unit: str | None


def _index(table: Table, ref: str | int) -> int:
    if isinstance(ref, int) or (isinstance(ref, str) and ref.strip().isdigit()):
        i = int(ref)
        if not 0 <= i < len(table.names):
            raise MissingDataError(
                f"{table.path}: column {i} asked for; the file has {len(table.names)} "
                f"column(s), 0 to {len(table.names) - 1}"
            )
        return i
    for j, n in enumerate(table.names):
        if n == ref:
            return j
    low = ref.strip().lower()
    for j, n in enumerate(table.names):
        if n.strip().lower() == low or table.canonical.get(n) == low:
            return j
    for j, n in enumerate(table.names):
        r = recognise(n)
        if r is not None and r[1] == low:
            return j
    shown = ", ".join(repr(n) for n in table.names[:40])
    more = f" and {len(table.names) - 40} more" if len(table.names) > 40 else ""
    raise MissingDataError(
        f"{table.path}: no column {ref!r}; it has {shown}{more}; choose with columns="
    )


def _describe(table: Table, i: int) -> tuple[str, Kind, str | None]:
    n = table.names[i]
    unit = table.units.get(n)
    if n in table.canonical:
        canon = table.canonical[n]
        kind: Kind = table.kinds.get(n, "gyro" if canon.startswith("g") else "accel")
        return canon, kind, unit
    r = recognise(n)
    if r is not None:
        return r[1], r[0], unit or r[2]
    return n, table.kinds.get(n, "other"), unit


def _headerless_names(k: int) -> list[tuple[str, Kind]]:
    if k <= 3:
        return [("g" + "xyz"[j], "gyro") for j in range(k)]
    if k == 6:
        return [("g" + "xyz"[j], "gyro") for j in range(3)] + [
            ("a" + "xyz"[j], "accel") for j in range(3)
        ]
    return [(f"c{j}", "other") for j in range(k)]


def _looks_like_time(a: F64) -> bool:
    """A headerless first column is time when it (nearly) never decreases and does grow."""
    if a.size < 3 or not np.all(np.isfinite(a[: min(a.size, 1000)])):
        return False
    d = np.diff(a)
    return bool(np.count_nonzero(d >= 0) >= 0.99 * d.size and a[-1] > a[0] and np.any(d > 0))


def _refs(
    table: Table, columns: Any
) -> tuple[int | None, list[str | int] | None, dict[str, str | int] | None]:
    """(time column, column refs, {channel: column}) from the ``columns`` argument."""
    time_index = table.time_index
    if time_index is None and not table.headerless:
        time_index = next((j for j, n in enumerate(table.names) if recognise_time(n)[0]), None)
    if columns is None:
        return time_index, None, None
    if isinstance(columns, dict):
        mapping = dict(columns)
        for key in ("time", "t"):
            if key in mapping:
                time_index = _index(table, mapping.pop(key))
        return time_index, None, mapping
    if isinstance(columns, str | int):
        return time_index, [columns], None
    return time_index, list(columns), None


def _pick_headerless(
    table: Table, time_index: int | None, refs: list[str | int] | None
) -> tuple[list[_Pick], list[str]]:
    rest = [j for j in range(len(table.names)) if j != time_index]
    auto = dict(zip(rest, _headerless_names(len(rest)), strict=True))
    data = rest if refs is None else [_index(table, r) for r in refs]
    picks = []
    for i in data:
        name, kind = auto.get(i, (f"c{i}", "other"))
        picks.append(_Pick(i, name, kind, table.units.get(table.names[i])))
    notes = []
    if picks and refs is None:
        notes.append(
            "no column names in the file: channels taken as "
            f"{', '.join(p.name for p in picks)} (name them with columns=)"
        )
    return picks, notes


def _pick_named(
    table: Table, time_index: int | None, refs: list[str | int] | None
) -> tuple[list[_Pick], list[str]]:
    data = [j for j in range(len(table.names)) if j != time_index]
    if refs is not None:
        data = [_index(table, r) for r in refs]
    described = [(i, *_describe(table, i)) for i in data]
    notes = []
    if refs is None and any(k != "other" for _, _, k, _ in described):
        dropped = [table.names[i] for i, _, k, _ in described if k == "other"]
        described = [d for d in described if d[2] != "other"]
        if dropped:
            notes.append(
                f"left out column(s) that are neither gyro nor accelerometer: "
                f"{', '.join(dropped[:12])}{' ...' if len(dropped) > 12 else ''} "
                "(ask for them with columns=)"
            )
        described, twins = _one_per_name(table, described)
        if twins:
            notes.append(
                f"left out column(s) also read as a channel already taken: {', '.join(twins)} "
                "(ask for them with columns=)"
            )
        order: dict[str, int] = {"gyro": 0, "accel": 1, "other": 2}
        described.sort(key=lambda d: (order[d[2]], d[1]))  # gx, gy, gz, then ax, ay, az
    return [_Pick(i, n, k, u) for i, n, k, u in described], notes


def _one_per_name(
    table: Table, described: list[tuple[int, str, Kind, str | None]]
) -> tuple[list[tuple[int, str, Kind, str | None]], list[str]]:
    """One column per channel name, and the columns left out.

    A log written by ``imunoise denoise`` holds ``gx`` beside ``gx_kf`` and
    ``gx_pf``, all recognised as gx: the column named exactly like the
    channel is the channel. Where no column is named exactly so (``gyro_x``
    beside ``omega_x``), all are kept, and the reader refuses the clash,
    asking for ``columns=``.
    """
    exact = {d[1]: d[0] for d in described if table.names[d[0]].strip().lower() == d[1]}
    kept = [d for d in described if exact.get(d[1], d[0]) == d[0]]
    twins = [table.names[d[0]] for d in described if exact.get(d[1], d[0]) != d[0]]
    return kept, twins


def _pick(table: Table, columns: Any) -> tuple[int | None, list[_Pick], list[str]]:
    """(time column, channels, notes) of ``table`` for the ``columns`` argument."""
    time_index, refs, mapping = _refs(table, columns)
    notes: list[str] = []
    if time_index is None and table.headerless and len(table.arrays) > 1:
        taken = {_index(table, r) for r in [*(refs or []), *(mapping or {}).values()]}
        if 0 not in taken and _looks_like_time(_full(table.arrays[0])):
            time_index = 0
            notes.append("column 0 taken as time: it only grows (name the columns to change that)")
    if mapping is not None:
        picks = []
        for name, ref in mapping.items():
            i = _index(table, ref)
            r = recognise(name)
            _, kind_file, unit = _describe(table, i)
            picks.append(_Pick(i, r[1] if r else name, r[0] if r else kind_file, unit))
        return time_index, picks, notes
    chooser = _pick_headerless if table.headerless else _pick_named
    picks, more = chooser(table, time_index, refs)
    return time_index, picks, notes + more


def _parse_declared(text: str | None, kind: Kind) -> Unit | None:
    if text is None or kind == "other":
        return None
    try:
        return parse_unit(text, kind)
    except InvalidParameterError:
        return None


def _time_unit(raw: F64, declared: str | None, given: str | None) -> tuple[float, str, bool]:
    """(factor to s, unit name, guessed?)."""
    if given is not None:
        u = _TIME_ALIASES.get(given, given)
        if u not in TIME_UNITS:
            raise InvalidParameterError(
                f"unknown time unit {given!r}; use one of {', '.join(TIME_UNITS)}"
            )
        return TIME_UNITS[u], u, False
    if declared is not None:
        return TIME_UNITS[declared], declared, False
    d = np.diff(raw[: min(raw.size, 100_001)])
    d = d[d > 0]
    if d.size == 0:
        return 1.0, "s", True
    step = float(np.median(d))
    best = min(TIME_UNITS, key=lambda u: abs(math.log10(1.0 / (step * TIME_UNITS[u])) - 2.3))
    return TIME_UNITS[best], best, True


def _check_fill(fill: str) -> None:
    if fill not in FILLS:
        raise InvalidParameterError(f"unknown fill {fill!r}; choose one of {', '.join(FILLS)}")


def _check_rate(rate: float | None) -> None:
    if rate is not None and not (
        isinstance(rate, int | float) and math.isfinite(rate) and rate > 0
    ):
        raise InvalidParameterError(f"rate {rate!r} Hz is not a positive finite number")


def _units(
    table: Table, picks: list[_Pick], given: dict[str, Unit | None], notes: list[str]
) -> list[Unit | None]:
    """Each channel's unit: declared by the caller > stated in the file > guessed (warned)."""
    units: list[Unit | None] = []
    for p in picks:
        g = given.get(p.kind)
        units.append(g if g is not None else _parse_declared(p.unit, p.kind))
    kinds: tuple[Kind, ...] = ("gyro", "accel")
    for kind in kinds:
        undeclared = [j for j, p in enumerate(picks) if p.kind == kind and units[j] is None]
        if not undeclared:
            continue
        n = table.arrays[0].shape[0]
        sample = np.column_stack([_sample(table.arrays[picks[j].index], n) for j in undeclared])
        guess, why = guess_unit(kind, sample)
        option = "gyro_units" if kind == "gyro" else "accel_units"
        msg = (
            f"{table.path}: {kind} unit not given, guessed {guess.name} "
            f"({why}); give {option}= (--{option.replace('_', '-')}) to be sure"
        )
        warnings.warn(msg, GuessWarning, stacklevel=4)
        notes.append(msg)
        for j in undeclared:
            units[j] = guess
    return units


def adjacent_rows(cols: Sequence[Any]) -> F64 | None:
    """``cols`` as one (n, k) column-major view, when they are adjacent rows of one 2-D array.

    The core's text parser gives one ``(columns, n)`` block; when the
    channels are consecutive columns of the file (``t, gx, ..., az``), the
    block's rows ``.T`` are the channels, with no copy. None otherwise.
    """
    if not cols or not isinstance(cols[0], np.ndarray):
        return None
    first = cols[0]
    base = first.base
    if not isinstance(base, np.ndarray) or base.ndim != 2 or base.shape[1] != first.shape[0]:
        return None
    i0, rem = divmod(first.ctypes.data - base.ctypes.data, base.strides[0])
    if rem or not 0 <= i0 <= base.shape[0] - len(cols):
        return None
    for j, c in enumerate(cols):
        # Row i0 + j of the block itself (numpy reports the owner as every view's base).
        if not isinstance(c, np.ndarray) or c.base is not base:
            return None
        if c.ctypes.data != base[i0 + j].ctypes.data:
            return None
    view: F64 = base[i0 : i0 + len(cols)].T
    return view


def _values(
    table: Table, picks: list[_Pick], units: list[Unit | None]
) -> tuple[F64, list[Channel]]:
    """The (n, k) SI samples and their channels."""
    n = table.arrays[0].shape[0]
    # The reader's own block (not a caller's array): its rows may become the values.
    values = adjacent_rows([table.arrays[p.index] for p in picks]) if table.owned else None
    in_place = values is not None
    if values is None:
        values = np.empty((n, len(picks)), dtype=np.float64, order="F")  # channels contiguous
    channels = []
    for j, (p, u) in enumerate(zip(picks, units, strict=True)):
        col = table.arrays[p.index]
        source = table.names[p.index]
        if in_place:
            if u is not None and u.factor != 1.0:
                values[:, j] *= u.factor
        elif isinstance(col, Chunked):
            col.into(values[:, j], 1.0 if u is None else u.factor)
        elif u is None:
            values[:, j] = col
        else:
            np.multiply(col, u.factor, out=values[:, j])
        if u is None:
            channels.append(Channel(p.name, p.kind, p.unit or "", p.unit or "", source))
        else:
            channels.append(Channel(p.name, p.kind, si_unit(p.kind), u.name, source))
    names = [c.name for c in channels]
    if len(set(names)) != len(names):
        dup = sorted({x for x in names if names.count(x) > 1})
        raise InvalidParameterError(
            f"{table.path}: channel name(s) {', '.join(dup)} given to more than one column; "
            "choose the columns with columns="
        )
    return values, channels


def _bad_stamp(table: Table, time_index: int, i: int, value: float) -> ReadError:
    """The error for a non-finite timestamp ``value`` at sample ``i``."""
    return ReadError(
        f"{table.path}: timestamp at {table.where(i)} (column "
        f"{table.names[time_index]!r}) is {value}; fix the log or leave the time "
        "column out (columns=..., with rate=)"
    )


def _time_factor(
    table: Table, time_index: int, time_unit: str | None, raw: F64, notes: list[str]
) -> float:
    """The factor to seconds of the time column (given > stated > guessed from ``raw``)."""
    declared = table.time_unit if table.time_index == time_index else None
    if declared is None:
        declared = recognise_time(table.names[time_index])[1]
    factor, tu, guessed = _time_unit(raw, declared, time_unit)
    if guessed:  # detected, not warned: the steps leave little doubt (see _time_unit)
        notes.append(
            f"time unit of column {table.names[time_index]!r}: {tu}, detected from its steps "
            "(the rate nearest 200 Hz); give time_unit= (--time-unit) to say otherwise"
        )
    return factor


def _time(
    table: Table, time_index: int, time_unit: str | None, notes: list[str]
) -> tuple[F64, StepSummary]:
    """The time column in seconds (its unit given > stated > guessed, warned), and its steps."""
    raw = _full(table.arrays[time_index])
    summary = step_summary(raw)
    if summary.first_nonfinite is not None:
        i = summary.first_nonfinite
        raise _bad_stamp(table, time_index, i, raw[i])
    factor = _time_factor(table, time_index, time_unit, raw, notes)
    if factor == 1.0:  # the reader's own array: no copy needed, the Recording freezes it
        own = table.owned or isinstance(table.arrays[time_index], Chunked)
        return (raw if own else raw.copy()), summary
    time = raw * factor
    return time, step_summary(time)


def _rate(
    table: Table,
    time: F64 | None,
    summary: StepSummary | None,
    rate: float | None,
    notes: list[str],
) -> tuple[float, str]:
    """(nominal rate, where it came from): given > stated in the file > median step."""
    if time is None or summary is None:
        return rate_of_steps(table, None, rate, notes)
    return rate_of_steps(table, _median_step(table, time, summary, rate), rate, notes)


def _median_step(table: Table, time: F64, summary: StepSummary, rate: float | None) -> float:
    """The median positive step of ``time`` (s), or a step that gives the same rate and notes.

    When every step is positive, the median lies between the smallest and
    the largest. What :func:`rate_of_steps` makes of a step (``1 / step``
    to 9 digits, or whether a given rate is within 5 % of ``1 / step``) is
    monotone in it, so when both extremes give the same, every step between
    them does, the median too: the smallest is returned and no median (a
    sort of the steps) is taken. Otherwise the median of the steps above 0;
    NaN if there is none.
    """
    lo, hi = summary.min, summary.max
    if summary.steps and lo > 0:
        if rate is not None:
            same = abs(lo * rate - 1.0) <= 0.05 and abs(hi * rate - 1.0) <= 0.05
        else:
            same = table.rate is not None or f"{1.0 / lo:.9g}" == f"{1.0 / hi:.9g}"
        if same:
            return lo
    dt = np.diff(time)
    pos = dt[dt > 0]
    return float(np.median(pos)) if pos.size else math.nan


def rate_of_steps(
    table: Table, median: float | None, rate: float | None, notes: list[str]
) -> tuple[float, str]:
    """:func:`_rate` from the median positive step (None: no timestamps; NaN: none positive)."""
    if median is None:
        if rate is not None:
            return rate, "given"
        if table.rate is not None:
            return table.rate, "file"
        raise ReadError(
            f"{table.path}: no timestamps and no rate in the file; give the sample rate "
            "with rate= (--rate HZ)"
        )
    if rate is not None:
        if not math.isnan(median) and abs(median * rate - 1.0) > 0.05:
            msg = (
                f"{table.path}: the rate given, {rate:g} Hz, is not that of the timestamps "
                f"({1.0 / median:.6g} Hz, median step)"
            )
            warnings.warn(msg, UserWarning, stacklevel=5)
            notes.append(msg)
        return rate, "given"
    if table.rate is not None:
        return table.rate, "file"
    if math.isnan(median):
        raise ReadError(
            f"{table.path}: the timestamps never advance, so they give no rate; "
            "give it with rate= (--rate HZ)"
        )
    return float(f"{1.0 / median:.9g}"), "timestamps"  # no float noise in the rate


def backward_error(table: Table, i: int, before: float, after: float, count: int) -> TimestampError:
    """The error for ``count`` backward steps, the first from sample ``i`` (``before`` s) on."""
    return TimestampError(
        f"{table.path}: timestamps go backwards at {table.where(i + 1)} "
        f"({before:.9g} s, then {after:.9g} s; {count} such step(s)); "
        "fix the log, or read it with fill='drop' (--fill drop) to drop those samples"
    )


def _refuse_backward(table: Table, time: F64, dt: F64) -> None:
    back = dt < 0
    if back.any():
        i = int(np.argmax(back))
        raise backward_error(table, i, time[i], time[i + 1], int(back.sum()))


def build(
    table: Table,
    *,
    columns: Any = None,
    rate: float | None = None,
    gyro_units: str | None = None,
    accel_units: str | None = None,
    time_unit: str | None = None,
    fill: str = "keep",
) -> Recording:
    """The :class:`~imunoise.recording.Recording` of ``table`` (see :func:`imunoise.read`)."""
    _check_fill(fill)
    _check_rate(rate)
    given = {
        "gyro": None if gyro_units is None else parse_unit(gyro_units, "gyro"),
        "accel": None if accel_units is None else parse_unit(accel_units, "accel"),
    }
    if not table.arrays or table.arrays[0].shape[0] == 0:
        raise ReadError(f"{table.path}: no samples in the file")
    time_index, picks, notes = _pick(table, columns)
    notes = table.notes + notes
    if not picks:
        raise MissingDataError(
            f"{table.path}: no channel to read (columns: {', '.join(table.names)}); "
            "choose with columns="
        )
    units = _units(table, picks, given, notes)
    values, channels = _values(table, picks, units)
    # Finite values stay finite under a factor of at most 1 (|v * f| <= |v|).
    finite = table.finite and all(u is None or abs(u.factor) <= 1.0 for u in units)
    stamps, summary = (None, None)
    if time_index is not None:
        stamps, summary = _time(table, time_index, time_unit, notes)
    nominal, rate_source = _rate(table, stamps, summary, rate, notes)
    if stamps is None:
        time = np.arange(values.shape[0], dtype=np.float64) / nominal
    else:
        time = stamps
        if fill == "keep" and summary is not None and summary.backward:
            _refuse_backward(table, time, np.diff(time))
    actions: list[str] = []
    if fill != "keep":
        summary, finite = None, False
        time, values, actions = fill_samples(time, values, nominal, fill, table.where)
        if time.shape[0] == 0:
            raise ReadError(f"{table.path}: no sample left after fill={fill!r}")
    names = [c.name for c in channels]
    timing = analyse_timing(
        time,
        values,
        names,
        nominal,
        rate_source=rate_source,
        timestamps=stamps is not None,
        actions=actions,
        summary=summary,
        finite=finite,
    )
    meta = dict(table.meta)
    if time_index is not None:
        meta.setdefault("time_column", table.names[time_index])
    return Recording(
        time,
        values,
        tuple(channels),
        float(nominal),
        timing,
        source=table.path,
        format=table.format,
        notes=tuple(notes + actions),
        meta=meta,
    )


def parse_columns(text: str | None) -> list[str | int] | dict[str, str | int] | None:
    """``--columns`` text: ``1,2,3``, ``gx,gy``, or ``time=0,gx=1,gy=Gyro Y`` (0-based indices)."""
    if text is None or not text.strip():
        return None

    def ref(s: str) -> str | int:
        s = s.strip()
        return int(s) if s.isdigit() else s

    parts = [p for p in text.split(",") if p.strip()]
    if any("=" in p for p in parts):
        out: dict[str, str | int] = {}
        for p in parts:
            if "=" not in p:
                raise InvalidParameterError(
                    f"--columns {text!r}: write either all NAME=COLUMN or none (at {p!r})"
                )
            k, v = p.split("=", 1)
            out[k.strip()] = ref(v)
        return out
    return [ref(p) for p in parts]


_RATE_KEYS = ("fs", "fs_hz", "rate", "rate_hz", "freq", "frequency", "sample_rate", "samplerate")
_LSB = re.compile(r"^(?P<prefix>.+?)_lsb_(?P<unit>.+)$")
_LSB_UNITS = {"dps": "deg/s", "rads": "rad/s", "g": "g", "mg": "mg", "mps2": "m/s^2"}


def _scalars(variables: Mapping[str, Any]) -> tuple[float | None, dict[str, str]]:
    """(rate, {name prefix: counts unit}) from the scalar variables."""
    rate: float | None = None
    lsb: dict[str, str] = {}
    for key, value in variables.items():
        a = np.asarray(value)
        if a.dtype.kind not in "biuf" or a.size != 1:
            continue
        v = float(a.reshape(-1)[0])
        low = key.lower().rsplit(".", 1)[-1]  # a struct's field counts too
        if low in _RATE_KEYS and v > 0:
            rate = v
        m = _LSB.match(low)
        if m:
            u = _LSB_UNITS.get(m.group("unit"), m.group("unit").replace("_", "/"))
            lsb[m.group("prefix")] = f"counts:{v!r}{u}"
    return rate, lsb


def _arrays(
    variables: Mapping[str, Any], *, transpose_wide: bool
) -> tuple[dict[str, np.ndarray[Any, Any]], list[str]]:
    """The 1-D and 2-D numeric variables, (n, k) each, and notes on transposing."""
    arrays: dict[str, np.ndarray[Any, Any]] = {}
    notes: list[str] = []
    for key, value in variables.items():
        a = np.asarray(value)
        if a.dtype.kind not in "biuf" or a.size == 1 or a.ndim not in (1, 2):
            continue
        wide = a.ndim == 2 and a.shape[0] in (1, 3, 6) and a.shape[1] > 10 * a.shape[0]
        if wide and transpose_wide:
            a = a.T
            notes.append(f"variable {key!r} transposed: its rows are taken as channels")
        arrays[key] = a[:, 0] if a.ndim == 2 and a.shape[1] == 1 else a
    return arrays, notes


def table_from_variables(
    path: str,
    fmt: str,
    variables: Mapping[str, Any],
    *,
    transpose_wide: bool = True,
) -> Table:
    """A :class:`Table` of named arrays (the variables of a .npz, .mat or R file).

    A scalar named like a rate (``fs``, ``fs_hz``, ``rate``, ``freq``, ...) is
    the rate, Hz; a scalar ``PREFIX_lsb_UNIT`` (``gyro_lsb_dps = 0.05``)
    declares the arrays whose name starts with PREFIX as counts of that size.
    A 1-D array is one column; an (n, k) array gives k columns
    ``name[0]``..``name[k-1]``, taken as gyro (accelerometer) axes when k is 3
    and the name says gyro/omega/angular (acc). A (3, n) or (6, n) array
    (MATLAB's habit) is transposed. The arrays of the most common length
    (that of the gyro and accelerometer arrays first) make the table.
    """
    rate, lsb = _scalars(variables)
    arrays, notes = _arrays(variables, transpose_wide=transpose_wide)
    if not arrays:
        raise MissingDataError(
            f"{path}: no numeric array in the file (variables: {', '.join(variables) or 'none'})"
        )
    lengths = [a.shape[0] for k, a in arrays.items() if _kind_of_word(k)] or [
        a.shape[0] for a in arrays.values()
    ]
    n = max(set(lengths), key=lengths.count)
    t = Table(path=path, format=fmt, names=[], arrays=[], rate=rate, notes=notes)
    left_out = [k for k, a in arrays.items() if a.shape[0] != n]
    if left_out:
        t.notes.append(f"left out variable(s) of another length than {n}: {', '.join(left_out)}")
    single = [k for k, a in arrays.items() if a.shape[0] == n]
    if len(single) == 1 and arrays[single[0]].ndim == 2 and not _kind_of_word(single[0]):
        t.headerless = True
    for key in single:
        a = arrays[key]
        unit = next((u for pre, u in lsb.items() if key.lower().startswith(pre)), None)
        cols = [a] if a.ndim == 1 else [a[:, j] for j in range(a.shape[1])]
        word = _kind_of_word(key) if a.ndim == 2 else None
        for j, col in enumerate(cols):
            name = key if a.ndim == 1 else (f"column {j}" if t.headerless else f"{key}[{j}]")
            t.names.append(name)
            t.arrays.append(np.asarray(col, dtype=np.float64))
            if unit is not None:
                t.units[name] = unit
            if word is not None and a.shape[1] == 3:
                t.kinds[name] = word
                t.canonical[name] = ("g" if word == "gyro" else "a") + "xyz"[j]
    t.meta["variables"] = {k: list(np.shape(v)) for k, v in arrays.items()}
    return t
