r"""CAN bus logs (Vector ``.asc``/``.blf``, PEAK ``.trc``, candump ``.log``), decoded by a DBC.

The frames are read with ``python-can`` (its ASC, BLF, TRC and canutils
readers); the signals are decoded with ``cantools`` from a DBC, ARXML, KCD
or SYM database (``dbc=``, ``--dbc FILE``): ``signals=`` (``--signals
"YawRate,AccelX"``; ``MESSAGE.SIGNAL`` where two messages carry a signal of
that name) chooses them; without it, every signal whose unit (or name) says
gyro or accelerometer in a message the log holds. Each value is the
database's scaling of the raw bits (``factor * raw + offset``), in the
database's unit, converted to SI (:mod:`imunoise.units`); frames of other
ids, error and remote frames are skipped.

Each signal is timed by the log's timestamps of the frames that carry it,
counted from the log's first frame (whose own time is
``meta["start_time_s"]``). Signals of different messages are on different
time bases (frames at other rates, or sent a little apart in the same
cycle): they are refused with a :class:`~imunoise.errors.MixedRasterError`
unless ``raster=`` (``--raster SECONDS|SIGNAL``) names the raster to
resample onto (see :mod:`imunoise.io._series`). A database that describes
none of the log's frames, or frames of another length, raises a
:class:`~imunoise.errors.DatabaseMismatchError` that lists the ids the log
holds; a BLF file cut short, a :class:`~imunoise.errors.CorruptFileError`.

>>> import tempfile, pathlib, can, cantools, imunoise
>>> from cantools.database.can import Database, Message, Signal
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> sig = Signal("YawRate", 0, 16, is_signed=True, conversion=None, unit="deg/s")
>>> sig.scale = 0.01
>>> db = Database([Message(0x100, "Gyro", 2, [sig])])
>>> cantools.database.dump_file(db, d / "imu.dbc")
>>> with can.Logger(d / "bench.blf") as log:
...     for k in range(500):
...         data = db.encode_message("Gyro", {"YawRate": 0.5})
...         log(can.Message(timestamp=k / 100, arbitration_id=0x100, data=data))
>>> rec = imunoise.read(d / "bench.blf", dbc=d / "imu.dbc", signals="YawRate")
>>> rec.names, rec.rate, rec.channels[0].source_unit, round(float(rec["YawRate"][0]), 6)
(('YawRate',), 100.0, 'deg/s', 0.008727)
"""

from __future__ import annotations

import logging
import re
import struct
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import can
import cantools
import numpy as np

from imunoise.errors import (
    CorruptFileError,
    DatabaseMismatchError,
    InvalidParameterError,
    MissingDataError,
    ReadError,
)
from imunoise.io._common import Table
from imunoise.io._series import Series, kind_of, near_names, to_table

__all__ = ["check_blf", "inventory", "inventory_lines", "load_database", "read_table"]

_READERS: dict[str, Any] = {
    ".asc": can.ASCReader,
    ".blf": can.BLFReader,
    ".trc": can.TRCReader,
    ".log": can.CanutilsLogReader,
}
_BLF_HEADER = struct.Struct("<4sL")
_BLF_OBJECT = struct.Struct("<4sHHL")
_CANDUMP = re.compile(rb"^\s*\(\d+(?:\.\d+)?\)\s+\S+\s+[0-9A-Fa-f]+#")


def is_candump(head: bytes) -> bool:
    """Whether ``head`` (a file's first bytes) opens like a candump ``-l`` log."""
    first = next((ln for ln in head.splitlines() if ln.strip()), b"")
    return bool(_CANDUMP.match(first))


def check_blf(path: Path) -> None:
    """Raise :class:`~imunoise.errors.CorruptFileError` unless ``path`` is a whole BLF file.

    The file header states the file's size; its objects (``LOBJ``, each
    with its own size) must tile the file to its end. python-can reads a
    cut file up to the cut without a word, so this is checked first.
    """
    data = path.read_bytes()
    if len(data) < 144 or not data.startswith(b"LOGG"):
        raise CorruptFileError(f"{path}: not a BLF file (its 144-byte LOGG header is missing)")
    _, header_size = _BLF_HEADER.unpack_from(data, 0)
    (file_size,) = struct.unpack_from("<Q", data, 16)
    if file_size and file_size > len(data):
        raise CorruptFileError(
            f"{path}: truncated: its header says {file_size} bytes, the file has {len(data)}; "
            "give the whole log (a BLF logger writes the header on closing)"
        )
    pos, k = header_size, 0
    while pos < len(data):
        if pos + _BLF_OBJECT.size > len(data):
            break
        sig, _, _, size = _BLF_OBJECT.unpack_from(data, pos)
        if sig != b"LOBJ" or size < _BLF_OBJECT.size:
            raise CorruptFileError(
                f"{path}: damaged: object {k} at byte {pos} is not a BLF object; the log is damaged"
            )
        pos += size + size % 4
        k += 1
    if pos > len(data) + 3 or (pos < len(data) and any(data[pos:])):
        raise CorruptFileError(
            f"{path}: truncated: object {k - 1} runs past the end of the file ({len(data)} "
            "bytes); give the whole log"
        )


def load_database(path: str | Path) -> Any:
    """The cantools database in ``path`` (DBC, ARXML, KCD, SYM), or a clear ReadError."""
    p = Path(path)
    if not p.is_file():
        raise ReadError(f"{p}: no such database file (give --dbc FILE.dbc|.arxml|.kcd)")
    try:
        return cantools.database.load_file(str(p), strict=False)
    except Exception as e:  # noqa: BLE001  (cantools's parsers raise many kinds)
        raise ReadError(
            f"{p}: not a readable CAN database ({type(e).__name__}: {str(e)[:200]}); give a "
            "DBC, ARXML, KCD or SYM file"
        ) from None


def _reader(path: Path) -> Any:
    with path.open("rb") as f:
        head = f.read(1024)
    if head.startswith(b"LOGG"):
        check_blf(path)
        return can.BLFReader
    ext = path.suffix.lower()
    if ext in _READERS:
        return _READERS[ext]
    if is_candump(head):
        return can.CanutilsLogReader
    if head.lstrip().startswith((b"date ", b"base ")):
        return can.ASCReader
    if head.startswith(b";$FILEVERSION"):
        return can.TRCReader
    raise ReadError(f"{path}: not a CAN log of a kind read (.asc, .blf, .trc, candump .log)")


class _Frames:
    """The frames of a log: per id, the times (s, from the log's first frame) and data kept."""

    def __init__(self, path: Path, keep: set[int]) -> None:
        self.path = path
        self.times: dict[int, list[float]] = {}
        self.data: dict[int, list[bytes]] = {}
        self.dlc: dict[int, set[int]] = {}
        self.buses: set[str] = set()
        self.start: float | None = None
        self.skipped = 0
        reader_class = _reader(path)
        quiet = logging.getLogger("can")
        level = quiet.level
        quiet.setLevel(logging.ERROR)  # python-can logs each line it cannot parse
        try:
            reader = reader_class(str(path))
            with reader:
                self._collect(reader, keep)
        except (CorruptFileError, ReadError):
            raise
        except Exception as e:  # noqa: BLE001  (the readers raise anything on a bad file)
            raise CorruptFileError(
                f"{path}: not a readable CAN log ({type(e).__name__}: {e}); it looks damaged"
            ) from None
        finally:
            quiet.setLevel(level)
        if self.start is None:
            raise ReadError(f"{path}: no CAN frame in the log")

    def _collect(self, reader: Any, keep: set[int]) -> None:
        """Every data frame's id, time and size (and data, for the ids in ``keep``)."""
        times, dlc, data = self.times, self.dlc, self.data
        last_bus = None
        for msg in reader:
            if msg.is_error_frame or msg.is_remote_frame:
                self.skipped += 1
                continue
            fid = msg.arbitration_id
            t = times.get(fid)
            if t is None:
                t = times[fid] = []
                dlc[fid] = set()
                if fid in keep:
                    data[fid] = []
            if self.start is None:
                self.start = float(msg.timestamp)
            t.append(msg.timestamp - self.start)
            dlc[fid].add(len(msg.data))
            if msg.channel != last_bus:
                last_bus = msg.channel
                if last_bus is not None:
                    self.buses.add(str(last_bus))
            if fid in keep:
                data[fid].append(bytes(msg.data))

    def listing(self, db: Any = None, n: int = 12) -> str:
        """``0x64 (795 frames), 0x11 (265 frames), ...`` (named where the database knows them)."""
        ids = sorted(self.times, key=lambda i: -len(self.times[i]))
        parts = []
        for i in ids[:n]:
            name = _message_name(db, i)
            parts.append(f"0x{i:X}{' ' + name if name else ''} ({len(self.times[i])} frames)")
        more = f" and {len(ids) - n} more" if len(ids) > n else ""
        return ", ".join(parts) + more


def _message_name(db: Any, fid: int) -> str | None:
    if db is None:
        return None
    try:
        return str(db.get_message_by_frame_id(fid).name)
    except KeyError:
        return None


def _all_signals(db: Any) -> list[tuple[Any, Any]]:
    return [(m, s) for m in db.messages for s in m.signals]


def _find(db: Any, dbc: Path, ref: str) -> tuple[Any, Any]:
    """(message, signal) named by ``ref``: ``SIGNAL`` or ``MESSAGE.SIGNAL``."""
    pairs = _all_signals(db)
    hits = [(m, s) for m, s in pairs if s.name == ref]
    if not hits and "." in ref:
        msg, _, sig = ref.partition(".")
        hits = [(m, s) for m, s in pairs if m.name == msg and s.name == sig]
    if not hits:
        hits = [(m, s) for m, s in pairs if s.name.lower() == ref.lower()]
    if not hits:
        names = sorted({s.name for _, s in pairs})
        near = near_names(ref, names)
        hint = f"near names: {', '.join(repr(n) for n in near)}" if near else "no name near it"
        raise MissingDataError(
            f"{dbc}: no signal {ref!r} in the database ({hint}); it defines {len(names)} "
            "signals (imunoise info LOG --dbc FILE lists them); choose with signals= (--signals)"
        )
    if len(hits) > 1:
        raise InvalidParameterError(
            f"{dbc}: signal {ref!r} is in {len(hits)} messages; choose one: "
            + ", ".join(f"{m.name}.{s.name}" for m, s in hits)
        )
    return hits[0]


def _signal_refs(
    signals: Sequence[str] | str | None,
    columns: Sequence[str | int] | Mapping[str, str | int] | str | int | None,
) -> list[str]:
    if isinstance(signals, str):
        return [s.strip() for s in signals.split(",") if s.strip()]
    if signals is not None:
        return [str(s) for s in signals]
    if columns is None:
        return []
    if isinstance(columns, str | int):
        return [str(columns)]
    values = list(columns.values()) if isinstance(columns, Mapping) else list(columns)
    return [str(v) for v in values if str(v) not in ("time", "t")]


def _defaults(db: Any, frames: _Frames, dbc: Path, path: Path) -> list[tuple[Any, Any]]:
    present = [(m, s) for m, s in _all_signals(db) if m.frame_id in frames.times]
    chosen = [(m, s) for m, s in present if kind_of(s.name, s.unit or "") != "other"]
    if not chosen:
        shown = ", ".join(f"{m.name}.{s.name} [{s.unit or '-'}]" for m, s in present[:30])
        raise MissingDataError(
            f"{path}: no signal whose unit or name says gyro or accelerometer among those "
            f"{dbc.name} decodes from the log ({shown or 'none'}); choose with signals= "
            "(--signals NAME,...)"
        )
    return chosen


def _check_ids(db: Any, dbc: Path, frames: _Frames, wanted: list[tuple[Any, Any]]) -> None:
    for m, s in wanted:
        if m.frame_id not in frames.times:
            known = [i for i in frames.times if _message_name(db, i)]
            advice = (
                "none of them is in the database: is it the database of this bus?"
                if not known
                else f"the database knows {', '.join(f'0x{i:X}' for i in sorted(known))}"
            )
            raise DatabaseMismatchError(
                f"{frames.path}: no frame of id 0x{m.frame_id:X} (message {m.name} of "
                f"{dbc.name}, which carries {s.name}); the log holds ids "
                f"{frames.listing(db)}; {advice}"
            )


def _failures(frames: _Frames, dbc: Path, message: Any, failed: int, notes: list[str]) -> None:
    """Refuse a message none of whose frames decodes; note the frames skipped otherwise."""
    fid, n = message.frame_id, len(frames.times[message.frame_id])
    if failed == n:
        raise DatabaseMismatchError(
            f"{frames.path}: no frame of id 0x{fid:X} decodes as message {message.name} of "
            f"{dbc.name} ({message.length} bytes; the frames hold "
            f"{', '.join(map(str, sorted(frames.dlc[fid])))}): the database does not match "
            "this log"
        )
    if failed:
        notes.append(
            f"{failed} of {n} frames of id 0x{fid:X} did not decode as "
            f"{message.name} (shorter than its {message.length} bytes) and were skipped"
        )


def _decode(
    db: Any, dbc: Path, frames: _Frames, wanted: list[tuple[Any, Any]], notes: list[str]
) -> list[Series]:
    by_message: dict[int, list[Any]] = {}
    for m, s in wanted:
        by_message.setdefault(m.frame_id, []).append(s)
    series = []
    for fid, sigs in by_message.items():
        message = db.get_message_by_frame_id(fid)
        times = frames.times[fid]
        cols: dict[str, list[float]] = {s.name: [] for s in sigs}
        when: dict[str, list[float]] = {s.name: [] for s in sigs}
        failed = 0
        for t, data in zip(times, frames.data[fid], strict=True):
            try:
                decoded = message.decode(data, decode_choices=False, scaling=True)
            except (cantools.database.DecodeError, ValueError, KeyError, IndexError):
                failed += 1
                continue
            for s in sigs:
                if s.name in decoded:
                    cols[s.name].append(float(decoded[s.name]))
                    when[s.name].append(t)
        _failures(frames, dbc, message, failed, notes)
        for s in sigs:
            if not cols[s.name]:
                raise MissingDataError(
                    f"{frames.path}: signal {s.name} (multiplexed in {message.name}) is in no "
                    f"frame of id 0x{fid:X} of the log"
                )
            stamps = np.asarray(when[s.name], dtype=np.float64)
            origin = f"frame {message.name} 0x{fid:X}"
            series.append(
                Series(s.name, stamps, np.asarray(cols[s.name]), str(s.unit or ""), origin)
            )
    return series


def read_table(
    path: Path,
    *,
    dbc: str | Path | None,
    signals: Sequence[str] | str | None = None,
    columns: Sequence[str | int] | Mapping[str, str | int] | str | int | None = None,
    raster: float | str | None = None,
) -> tuple[Table, Any]:
    """The decoded signals of the CAN log ``path`` on one time base, and the columns to pick.

    The second item is what :func:`~imunoise.io._common.build` picks from
    the table: ``columns`` when given (a mapping renames: ``{"gz":
    "YawRate"}``), else the signals' names.
    """
    refs = _signal_refs(signals, columns)
    if dbc is None:
        frames = _Frames(path, set())
        raise MissingDataError(
            f"{path}: a CAN log needs its database to decode signals: give dbc= (--dbc "
            f"FILE.dbc) and signals= (--signals YawRate,...); the log holds ids "
            f"{frames.listing()}"
        )
    dbc = Path(dbc)
    db = load_database(dbc)
    wanted = [_find(db, dbc, r) for r in refs]
    frames = _Frames(path, {m.frame_id for m in db.messages})
    if not wanted:
        wanted = _defaults(db, frames, dbc, path)
    _check_ids(db, dbc, frames, wanted)
    notes: list[str] = []
    series = _decode(db, dbc, frames, wanted, notes)
    table = to_table(
        str(path),
        "can",
        series,
        raster,
        option="raster= (--raster SECONDS or --raster SIGNAL)",
    )
    table.notes = notes + table.notes
    table.where = lambda i: f"frame {i} of the signals' message"
    table.meta = _meta(frames, db, dbc)
    if columns is None:
        return table, [s.name for s in series]
    return table, columns


def _meta(frames: _Frames, db: Any, dbc: Path | None) -> dict[str, Any]:
    ids = []
    for fid in sorted(frames.times):
        t = frames.times[fid]
        span = t[-1] - t[0]
        entry: dict[str, Any] = {
            "id": f"0x{fid:X}",
            "frames": len(t),
            "rate_hz": (len(t) - 1) / span if len(t) > 1 and span > 0 else None,
            "bytes": sorted(frames.dlc[fid]),
        }
        if db is not None:
            try:
                m = db.get_message_by_frame_id(fid)
            except KeyError:
                m = None
            if m is not None:
                entry["message"] = m.name
                entry["signals"] = [{"name": s.name, "unit": s.unit or ""} for s in m.signals]
        ids.append(entry)
    return {
        "can_ids": ids,
        "start_time_s": frames.start,
        "buses": sorted(frames.buses),
        "database": None if dbc is None else str(dbc),
        "skipped_frames": frames.skipped,
    }


def inventory(path: Path, dbc: str | Path | None = None) -> dict[str, Any]:
    """What the log holds: per id its frames, rate and (with a database) message and signals."""
    db = None if dbc is None else load_database(dbc)
    frames = _Frames(path, set())
    return _meta(frames, db, None if dbc is None else Path(dbc))


def inventory_lines(meta: Mapping[str, Any]) -> list[str]:
    """Lines for ``imunoise info``: one per CAN id, with the signals the database decodes."""
    ids = meta["can_ids"]
    total = sum(e["frames"] for e in ids)
    buses = ", ".join(meta.get("buses") or []) or "-"
    lines = [f"CAN:       {total} frames of {len(ids)} id(s) on bus channel(s) {buses}"]
    if meta.get("skipped_frames"):
        lines.append(f"skipped:   {meta['skipped_frames']} error and remote frame(s)")
    if meta.get("database"):
        lines.append(f"database:  {meta['database']}")
    for e in ids:
        rate = f"{e['rate_hz']:.6g} Hz" if e["rate_hz"] else "-"
        name = e.get("message", "(not in the database)" if meta.get("database") else "")
        size = "/".join(map(str, e["bytes"]))
        lines.append(f"  {e['id']:>10} {e['frames']:>8} frames {rate:>12}  {size:>5} B  {name}")
        if e.get("signals"):
            lines.append(
                "             signals: "
                + ", ".join(f"{s['name']} [{s['unit'] or '-'}]" for s in e["signals"])
            )
    return lines
