"""PX4 ULog flight logs, read with pyulog.

The topic is ``sensor_combined`` unless another is given (``topic=
"sensor_gyro"``; ``"sensor_accel:1"`` for instance 1). Its numeric fields
are the columns; ``timestamp_sample`` (or ``timestamp``), in microseconds,
is the time. In ``sensor_combined`` the fields ``gyro_rad[0..2]`` (rad/s)
and ``accelerometer_m_s2[0..2]`` (m/s^2) are the channels; in a topic whose
name says gyro or accel, the fields ``x``, ``y``, ``z`` are. Other fields
are read when named with ``columns=``.

Before pyulog parses it, the file's message headers are walked from the
start: a file whose last message runs past its end was cut short (pyulog
itself would read the part that is there without a word), and is refused.
"""

from __future__ import annotations

import struct
from typing import TYPE_CHECKING

import numpy as np
from pyulog import ULog
from pyulog.core import ULogException

from imunoise.errors import CorruptFileError, MissingDataError
from imunoise.io._common import Table

if TYPE_CHECKING:
    from pathlib import Path

    from imunoise.units import Kind

__all__ = ["DEFAULT_TOPIC", "check_complete", "read_table"]

DEFAULT_TOPIC = "sensor_combined"
_MAGIC = b"ULog\x01\x12\x35"


def check_complete(path: Path) -> None:
    """Raise :class:`~imunoise.errors.CorruptFileError` unless ``path`` is whole ULog."""
    data = path.read_bytes()
    if not data.startswith(_MAGIC) or len(data) < 16:
        raise CorruptFileError(f"{path}: not a ULog file (its header is missing or cut)")
    pos, n = 16, 0
    while pos + 3 <= len(data):
        (size,) = struct.unpack_from("<H", data, pos)
        pos += 3 + size
        n += 1
    if pos != len(data):
        raise CorruptFileError(
            f"{path}: truncated: message {n} (at byte {pos - 3 - size}) needs {size} bytes, "
            f"the file ends {len(data) - (pos - size)} bytes into it; give the whole log"
        )


def read_table(path: Path, topic: str | None = None) -> Table:
    """The fields of one ULog topic as a table (time in us)."""
    check_complete(path)
    want = topic or DEFAULT_TOPIC
    name, _, inst = want.partition(":")
    multi = int(inst) if inst.isdigit() else 0
    try:
        log = ULog(str(path))
    except (ULogException, OSError, ValueError, struct.error, IndexError) as e:
        raise CorruptFileError(f"{path}: not a readable ULog ({e}); it looks damaged") from None
    if getattr(log, "file_corruption", False):
        raise CorruptFileError(
            f"{path}: pyulog found the file corrupt (bad message definitions or sync); "
            "the log is damaged"
        )
    topics = sorted({f"{d.name}" + (f":{d.multi_id}" if d.multi_id else "") for d in log.data_list})
    found = [d for d in log.data_list if d.name == name and d.multi_id == multi]
    if not found:
        raise MissingDataError(
            f"{path}: no topic {want!r}; the log holds {', '.join(topics)}; choose with "
            "topic= (--topic)"
        )
    d = found[0]
    fields = [f for f in d.data if d.data[f].dtype.kind in "biuf"]
    tcol = "timestamp_sample" if "timestamp_sample" in fields else "timestamp"
    order = [tcol] + [f for f in fields if f != tcol]
    t = Table(
        path=str(path),
        format="ulog",
        names=order,
        arrays=[np.asarray(d.data[f], dtype=np.float64) for f in order],
        time_index=0,
        time_unit="us",
        where=lambda i: f"sample {i} of {want}",
        meta={"topic": want, "topics": topics},
    )
    low = name.lower()
    kind: Kind | None = "gyro" if "gyro" in low else "accel" if "accel" in low else None
    if kind is not None and name != DEFAULT_TOPIC:
        for ax in "xyz":
            if ax in d.data:
                t.canonical[ax] = ("g" if kind == "gyro" else "a") + ax
                t.kinds[ax] = kind
                t.units[ax] = "rad/s" if kind == "gyro" else "m/s^2"
    return t
