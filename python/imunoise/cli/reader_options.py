"""The reader options every command that takes a log shares, and reading the log with them.

``add_reader_options(parser)`` adds ``--format``, ``--rate``, ``--topic``,
``--columns``, ``--gyro-units``, ``--accel-units``, ``--time-unit``,
``--fill``, and for MDF files and CAN logs ``--raster``, ``--dbc`` and
``--signals``; ``read_log(args)`` calls :func:`imunoise.read` with them and
prints each guess the reader made as one ``warning:`` line on stderr.
"""

from __future__ import annotations

import sys
import warnings
from typing import TYPE_CHECKING, Any

from imunoise.io import FORMATS, parse_columns, read
from imunoise.recording import FILLS

if TYPE_CHECKING:
    import argparse

    from imunoise.recording import Recording

__all__ = ["add_reader_options", "read_log"]


def add_reader_options(p: Any, *, rate_help: str | None = None) -> None:
    """Add the shared reader options to the argparse parser ``p``."""
    g = p.add_argument_group("reading the log")
    g.add_argument("--format", choices=FORMATS, help="the log's format (default: detected)")
    g.add_argument(
        "--rate",
        type=float,
        help=rate_help
        or "nominal sample rate, Hz (needed when the log has no timestamps and states none)",
    )
    g.add_argument(
        "--topic",
        help="ROS bag Imu topic (default: the only one), ULog topic (default sensor_combined), "
        "or MATLAB/R variable",
    )
    g.add_argument(
        "--columns",
        help="columns to read, 0-based or by name: '1,2,3', 'gx,gy', or 'time=0,gx=1,gy=2'",
    )
    g.add_argument(
        "--gyro-units",
        help="unit of the gyro columns: rad/s, deg/s, deg/h, rad/h, mdps, counts:0.05deg/s, ...",
    )
    g.add_argument(
        "--accel-units", help="unit of the accelerometer columns: m/s^2, g, mg, counts:1/2048g, ..."
    )
    g.add_argument("--time-unit", choices=("s", "ms", "us", "ns"), help="unit of the time column")
    g.add_argument(
        "--fill",
        choices=FILLS,
        default="keep",
        help="keep the samples as they are (default), interpolate over NaN, gaps and jitter "
        "onto a uniform grid, or drop bad samples",
    )
    g.add_argument(
        "--raster",
        metavar="SECONDS|CHANNEL",
        help="MDF/CAN: resample channels of different rasters linearly onto one: a period in "
        "s, or the channel (signal) whose raster to use (default: refuse mixed rasters)",
    )
    g.add_argument(
        "--dbc", metavar="FILE", help="CAN logs: the database (DBC, ARXML, KCD) to decode with"
    )
    g.add_argument(
        "--signals",
        metavar="NAMES",
        help="CAN logs: the signals to decode, 'YawRate,AccelX' (MESSAGE.SIGNAL where ambiguous)",
    )


def read_log(args: argparse.Namespace, path: str | None = None) -> Recording:
    """:func:`imunoise.read` of ``path`` (default ``args.file``) with the parsed options."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec = read(
            path if path is not None else args.file,
            format=args.format,
            topic=args.topic,
            columns=parse_columns(args.columns),
            rate=args.rate,
            gyro_units=args.gyro_units,
            accel_units=args.accel_units,
            time_unit=args.time_unit,
            fill=args.fill,
            raster=getattr(args, "raster", None),
            dbc=getattr(args, "dbc", None),
            signals=getattr(args, "signals", None),
        )
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    return rec
