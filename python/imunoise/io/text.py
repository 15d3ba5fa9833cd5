r"""Delimited text logs (CSV, TSV, semicolon, whitespace): the core's parallel parser.

The layout is found from the first 64 KiB: leading lines that start with
``#`` or ``//`` are comments; the delimiter is ``,``, tab or ``;`` if the
first data line has one, else runs of blanks; the first line is a header
when one of its fields is not a number, and a second non-numeric line right
under it is read as the units of the columns (``deg/s,deg/s,...``).

The data lines are then parsed by the Rust core (``imunoise._core.parse_text``)
straight from a read-only memory map, on every core: the bytes are cut into
pieces at line ends, each piece's lines are counted, and each piece parses
into its own rows of one ``(columns, rows)`` float64 block, which becomes the
Recording's values without another copy when the channels are adjacent
columns. Numbers are correctly rounded (the same float64 as ``strtod``);
empty fields and ``nan``, ``NA``, ``null``... become NaN; a field holding
text, or a line with another number of fields, is refused with its line and
column. The parser also says whether every value is finite, and the
timing report then does not look at the samples again (``Table.finite``).
A file whose data lines hold quotes goes to pyarrow's CSV reader.
Why not pyarrow for all: on two cores it reads a 1e7-row IMU log at about
250 MB/s, slower than pandas; the numbers-only parser is several times
faster (``benchmarks/read.py``, ``benchmarks/read_small.py``).

>>> import tempfile, pathlib, imunoise
>>> p = pathlib.Path(tempfile.mkdtemp()) / "log.csv"
>>> _ = p.write_text("time_ms,gx [deg/s],ax [g]\n0,0.5,1\n10,0.5,1\n20,0.5,1\n")
>>> rec = imunoise.read(p)
>>> rec.names, rec.rate, round(float(rec["gx"][0]), 6), float(rec["ax"][0])
(('gx', 'ax'), 100.0, 0.008727, 9.80665)
"""

from __future__ import annotations

import contextlib
import io
import re
from typing import TYPE_CHECKING, Any

import numpy as np

from imunoise import _core
from imunoise.errors import ReadError, TextParseError
from imunoise.io._common import Chunked, Table, recognise_time
from imunoise.units import parse_unit

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator
    from pathlib import Path

    import pyarrow as pa

__all__ = ["iter_columns", "kept", "read_table", "sniff", "table_of"]

_SAMPLE = 65536
_NULLS = ["", "nan", "NaN", "NAN", "NA", "N/A", "null", "NULL", "None", "-nan"]


def _is_number(field: str) -> bool:
    f = field.strip()
    if f in _NULLS:
        return True
    try:
        float(f)
    except ValueError:
        return False
    return True


class _Squeezed(io.RawIOBase):
    """A binary stream of ``path`` with every run of blanks made one blank, line ends trimmed."""

    _RUN = re.compile(rb"[ \t]+")
    _EDGE = re.compile(rb" ?(\r?\n) ?")

    def __init__(self, path: Path) -> None:
        self._f = path.open("rb")
        self._buf = b""
        self._tail = b""
        self._first = True

    def readable(self) -> bool:
        return True

    def _more(self) -> bool:
        block = self._f.read(1 << 22)
        if not block:
            if self._tail:
                self._buf += self._squeeze(self._tail)
                self._tail = b""
                return True
            return False
        data = self._tail + block
        cut = data.rfind(b"\n")
        if cut < 0:
            self._tail = data
            return True
        self._tail = data[cut + 1 :]
        self._buf += self._squeeze(data[: cut + 1])
        return True

    def _squeeze(self, data: bytes) -> bytes:
        data = self._EDGE.sub(rb"\n", self._RUN.sub(b" ", data))
        if self._first:
            data = data.lstrip(b" ")
            self._first = False
        return data[:-1] if data.endswith(b" ") else data

    def readinto(self, b: Any) -> int:
        while len(self._buf) < len(b) and self._more():
            pass
        k = min(len(b), len(self._buf))
        b[:k] = self._buf[:k]
        self._buf = self._buf[k:]
        return k

    def close(self) -> None:
        self._f.close()
        super().close()


def _lines(text: str) -> Iterator[tuple[int, str]]:
    yield from enumerate(text.splitlines())


def sniff(path: Path) -> dict[str, Any]:
    """The layout of the text log ``path`` from its first 64 KiB (see the module's docstring)."""
    with path.open("rb") as f:
        raw = f.read(_SAMPLE)
    if not raw.strip():
        raise ReadError(f"{path}: empty file (no samples); give a log with samples")
    text = raw.decode("utf-8", errors="replace")
    if len(raw) == _SAMPLE and "\n" in text:
        text = text[: text.rfind("\n")]  # the last line may be cut by the sample
    skip = 0
    lines: list[str] = []
    for i, line in _lines(text):
        s = line.strip()
        if not lines and (not s or s.startswith(("#", "//"))):
            skip = i + 1
            continue
        if s:
            lines.append(line)
        if len(lines) >= 50:
            break
    if not lines:
        raise ReadError(f"{path}: only comments, no header and no samples")
    first = lines[0]
    delim = next((d for d in (",", "\t", ";") if d in first), " ")
    squeeze = False
    if delim == " ":
        squeeze = any(re.search(r"[ \t]{2,}|\t", ln) or ln != ln.strip() for ln in lines)

    def split(line: str) -> list[str]:
        return line.split() if delim == " " else line.split(delim)

    fields = split(first)
    names, units, header_lines = _header(fields, [split(ln) for ln in lines[1:2]])
    header = names is not None
    skip += header_lines
    trailing = delim != " " and lines[min(1, len(lines) - 1) if header else 0].rstrip().endswith(
        delim
    )
    offset = _offset(raw, skip)
    return {
        "delim": delim,
        "squeeze": squeeze,
        "offset": offset,
        "names": names,
        "units": units,
        "skip": skip,
        "trailing": trailing,
        # Quotes in the data lines (not just the header) need the general CSV reader.
        "quotes": offset is None or b'"' in raw[offset:],
        "ncols": len(fields),
        "data_lines": len(lines) - (1 if header else 0),
    }


def _offset(raw: bytes, skip: int) -> int | None:
    """Byte offset of line ``skip`` (0-based) in ``raw``, None if it is not in it."""
    pos = 0
    for _ in range(skip):
        nl = raw.find(b"\n", pos)
        if nl < 0:
            return None
        pos = nl + 1
    return pos


def _header(
    fields: list[str], next_lines: list[list[str]]
) -> tuple[list[str] | None, dict[str, str], int]:
    """(column names, {name: unit} from a units row, lines they take) of the first line."""
    if all(_is_number(x) for x in fields if x.strip()):
        return None, {}, 0
    names = [x.strip().strip('"').strip("'") for x in fields]
    if next_lines:
        second = [x.strip().strip('"') for x in next_lines[0]]
        if not all(_is_number(x) for x in second if x):
            return names, {n: u for n, u in zip(names, second, strict=False) if u}, 2
    return names, {}, 1


def _chunk(a: pa.Array) -> np.ndarray[Any, np.dtype[np.float64]]:
    """A float64 block as numpy, without a copy unless it holds nulls (they become NaN)."""
    if a.null_count == 0:
        return np.asarray(a.to_numpy(zero_copy_only=True), dtype=np.float64)
    return np.asarray(a.to_numpy(zero_copy_only=False), dtype=np.float64)


def _unique(names: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for j, n in enumerate(names):
        base = n or f"__empty{j}"
        k = seen.get(base, 0)
        seen[base] = k + 1
        out.append(base if k == 0 else f"{base}.{k}")
    return out


def _find_bad_line(path: Path, layout: dict[str, Any], column: int | None) -> tuple[int, str]:
    """(1-based line, the offending field or line) for an error found by pyarrow."""
    delim = layout["delim"]
    want = len(layout["names"]) if layout["names"] else layout["ncols"]
    with path.open("r", encoding="utf-8", errors="replace") as f:
        for lineno, line in enumerate(f, start=1):
            if lineno <= layout["skip"] or not line.strip():
                continue
            fields = line.split() if delim == " " else line.rstrip("\r\n").split(delim)
            if column is None:
                if len(fields) != want:
                    return lineno, line.strip()
            elif column < len(fields) and not _is_number(fields[column]):
                return lineno, fields[column].strip()
    return 0, ""


def _arrow_error(path: Path, layout: dict[str, Any], col_names: list[str], msg: str) -> ReadError:
    """The ReadError, with line and column, for pyarrow's message ``msg``."""
    m = re.search(r"column #(\d+)", msg)
    if m and "conversion error" in msg:
        j = int(m.group(1))
        line, field = _find_bad_line(path, layout, j)
        return ReadError(
            f"{path}: line {line}, column {col_names[j]!r}: {field!r} is not a number; "
            "fix or remove that line"
        )
    if "Expected" in msg and "columns" in msg:
        line, text = _find_bad_line(path, layout, None)
        first = "header" if layout["names"] else "first line"
        return ReadError(
            f"{path}: line {line} has a different number of fields than the "
            f"{len(col_names)} of the {first} ({text[:60]!r}); fix or remove that line"
        )
    return ReadError(f"{path}: not a readable table ({msg.splitlines()[0]})")


def kept(layout: dict[str, Any]) -> list[int]:
    """Indices of the fields read as columns: all but the empty ones named ``__...``."""
    return [j for j, c in enumerate(_col_names(layout)) if not c.startswith("__")]


def _delimiter(layout: dict[str, Any]) -> int | None:
    """The delimiter as the core parser takes it: a byte, or None for runs of blanks."""
    return None if layout["delim"] == " " else ord(layout["delim"])


def _col_names(layout: dict[str, Any]) -> list[str]:
    """A name for every field of a line: the header's, or ``column j``."""
    names = layout["names"]
    if names is not None:
        return _unique(names)
    out = [f"column {j}" for j in range(layout["ncols"])]
    if layout["trailing"]:
        out[-1] = "__trailing"  # the empty field after a line-ending delimiter
    return out


def _parse_error(path: Path, layout: dict[str, Any], col_names: list[str], e: Any) -> ReadError:
    """The ReadError, naming file, line and column, for the core parser's TextParseError."""
    if e.column is not None:
        return ReadError(
            f"{path}: line {e.line}, column {col_names[e.column]!r}: {e.text!r} is not a number; "
            "fix or remove that line"
        )
    first = "header" if layout["names"] else "first line"
    return ReadError(
        f"{path}: line {e.line} has a different number of fields than the "
        f"{len(col_names)} of the {first} ({e.text[:60]!r}); fix or remove that line"
    )


def _madvise_toggle() -> Callable[[bool], bool] | None:
    """The switch of numpy's huge-page advice for large arrays (private API; None if absent)."""
    core = getattr(np, "_core", None) or getattr(np, "core", None)
    return getattr(getattr(core, "multiarray", None), "_set_madvise_hugepage", None)


@contextlib.contextmanager
def _small_pages() -> Iterator[None]:
    """The parser's output table allocated in ordinary pages.

    numpy advises the kernel to back every large array with 2 MiB pages.
    On a virtual machine that hands freed memory back to its host (free
    page reporting), a fresh 2 MiB page is then often one the host must
    supply again: reading a 96 MB log (its table 56 MB) took 100-700 ms
    instead of 55-70 ms in half the reads that followed other work, and
    saved about 5 ms on the others. The advice is switched off while the
    table is allocated (it is process-wide, so another thread's array
    made in that moment gets ordinary pages too, which only costs it a
    little speed).
    """
    toggle = _madvise_toggle()
    if toggle is None:
        yield
        return
    before = toggle(False)  # noqa: FBT003 (numpy's positional flag)
    try:
        yield
    finally:
        toggle(before)


def _native(
    path: Path, layout: dict[str, Any], col_names: list[str]
) -> tuple[np.ndarray[Any, Any], bool]:
    """Every column, ``(columns, rows)`` float64, parsed on all cores, and whether all are finite.

    The file is memory-mapped read-only (never modified); its pages are the
    system's file cache, shared, and let go with the map when parsing ends.
    """
    data = np.memmap(path, dtype=np.uint8, mode="r")
    try:
        with _small_pages():
            out, rows, _, _, finite = _core.parse_text(
                data[layout["offset"] :],
                len(col_names),
                _delimiter(layout),
                first_line=layout["skip"] + 1,
            )
    except TextParseError as e:
        raise _parse_error(path, layout, col_names, e) from None
    finally:
        del data
    return _rows(out, rows), finite


def _rows(out: np.ndarray[Any, Any], rows: int) -> np.ndarray[Any, Any]:
    """The ``(columns, rows)`` table in the parser's ``(columns, lines)`` output."""
    if rows == out.shape[1]:
        return out
    k = out.shape[0]
    return out.reshape(-1)[: k * rows].reshape(k, rows)  # blank lines: the columns moved up


def iter_columns(
    path: Path, block: int = 1 << 26, layout: dict[str, Any] | None = None
) -> tuple[list[str], Iterator[np.ndarray[Any, Any]]]:
    r"""(column names, blocks): the text log ``path`` parsed ``block`` bytes at a time.

    Each block is a ``(columns, rows)`` float64 array of the kept columns
    (those :func:`read_table` keeps), in file order; memory is one block
    (64 MiB of text by default), whatever the file's size. A file with
    quoted data goes through pyarrow's streaming CSV reader instead. Errors
    are those of :func:`read_table`, with the file's line numbers.
    ``layout``: what :func:`sniff` found, when the caller has it already.

    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "log.csv"
    >>> _ = p.write_text("t,gx\n" + "".join(f"{i / 100},{i}\n" for i in range(1000)))
    >>> names, blocks = iter_columns(p, block=4096)
    >>> parts = list(blocks)
    >>> names, len(parts) > 1, sum(b.shape[1] for b in parts)
    (['t', 'gx'], True, 1000)
    """
    layout = sniff(path) if layout is None else layout
    col_names = _col_names(layout)
    keep = kept(layout)
    names = [col_names[j] for j in keep]
    if layout["quotes"]:
        return names, _arrow_blocks(path, layout, col_names, keep, block)
    return names, _native_blocks(path, layout, col_names, keep, block)


def _native_blocks(
    path: Path, layout: dict[str, Any], col_names: list[str], keep: list[int], block: int
) -> Iterator[np.ndarray[Any, Any]]:
    """The core parser over ``block`` bytes read at a time into one buffer.

    Read, not memory-mapped: a mapped file's pages count as the process's
    memory as they are touched, so a stream over a map would hold the file.
    The text after a block's last line end moves to the buffer's front and
    is parsed with the next block; a line longer than the buffer doubles it.
    """
    delim = _delimiter(layout)
    buf = np.empty(block, dtype=np.uint8)
    have, line, eof = 0, layout["skip"] + 1, False
    with path.open("rb") as f:
        f.seek(layout["offset"])
        while True:
            while not eof and have < buf.shape[0]:
                got = f.readinto(buf.data[have:])
                eof = not got
                have += got or 0
            if have == 0:
                return
            try:
                with _small_pages():
                    out, rows, used, lines, _ = _core.parse_text(
                        buf[:have], len(col_names), delim, first_line=line, whole=eof
                    )
            except TextParseError as e:
                raise _parse_error(path, layout, col_names, e) from None
            if used == 0 and not eof:  # a line longer than the buffer
                buf = np.concatenate([buf, np.empty_like(buf)])
                continue
            line += lines
            buf[: have - used] = buf[used:have]
            have -= used
            if rows:
                values = _rows(out, rows)
                yield values if len(keep) == values.shape[0] else values[keep]
            if eof and have == 0:
                return


def _arrow_blocks(
    path: Path, layout: dict[str, Any], col_names: list[str], keep: list[int], block: int
) -> Iterator[np.ndarray[Any, Any]]:
    import pyarrow as pa  # noqa: PLC0415 (quoted logs only: 40 ms of import)
    import pyarrow.csv as pacsv  # noqa: PLC0415

    source: Any = io.BufferedReader(_Squeezed(path)) if layout["squeeze"] else path
    try:
        for batch in pacsv.open_csv(source, **_arrow_options(layout, col_names, block)):
            yield np.vstack([_chunk(batch.column(j)) for j in keep])
    except pa.ArrowInvalid as e:
        raise _arrow_error(path, layout, col_names, str(e)) from None
    finally:
        if layout["squeeze"]:
            source.close()


def _arrow_options(layout: dict[str, Any], col_names: list[str], block: int) -> dict[str, Any]:
    import pyarrow as pa  # noqa: PLC0415
    import pyarrow.csv as pacsv  # noqa: PLC0415

    return {
        "read_options": pacsv.ReadOptions(
            skip_rows=layout["skip"], column_names=col_names, block_size=block
        ),
        "parse_options": pacsv.ParseOptions(
            delimiter=layout["delim"], quote_char='"', double_quote=True
        ),
        "convert_options": pacsv.ConvertOptions(
            column_types=dict.fromkeys(col_names, pa.float64()), null_values=_NULLS
        ),
    }


def _arrow(path: Path, layout: dict[str, Any], col_names: list[str]) -> list[Chunked]:
    """Every column as pyarrow's blocks: the general reader, for quoted fields."""
    import pyarrow as pa  # noqa: PLC0415
    import pyarrow.csv as pacsv  # noqa: PLC0415

    source: Any = _Squeezed(path) if layout["squeeze"] else path
    try:
        table = pacsv.read_csv(
            io.BufferedReader(source) if layout["squeeze"] else source,
            **_arrow_options(layout, col_names, 1 << 24),
        )
    except pa.ArrowInvalid as e:
        raise _arrow_error(path, layout, col_names, str(e)) from None
    finally:
        if layout["squeeze"]:
            source.close()
    return [Chunked([_chunk(a) for a in table.column(c).chunks]) for c in col_names]


def read_table(path: Path) -> Table:
    """Every column of the text file ``path`` as float64, with names, units and line numbers.

    Unquoted files (nearly every logger's) are parsed by the core's
    parallel parser straight from a memory map; files with quoted fields by
    pyarrow's CSV reader.
    """
    layout = sniff(path)
    names = layout["names"]
    col_names = _col_names(layout)
    keep = kept(layout)
    arrays: list[np.ndarray[Any, Any] | Chunked]
    finite = False
    if layout["quotes"]:
        columns = _arrow(path, layout, col_names)
        arrays = [columns[j] for j in keep]
        rows = columns[0].shape[0]
    else:
        block, finite = _native(path, layout, col_names)
        arrays = [block[j] for j in keep]
        rows = block.shape[1]
    if rows == 0:
        what = "a header only" if names is not None else "no data lines"
        raise ReadError(f"{path}: {what}, no samples; give a log with samples")
    return table_of(path, layout, arrays, finite=finite)


def table_of(
    path: Path,
    layout: dict[str, Any],
    arrays: list[np.ndarray[Any, Any] | Chunked],
    *,
    finite: bool = False,
) -> Table:
    """The :class:`Table` of the kept columns' ``arrays`` (all rows, or a streamed head).

    Names, units row, the time unit it states, and line numbers for
    messages, from ``layout`` (:func:`sniff`); the arrays are the reader's
    own (``owned``). ``finite``: the parser found no null, NaN nor
    infinity in them.
    """
    names = layout["names"]
    col_names = _col_names(layout)
    include = [col_names[j] for j in kept(layout)]
    units = {n: u for n, u in layout["units"].items() if n in include}
    skip = layout["skip"]
    out = Table(
        path=str(path),
        format="text",
        names=include,
        arrays=arrays,
        headerless=names is None,
        units=units,
        where=lambda i: f"line {skip + i + 1}",
        owned=True,
        finite=finite,
        meta={
            "delimiter": "whitespace" if layout["delim"] == " " else layout["delim"],
            "header": names is not None,
            "columns": include,
        },
    )
    for n, u in list(units.items()):
        ok, tu = recognise_time(n)
        if ok and tu is None and u in ("s", "ms", "us", "ns"):
            out.time_unit = u
            out.time_index = include.index(n)
        elif not ok:
            try:
                parse_unit(u)
            except ValueError:
                del out.units[n]
    return out
