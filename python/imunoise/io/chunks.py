"""Logs read chunk by chunk: a :class:`ChunkSource` per file, for the streaming analyses.

:func:`chunk_source` takes the options :func:`imunoise.read` takes and
returns a :class:`ChunkSource`: the channels the log holds (names, kinds,
SI units), its rate when given or stated, and, each time it is called, a
fresh iterator over the log from the start, as ``(rows, channels)``
float64 chunks in SI. :meth:`ChunkSource.timed` yields ``(time, values)``
pairs, time in seconds (``None`` for a log without timestamps). The file is
only read, never written. Memory holds one chunk, plus the *head*: the
first :data:`HEAD` rows, read once to settle the layout.

The layout is settled from the head by the code :func:`imunoise.read` uses
(:mod:`imunoise.io._common`): the columns picked, the units (declared >
stated in the file > guessed; a guess is made from the head, where
``read`` samples the whole log), the time unit (guessed from the first
100 001 steps, as ``read`` does), a headerless first column taken as time
when it only grows (judged on the head). Each chunk is converted to SI by
the same per-element products as ``read``, so the samples equal
``imunoise.read(path).values`` exactly; :mod:`imunoise.io.stream_timing`
checks the timestamps as they pass.

How each format is read (:data:`STREAMED`):

==========  ===============================================================
text        the core's parallel parser, one block of text at a time
            (:func:`.text.iter_columns`; pyarrow's streaming reader for quoted
            data), laid out by :func:`.text.sniff` as ``read`` does
npy         plain reads of ``rows`` rows (C or Fortran order)
parquet     :meth:`pyarrow.parquet.ParquetFile.iter_batches`, only the
            columns picked
rosbag1/2   rosbags, message by message, batched ``rows`` (at most
            :data:`BAG_ROWS`) messages a chunk; the head is the first
            :data:`BAG_HEAD` messages (header stamps all zero there: the
            receive times are used, where read() looks at every stamp)
ulog        pyulog parses the whole file: the topic's fields are loaded (as
            float64, as :func:`imunoise.read` has them) and handed out in
            slices
mat         v7.3 (HDF5): h5py dataset slices; v4-v7 files are loaded whole
            by scipy and handed out in slices
==========  ===============================================================

``fill`` other than ``"keep"`` is not streamed (interpolation resamples the
whole log), nor are ``.npz``, R, MDF and CAN logs: read those with
:func:`imunoise.read`.

>>> import tempfile, pathlib, numpy as np, imunoise
>>> from imunoise.io.chunks import chunk_source
>>> p = pathlib.Path(tempfile.mkdtemp()) / "gyro.npy"
>>> np.save(p, np.full((1000, 3), 0.01))
>>> src = chunk_source(p, rate=100.0, gyro_units="deg/s", rows=400)
>>> src.names, [c.shape for c in src()]
(('gx', 'gy', 'gz'), [(400, 3), (400, 3), (200, 3)])
>>> rec = imunoise.read(p, rate=100.0, gyro_units="deg/s")
>>> bool((np.concatenate(list(src())) == rec.values).all())
True
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from imunoise.errors import InvalidParameterError, MissingDataError, ReadError
from imunoise.io import detect, parse_columns
from imunoise.io._common import (
    Chunked,
    Table,
    _check_rate,
    _pick,
    _time_factor,
    _units,
    _values,
    adjacent_rows,
    table_from_variables,
)
from imunoise.units import parse_unit

if TYPE_CHECKING:
    import os
    from collections.abc import Callable, Generator, Iterator, Mapping, Sequence
    from typing import BinaryIO

    from imunoise.recording import Channel

__all__ = [
    "BAG_HEAD",
    "BAG_ROWS",
    "HEAD",
    "ROWS",
    "STREAMED",
    "ChunkSource",
    "chunk_source",
    "float64_bytes",
]

F64 = npt.NDArray[np.float64]

HEAD = 1 << 17
"""Rows read first to settle the layout (more than the 100 001 steps the time unit is read from)."""

ROWS = 1 << 16
"""Default rows a chunk."""

BAG_ROWS = 1 << 16
"""Most messages a bag chunk holds (they pass through Python tuples first)."""

BAG_HEAD = 4096
"""Messages a bag's head holds (its units are the message's; only zero stamps are judged)."""

STREAMED = ("text", "npy", "mat", "parquet", "rosbag1", "rosbag2", "ulog")
"""The formats :func:`chunk_source` reads chunk by chunk."""


@dataclass(frozen=True)
class _Plan:
    """A format's part: the head as a Table, the raw column blocks, the row count if known."""

    head: Table
    blocks: Callable[[list[int]], Iterator[list[F64]]]
    rows: int | None


@dataclass(frozen=True)
class ChunkSource:
    """One log, read chunk by chunk in SI; ``source()`` is a fresh iterator over its values.

    ``channels``: what each column is (name, kind, SI unit, unit in the
    file). ``rate``: the rate given or stated in the file, Hz (None: from
    the timestamps, known after a pass, see
    :class:`~imunoise.io.stream_timing.TimingScan`). ``rows``: the row count
    when the file says it up front (None for text). ``size``: bytes on disk.
    ``notes``: what was guessed or left out, as :attr:`Recording.notes`.

    How the chunks are made: ``blocks(columns)`` iterates over the file's
    raw columns (by index in ``table.names``) from the start;
    ``time_index`` is the time column (None: none), ``time_factor`` its
    factor to seconds, ``picks`` the channels' columns and ``factors``
    their factors to SI (None: kept as they are, "other" channels).
    """

    path: str
    format: str
    channels: tuple[Channel, ...]
    rate: float | None
    rate_source: str | None
    rows: int | None
    size: int
    notes: tuple[str, ...]
    meta: Mapping[str, Any]
    table: Table = field(repr=False)  # the head's layout (no arrays): names, where, units
    time_index: int | None = field(repr=False, default=None)
    time_factor: float = field(repr=False, default=1.0)
    picks: tuple[int, ...] = field(repr=False, default=())
    factors: tuple[float | None, ...] = field(repr=False, default=())
    blocks: Callable[[list[int]], Iterator[list[F64]]] | None = field(repr=False, default=None)

    @property
    def given_rate(self) -> float | None:
        """The rate given by the caller (not the one stated in the file), Hz."""
        return self.rate if self.rate_source == "given" else None

    @property
    def names(self) -> tuple[str, ...]:
        """The channel names, in column order."""
        return tuple(c.name for c in self.channels)

    def timed(self) -> Iterator[tuple[F64 | None, F64]]:
        """``(time (r,) s or None, values (r, k) SI)`` chunks over the whole log."""
        assert self.blocks is not None
        timed = self.time_index is not None
        cols = [self.time_index, *self.picks] if timed else list(self.picks)
        for block in self.blocks([c for c in cols if c is not None]):
            t = None
            raw = block
            if timed:
                t = block[0] if self.time_factor == 1.0 else block[0] * self.time_factor
                raw = block[1:]
            if all(f in (None, 1.0) for f in self.factors):
                view = adjacent_rows(raw)
                if view is not None:  # SI already, and adjacent rows of one block: no copy
                    yield t, view
                    continue
            # Column-major: each channel written (and later read) contiguously.
            values = np.empty((raw[0].shape[0], len(raw)), dtype=np.float64, order="F")
            for j, (col, factor) in enumerate(zip(raw, self.factors, strict=True)):
                if factor is None:
                    values[:, j] = col
                else:
                    np.multiply(col, factor, out=values[:, j])
            yield t, values

    def __call__(self) -> Iterator[F64]:
        """The ``(r, k)`` SI chunks, from the start (what :func:`imunoise.allan_stream` takes)."""
        return (v for _, v in self.timed())


def _gather(blocks: Iterator[list[F64]], width: int) -> list[F64 | Chunked]:
    """The first :data:`HEAD` rows (or all) of ``blocks``, one array a column."""
    parts: list[list[F64]] = [[] for _ in range(width)]
    got = 0
    for b in blocks:
        for j, c in enumerate(b):
            parts[j].append(c)
        got += b[0].shape[0] if b else 0
        if got >= HEAD:
            break
    if hasattr(blocks, "close"):
        blocks.close()
    return [np.concatenate(p) if p else np.empty(0) for p in parts]


def _sliced(table: Table, rows: int) -> _Plan:
    """A table read whole, handed out ``rows`` rows at a time."""
    n = table.arrays[0].shape[0] if table.arrays else 0

    def blocks(cols: list[int]) -> Iterator[list[F64]]:
        arrays = [np.asarray(table.arrays[c], dtype=np.float64) for c in cols]
        for i in range(0, n, rows):
            yield [a[i : i + rows] for a in arrays]

    return _Plan(table, blocks, n)


# -- npy -------------------------------------------------------------------------------------


def _npy_header(f: BinaryIO) -> tuple[tuple[int, ...], bool, np.dtype[Any]]:
    """``(shape, fortran_order, dtype)`` of the ``.npy`` file open at its start in ``f``.

    Leaves ``f`` at the first byte of the data; ValueError when it is no
    ``.npy`` header.
    """
    version = np.lib.format.read_magic(f)
    read = (
        np.lib.format.read_array_header_1_0
        if version == (1, 0)
        else np.lib.format.read_array_header_2_0
    )
    return read(f)


def _npy(path: Path, rows: int) -> _Plan:
    with path.open("rb") as f:
        try:
            shape, fortran, dtype = _npy_header(f)
        except ValueError as e:
            raise ReadError(f"{path}: not a readable NumPy file ({e}); is it truncated?") from None
        offset = f.tell()
    if dtype.hasobject:
        raise ReadError(
            f"{path}: holds Python objects (pickled), which imunoise does not load; "
            "save plain numeric arrays"
        )
    if dtype.names or dtype.kind not in "biuf" or len(shape) not in (1, 2):
        raise InvalidParameterError(
            f"{path}: a {dtype} array of shape {shape} is not streamed (only plain numeric "
            "(n,) or (n, k) arrays are); read it whole with imunoise.read"
        )
    n = int(shape[0])
    width = 1 if len(shape) == 1 else int(shape[1])
    if n == 0:
        raise ReadError(f"{path}: an empty array, no samples")
    item = dtype.itemsize
    if path.stat().st_size < offset + n * width * item:
        raise ReadError(
            f"{path}: not a readable NumPy file (the data are cut short); is it truncated?"
        )

    def blocks(cols: list[int]) -> Iterator[list[F64]]:
        with path.open("rb") as f:
            for i in range(0, n, rows):
                r = min(rows, n - i)
                if fortran and width > 1:
                    out = []
                    for c in cols:
                        f.seek(offset + (c * n + i) * item)
                        out.append(np.fromfile(f, dtype=dtype, count=r).astype(np.float64))
                    yield out
                    continue
                f.seek(offset + i * width * item)
                block = np.fromfile(f, dtype=dtype, count=r * width).reshape(r, width)
                yield [block[:, c].astype(np.float64) for c in cols]

    head_cols = _gather(blocks(list(range(width))), width)
    head = Table(
        path=str(path),
        format="npy",
        names=[f"column {j}" for j in range(width)],
        arrays=list(head_cols),
        headerless=True,
        where=lambda i: f"row {i}",
    )
    return _Plan(head, blocks, n)


# -- parquet ---------------------------------------------------------------------------------


def _parquet(path: Path, rows: int) -> _Plan:
    import pyarrow as pa  # noqa: PLC0415
    import pyarrow.parquet as pq  # noqa: PLC0415

    from imunoise.io import parquet  # noqa: PLC0415

    errors = (pa.ArrowInvalid, pa.ArrowIOError, OSError)
    # Without pre-buffering, and with buffered column reads, a pass holds a
    # few MB of pyarrow's memory, not whole row groups (measured: 300 MB).
    opts: dict[str, Any] = {"pre_buffer": False, "buffer_size": 1 << 20}
    try:
        pf = pq.ParquetFile(path, **opts)
        batches = []
        got = 0
        for b in pf.iter_batches(batch_size=rows):
            batches.append(b)
            got += b.num_rows
            if got >= HEAD:
                break
        head = parquet.table_of(path, pa.Table.from_batches(batches, schema=pf.schema_arrow))
        total = pf.metadata.num_rows
    except errors as e:
        raise parquet.corrupt(path, e) from None

    def blocks(cols: list[int]) -> Iterator[list[F64]]:
        want = [head.names[c] for c in cols]
        try:
            for b in pq.ParquetFile(path, **opts).iter_batches(batch_size=rows, columns=want):
                out = []
                for w in want:
                    got = parquet.column_array(pa.chunked_array([b.column(w)]))
                    assert got is not None  # numeric: the head said so
                    out.append(got[0])
                yield out
        except errors as e:
            raise parquet.corrupt(path, e) from None

    return _Plan(head, blocks, total)


# -- ROS bags --------------------------------------------------------------------------------


def _bag_batches(
    path: Path, topic: str | None, rows: int, info: dict[str, Any]
) -> Generator[list[tuple[Any, ...]], None, None]:
    """The Imu messages of the topic, ``rows`` a list (see :func:`.rosbag.imu_rows`)."""
    from imunoise.io import rosbag  # noqa: PLC0415

    batch: list[tuple[Any, ...]] = []
    for r in rosbag.imu_rows(path, topic, info):
        batch.append(r)
        if len(batch) == rows:
            yield batch
            batch = []
    if batch:
        yield batch


def _bag(path: Path, topic: str | None, rows: int) -> _Plan:
    from imunoise.io import rosbag  # noqa: PLC0415

    info: dict[str, Any] = {}
    first: list[tuple[Any, ...]] = []
    # Units and the time unit are the message's: a short head settles the layout.
    it = _bag_batches(path, topic, min(rows, BAG_HEAD), info)
    for b in it:
        first.extend(b)
        if len(first) >= min(HEAD, BAG_HEAD):
            break
    it.close()
    if not first:
        raise ReadError(f"{path}: topic {info['topic']} holds no message")
    stamps = np.array([r[0] for r in first], dtype=np.int64)
    received = not stamps.any()  # every stamp zero (judged on the head): receive times
    key = 1 if received else 0
    t0 = int(first[0][key])
    notes = [rosbag.ZERO_STAMPS] if received else []

    def convert(batch: list[tuple[Any, ...]]) -> list[F64]:
        t = (np.array([r[key] for r in batch], dtype=np.int64) - t0).astype(np.float64)
        axes = np.array([r[2:] for r in batch], dtype=np.float64)
        return [t, *(axes[:, j] for j in range(6))]

    head = rosbag.imu_table(path, info, np.column_stack(convert(first)), t0, notes)

    def blocks(cols: list[int]) -> Iterator[list[F64]]:
        for b in _bag_batches(path, topic, rows, {}):
            c = convert(b)
            yield [c[j] for j in cols]

    return _Plan(head, blocks, info["topics"][info["topic"]][1])


# -- MATLAB ----------------------------------------------------------------------------------


def _mat(path: Path, topic: str | None, rows: int) -> _Plan:
    from imunoise.io import matlab  # noqa: PLC0415

    with path.open("rb") as f:
        head = f.read(520)
    if not (head[512:520] == matlab.HDF5 or head.startswith(matlab.HDF5)):
        t = matlab.read_table(path, topic)
        return _sliced(t, rows)
    return _mat73(path, topic, rows)


class _Mat73Layout:
    """Stand-ins of a v7.3 file's datasets, for :func:`_mat73`.

    Each numeric 1-D or 2-D dataset gets an array of its shape, as
    :func:`imunoise.io.matlab._v73` would hand it over, that takes no memory:
    a broadcast row of codes, one a column, so the table's columns tell
    which dataset and column they came from.
    """

    def __init__(self) -> None:
        self.stand_ins: dict[str, Any] = {}
        self.codes: dict[float, tuple[str, str, int | None, int]] = {}

    def visit(self, name: str, node: Any) -> None:
        import h5py  # noqa: PLC0415

        if name.startswith("#") or not isinstance(node, h5py.Dataset):
            return
        if node.dtype.kind not in "biuf" or node.ndim not in (1, 2):
            return
        key = name.replace("/", ".")
        shape = node.shape
        if node.size == 1:  # scalars (fs, lsb) are read whole
            self.stand_ins[key] = node[()]
            return
        flips = 1 if ("MATLAB_class" in node.attrs and node.ndim == 2) else 0
        seen = shape[::-1] if flips else shape
        wide = len(seen) == 2 and seen[0] in (1, 3, 6) and seen[1] > 10 * seen[0]
        rows_on_disk = (flips + wide) % 2 if node.ndim == 2 else 0  # each flip swaps the axes
        base = float(len(self.codes) + 1) * 1000.0
        if node.ndim == 1:
            self.codes[base] = (key, name, None, 0)
            self.stand_ins[key] = np.broadcast_to(base, shape)
            return
        k = shape[1 - rows_on_disk]
        for j in range(k):
            self.codes[base + j] = (key, name, j, rows_on_disk)
        stand = np.broadcast_to(base + np.arange(k, dtype=np.float64), (shape[rows_on_disk], k))
        self.stand_ins[key] = stand.T if wide else stand


def _mat73(path: Path, topic: str | None, rows: int) -> _Plan:
    """A v7.3 file: its datasets' shapes lay the table out, h5py slices of them fill it.

    The layout is made by :func:`~imunoise.io._common.table_from_variables`
    on :class:`_Mat73Layout`'s stand-ins, so it picks, names and transposes
    the variables exactly as for a file read whole.
    """
    import h5py  # noqa: PLC0415

    from imunoise.io import matlab  # noqa: PLC0415

    found = _Mat73Layout()
    try:
        with h5py.File(path, "r") as f:
            f.visititems(found.visit)
    except (OSError, KeyError, ValueError) as e:
        raise matlab.corrupt73(path, e) from None
    layout = table_from_variables(str(path), "mat", matlab.chosen(path, found.stand_ins, topic))
    layout.where = lambda i: f"row {i}"
    n = layout.arrays[0].shape[0] if layout.arrays else 0
    sources = [found.codes[float(np.asarray(a)[0])] for a in layout.arrays]

    def blocks(cols: list[int]) -> Iterator[list[F64]]:
        with h5py.File(path, "r") as f:
            for i in range(0, n, rows):
                j = min(n, i + rows)
                cache: dict[str, Any] = {}
                out = []
                for c in cols:
                    _, name, col, rows_on_disk = sources[c]
                    if name not in cache:
                        ds: Any = f[name]
                        cache[name] = ds[i:j] if rows_on_disk == 0 else ds[:, i:j].T
                    a = cache[name]
                    out.append(np.asarray(a if col is None else a[:, col], dtype=np.float64))
                yield out

    width = len(layout.names)
    head = dataclasses.replace(layout, arrays=_gather(blocks(list(range(width))), width))
    return _Plan(head, blocks, n)


# -- text ------------------------------------------------------------------------------------


def _text(path: Path, rows: int) -> _Plan:
    """Delimited text through the core's block parser (:func:`.text.iter_columns`)."""
    from imunoise.io import text  # noqa: PLC0415

    layout = text.sniff(path)
    width = len(text.kept(layout))
    # About ``rows`` rows of text a block (16 bytes a field), at least 4 MiB.
    size = max(1 << 22, rows * 16 * width)

    def blocks(cols: list[int]) -> Iterator[list[F64]]:
        _, parts = text.iter_columns(path, block=size, layout=layout)
        for b in parts:
            yield [b[c] for c in cols]

    head_cols = _gather(blocks(list(range(width))), width)
    if not head_cols or head_cols[0].shape[0] == 0:
        what = "a header only" if layout["names"] is not None else "no data lines"
        raise ReadError(f"{path}: {what}, no samples; give a log with samples")
    return _Plan(text.table_of(path, layout, head_cols), blocks, None)


# -- the source ------------------------------------------------------------------------------


def _plan(p: Path, fmt: str, topic: str | None, rows: int) -> _Plan:
    if fmt == "npy":
        return _npy(p, rows)
    if fmt == "parquet":
        return _parquet(p, rows)
    if fmt in ("rosbag1", "rosbag2"):
        return _bag(p, topic, min(rows, BAG_ROWS))
    if fmt == "ulog":
        from imunoise.io import ulog  # noqa: PLC0415

        return _sliced(ulog.read_table(p, topic), rows)
    if fmt == "mat":
        return _mat(p, topic, rows)
    return _text(p, rows)


def chunk_source(
    path: str | os.PathLike[str],
    *,
    format: str | None = None,  # noqa: A002  (read()'s word)
    topic: str | None = None,
    columns: Sequence[str | int] | Mapping[str, str | int] | str | None = None,
    rate: float | None = None,
    gyro_units: str | None = None,
    accel_units: str | None = None,
    time_unit: str | None = None,
    fill: str = "keep",
    rows: int = ROWS,
) -> ChunkSource:
    """The :class:`ChunkSource` of the log at ``path``, with :func:`imunoise.read`'s options.

    ``rows``: rows a chunk (Parquet batches, bag messages, npy/MAT slices;
    text comes in pyarrow's blocks of about that size). Raises what
    :func:`imunoise.read` raises for the same file and options (as far as
    the head shows: a timestamp problem further on is found as the chunks
    pass, by :class:`~imunoise.io.stream_timing.TimingScan`), and
    :class:`~imunoise.errors.InvalidParameterError` for what is not
    streamed (a format outside :data:`STREAMED`, ``fill`` other than keep).
    """
    p = Path(path)
    fmt = _streamed_format(p, format, fill, rows)
    _check_rate(rate)
    given = {
        "gyro": None if gyro_units is None else parse_unit(gyro_units, "gyro"),
        "accel": None if accel_units is None else parse_unit(accel_units, "accel"),
    }
    if isinstance(columns, str):
        columns = parse_columns(columns)
    plan = _plan(p, fmt, topic, rows)
    head = plan.head
    if not head.arrays or head.arrays[0].shape[0] == 0:
        raise ReadError(f"{head.path}: no samples in the file")
    time_index, picks, notes = _pick(head, columns)
    notes = head.notes + notes
    if not picks:
        raise MissingDataError(
            f"{head.path}: no channel to read (columns: {', '.join(head.names)}); "
            "choose with columns="
        )
    units = _units(head, picks, given, notes)
    _, channels = _values(head, picks, units)
    factor = 1.0
    if time_index is not None:
        factor = _time_factor(
            head, time_index, time_unit, np.asarray(head.arrays[time_index]), notes
        )
    stated = _stated_rate(head, rate, time_index)
    meta = dict(head.meta)
    if time_index is not None:
        meta.setdefault("time_column", head.names[time_index])
    return ChunkSource(
        path=head.path,
        format=head.format,
        channels=tuple(channels),
        rate=stated[0],
        rate_source=stated[1],
        rows=plan.rows,
        size=_size(p),
        notes=tuple(notes),
        meta=meta,
        table=dataclasses.replace(head, arrays=[]),
        time_index=time_index,
        time_factor=factor,
        picks=tuple(pk.index for pk in picks),
        factors=tuple(None if u is None else u.factor for u in units),
        blocks=plan.blocks,
    )


def _streamed_format(p: Path, format: str | None, fill: str, rows: int) -> str:  # noqa: A002
    """The format of ``p``, or why it is not streamed (as :func:`imunoise.read` would say)."""
    from imunoise.io import FORMATS  # noqa: PLC0415

    if not p.exists():
        raise ReadError(f"{p}: no such file")
    if format is not None and format not in FORMATS:
        raise InvalidParameterError(
            f"unknown format {format!r}; choose one of {', '.join(FORMATS)}"
        )
    fmt = format or detect(p)
    if p.is_file() and p.stat().st_size == 0:
        raise ReadError(f"{p}: empty file (no samples); give a log with samples")
    if fmt not in STREAMED:
        raise InvalidParameterError(
            f"{p}: {fmt} logs are not streamed (formats streamed: {', '.join(STREAMED)}); "
            "read it whole (imunoise.read, or --stream never)"
        )
    if fill != "keep":
        raise InvalidParameterError(
            f"fill={fill!r} is not streamed (it mends the log as a whole); read the log "
            "whole (imunoise.read, or --stream never) to fill it"
        )
    if not isinstance(rows, int) or rows < 1:
        raise InvalidParameterError(f"rows={rows!r}: give a positive number of rows a chunk")
    return fmt


def _stated_rate(
    head: Table, rate: float | None, time_index: int | None
) -> tuple[float | None, str | None]:
    """(rate, "given" or "file") when known before a pass; (None, None): from the steps."""
    if rate is not None:
        return float(rate), "given"
    if head.rate is not None:
        return float(head.rate), "file"
    if time_index is None:
        raise ReadError(
            f"{head.path}: no timestamps and no rate in the file; give the sample rate "
            "with rate= (--rate HZ)"
        )
    return None, None


def _size(p: Path) -> int:
    if p.is_dir():
        return sum(f.stat().st_size for f in p.rglob("*") if f.is_file())
    return p.stat().st_size


def float64_bytes(path: str | os.PathLike[str], format: str | None = None) -> int:  # noqa: A002
    """About the bytes the samples of ``path`` take as float64 in memory, cheaply.

    Exact for ``.npy`` (rows x columns x 8, from the header) and Parquet
    (from its metadata); for the other formats the file's size on disk,
    which is of the same order (text: digits of about the size of a
    float64; bags and ULogs: more than the samples).
    """
    p = Path(path)
    fmt = format or detect(p)
    try:
        if fmt == "npy":
            with p.open("rb") as f:
                shape, _, _ = _npy_header(f)
            return 8 * int(math.prod(shape))
        if fmt == "parquet":
            import pyarrow.parquet as pq  # noqa: PLC0415

            md = pq.ParquetFile(p).metadata
            return 8 * int(md.num_rows) * int(md.num_columns)
    except (ValueError, OSError):
        pass  # unreadable: the reader says why
    return _size(p)
