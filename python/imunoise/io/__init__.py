r"""Reading IMU logs: one :func:`read` for every format, one module per format.

======================  =====================================  ======================
format                  detected by                            module
======================  =====================================  ======================
delimited text          anything that decodes as text          :mod:`.text` (pyarrow)
NumPy ``.npy``/``.npz``  ``\\x93NUMPY`` / zip + ``.npz``          :mod:`.numpy_files`
MATLAB v5 / v7.3        ``MATLAB 5.0`` / HDF5 signature        :mod:`.matlab`
Parquet                 ``PAR1``                               :mod:`.parquet`
ROS 1 bag               ``#ROSBAG V2.0``                       :mod:`.rosbag`
ROS 2 bag               folder with metadata.yaml, .db3, .mcap :mod:`.rosbag`
PX4 ULog                ``ULog`` signature                     :mod:`.ulog` (pyulog)
R ``.rda``/``.rds``      extension, or ``RDX2``/``RDX3``         :mod:`.rdata_files`
ASAM MDF 3/4            ``MDF     ``, ``.mf4``/``.mdf``          :mod:`.mdf` (asammdf)
CAN log + database      ``LOGG``, ``.asc``/``.blf``/``.trc``/     :mod:`.can` (python-can,
                        candump ``.log``                       cantools)
======================  =====================================  ======================

MDF channels come from channel groups on their own rasters, CAN signals
from frames at their own rates: ``raster=`` resamples channels of several
rasters onto one (refused otherwise); a CAN log needs ``dbc=`` (and
``signals=``) to be decoded.

>>> import tempfile, pathlib, numpy as np, imunoise
>>> p = pathlib.Path(tempfile.mkdtemp()) / "gyro.npy"
>>> np.save(p, np.full((1000, 3), 0.01))
>>> rec = imunoise.read(p, rate=100.0, gyro_units="rad/s")
>>> rec.names, len(rec), rec.timing.duration
(('gx', 'gy', 'gz'), 1000, 9.99)
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from imunoise.errors import InvalidParameterError, ReadError, UnsupportedFormatError
from imunoise.io._common import build, parse_columns

if TYPE_CHECKING:
    import os
    from collections.abc import Mapping, Sequence

    from imunoise.io._common import Table
    from imunoise.recording import Recording

__all__ = ["FORMATS", "detect", "parse_columns", "read"]

FORMATS = (
    "text",
    "npy",
    "npz",
    "mat",
    "parquet",
    "rosbag1",
    "rosbag2",
    "ulog",
    "rdata",
    "mdf",
    "can",
)

_SUPPORTED = (
    "CSV/TSV/whitespace text, .npy, .npz, MATLAB .mat (v5, v7.3), Parquet, "
    "ROS 1 .bag, ROS 2 bags (sqlite3, MCAP), PX4 .ulg, R .rda/.rds, MDF 3/4 (.mf4, .mdf, .dat), "
    "CAN logs with a DBC (.asc, .blf, .trc, candump .log)"
)


_MAGIC = (
    (b"#ROSBAG", "rosbag1"),
    (b"\x89MCAP", "rosbag2"),
    (b"SQLite format 3\x00", "rosbag2"),
    (b"ULog\x01\x12\x35", "ulog"),
    (b"\x93NUMPY", "npy"),
    (b"MATLAB", "mat"),
    (b"\x89HDF\r\n\x1a\n", "mat"),
    (b"PAR1", "parquet"),
    (b"RDX2", "rdata"),
    (b"RDX3", "rdata"),
    (b"RDA2", "rdata"),
    (b"RDA3", "rdata"),
    (b"MDF     ", "mdf"),
    (b"UnFinMF ", "mdf"),
    (b"LOGG", "can"),
)
_EXTENSIONS = {
    ".bag": "rosbag1",
    ".db3": "rosbag2",
    ".mcap": "rosbag2",
    ".ulg": "ulog",
    ".npy": "npy",
    ".npz": "npz",
    ".mat": "mat",
    ".parquet": "parquet",
    ".pq": "parquet",
    ".rda": "rdata",
    ".rdata": "rdata",
    ".rds": "rdata",
    ".mf4": "mdf",
    ".mdf": "mdf",
    ".asc": "can",
    ".blf": "can",
    ".trc": "can",
}
_MODULES = {
    "text": "text",
    "npy": "numpy_files",
    "npz": "numpy_files",
    "mat": "matlab",
    "parquet": "parquet",
    "rosbag1": "rosbag",
    "rosbag2": "rosbag",
    "ulog": "ulog",
    "rdata": "rdata_files",
    "mdf": "mdf",
    "can": "can",
}


def _is_candump(head: bytes) -> bool:
    from imunoise.io.can import is_candump  # noqa: PLC0415  (python-can loads when needed)

    return is_candump(head)


def detect(path: str | os.PathLike[str]) -> str:
    """The format of ``path`` (one of :data:`FORMATS`), from its content, then its extension.

    Raises :class:`~imunoise.errors.UnsupportedFormatError` for a binary
    file of no known kind.
    """
    p = Path(path)
    if p.is_dir():
        if (p / "metadata.yaml").is_file() or any(p.glob("*.db3")) or any(p.glob("*.mcap")):
            return "rosbag2"
        raise UnsupportedFormatError(
            f"{p}: a folder, and not a ROS 2 bag (no metadata.yaml, .db3 or .mcap in it)"
        )
    with p.open("rb") as f:
        head = f.read(1024)
    if not head:
        raise ReadError(f"{p}: empty file (no samples); give a log with samples")
    for magic, fmt in _MAGIC:
        if head.startswith(magic) or (fmt == "mat" and head[512:].startswith(magic)):
            return fmt
    ext = p.suffix.lower()
    if head.startswith(b"PK\x03\x04") and ext in (".npz", ""):
        return "npz"
    if ext == ".log" and _is_candump(head):
        return "can"
    if ext in _EXTENSIONS:
        return _EXTENSIONS[ext]
    if b"\x00" in head:
        raise UnsupportedFormatError(
            f"{p}: a binary file of no known kind; formats read: {_SUPPORTED}"
        )
    return "text"


def _table(p: Path, fmt: str, topic: str | None) -> Table:
    module = importlib.import_module(f"imunoise.io.{_MODULES[fmt]}")
    if fmt in ("text", "npy", "npz", "parquet"):
        table: Table = module.read_table(p)
    else:
        table = module.read_table(p, topic)
    return table


def _check_bench_options(
    fmt: str,
    raster: float | str | None,
    dbc: str | os.PathLike[str] | None,
    signals: Sequence[str] | str | None,
) -> None:
    """Refuse MDF/CAN options given for another format (they would be silently ignored)."""
    if raster is not None and fmt not in ("mdf", "can"):
        raise InvalidParameterError(
            f"raster= (--raster) applies to MDF files and CAN logs, not to {fmt} logs"
        )
    for value, option in ((dbc, "dbc= (--dbc)"), (signals, "signals= (--signals)")):
        if value is not None and fmt != "can":
            raise InvalidParameterError(f"{option} applies to CAN logs, not to {fmt} logs")


def read(
    path: str | os.PathLike[str],
    *,
    format: str | None = None,  # noqa: A002  (the issue's and the CLI's word)
    topic: str | None = None,
    columns: Sequence[str | int] | Mapping[str, str | int] | str | None = None,
    rate: float | None = None,
    gyro_units: str | None = None,
    accel_units: str | None = None,
    time_unit: str | None = None,
    fill: str = "keep",
    raster: float | str | None = None,
    dbc: str | os.PathLike[str] | None = None,
    signals: Sequence[str] | str | None = None,
) -> Recording:
    """Read an IMU log into a :class:`~imunoise.recording.Recording` (time in s, values in SI).

    ``path``: a file (or a ROS 2 bag folder); the format is detected
    (:func:`detect`) unless given (one of :data:`FORMATS`). ``topic``: for
    bags, the ``sensor_msgs/Imu`` topic (default: the only one); for ULog,
    the topic (default ``sensor_combined``); for R and MATLAB files, the
    variable. ``columns``: the columns (fields) to read, by name or 0-based
    index, or a mapping ``{channel: column}`` naming them (``"time"``
    designates the time column), or the CLI text ``"time=0,gx=1"``.
    ``rate``: the nominal rate in Hz (needed when the log has neither
    timestamps nor a stated rate). ``gyro_units``, ``accel_units``: the
    units the log was written in (see :mod:`imunoise.units`; without them
    the file's own, or a guess with a :class:`~imunoise.errors.GuessWarning`).
    ``time_unit``: s, ms, us or ns for a time column (default: stated in the
    name, like ``time_ms``, or guessed from the steps). ``fill``: ``"keep"``
    the samples as they are (backward timestamps are refused),
    ``"interpolate"`` or ``"drop"`` them (see
    :func:`imunoise.recording.fill_samples`); the timing report says what
    was found and done.

    MDF files (:mod:`.mdf`): ``columns`` names channels, or patterns
    (``*Yaw*``). CAN logs (:mod:`.can`): ``dbc`` is the database (DBC,
    ARXML, KCD) and ``signals`` the signals to decode (``"YawRate,AccelX"``).
    For both, ``raster`` (a period in s, or a channel's name) resamples
    channels of several rasters onto one; without it they are refused.

    Raises a :class:`~imunoise.errors.ReadError` (or a subclass) that names
    the file, the place (line, column, topic) and what to do. The file is
    only read, never written.
    """
    p = Path(path)
    if not p.exists():
        raise ReadError(f"{p}: no such file")
    if format is None:
        fmt = detect(p)
    elif format in FORMATS:
        fmt = format
    else:
        raise InvalidParameterError(
            f"unknown format {format!r}; choose one of {', '.join(FORMATS)}"
        )
    if p.is_file() and p.stat().st_size == 0:
        raise ReadError(f"{p}: empty file (no samples); give a log with samples")
    if isinstance(columns, str):
        columns = parse_columns(columns)
    _check_bench_options(fmt, raster, dbc, signals)
    if fmt == "mdf":
        from imunoise.io import mdf  # noqa: PLC0415  (asammdf loads only when needed)

        table, columns = mdf.read_table(p, columns, raster)
    elif fmt == "can":
        from imunoise.io import can  # noqa: PLC0415

        table, columns = can.read_table(
            p,
            dbc=None if dbc is None else Path(dbc),
            signals=signals,
            columns=columns,
            raster=raster,
        )
    else:
        table = _table(p, fmt, topic)
    kwargs: dict[str, Any] = {
        "columns": columns,
        "rate": rate,
        "gyro_units": gyro_units,
        "accel_units": accel_units,
        "time_unit": time_unit,
        "fill": fill,
    }
    return build(table, **kwargs)
