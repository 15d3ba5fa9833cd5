"""Parquet logs, read with pyarrow: one column per channel, named as in a CSV header.

Numeric columns are read as float64; a timestamp column (Arrow ``timestamp``
type) is time in its own unit; other columns (text) are left out.

>>> import tempfile, pathlib, numpy as np, pyarrow as pa, pyarrow.parquet as pq, imunoise
>>> p = pathlib.Path(tempfile.mkdtemp()) / "log.parquet"
>>> pq.write_table(pa.table({"t": np.arange(5) / 10, "gyro_x": np.zeros(5)}), p)
>>> imunoise.read(p, gyro_units="rad/s").rate
10.0
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pyarrow as pa
import pyarrow.parquet as pq

from imunoise.errors import CorruptFileError, ReadError
from imunoise.io._common import Table

if TYPE_CHECKING:
    from pathlib import Path

__all__ = ["column_array", "corrupt", "read_table", "table_of"]

F64 = npt.NDArray[np.float64]

_UNITS = {"s": "s", "ms": "ms", "us": "us", "ns": "ns"}


def column_array(col: pa.Array | pa.ChunkedArray) -> tuple[F64, str | None] | None:
    """A numeric column as float64 and its time unit (timestamps), or None (not numeric)."""
    typ = col.type
    if pa.types.is_timestamp(typ) or pa.types.is_duration(typ):
        return col.cast(pa.int64()).to_numpy().astype(np.float64), _UNITS[typ.unit]
    if pa.types.is_integer(typ) or pa.types.is_floating(typ):
        return np.asarray(col.to_numpy(), dtype=np.float64), None
    return None


def corrupt(path: Path, e: Exception) -> CorruptFileError:
    """The error for a Parquet file pyarrow cannot read."""
    return CorruptFileError(f"{path}: not a readable Parquet file ({e}); is it truncated?")


def table_of(path: Path, table: pa.Table) -> Table:
    """The numeric columns of ``table``, read from the Parquet file ``path``."""
    t = Table(path=str(path), format="parquet", names=[], arrays=[], where=lambda i: f"row {i}")
    skipped = []
    for name, col in zip(table.column_names, table.columns, strict=True):
        got = column_array(col)
        if got is None:
            skipped.append(name)
            continue
        if got[1] is not None:
            t.time_index = len(t.names)
            t.time_unit = got[1]
        t.names.append(name)
        t.arrays.append(got[0])
    if skipped:
        t.notes.append(f"left out non-numeric column(s): {', '.join(skipped)}")
    if table.num_rows == 0:
        raise ReadError(f"{path}: no rows, no samples")
    t.meta["columns"] = list(table.column_names)
    return t


def read_table(path: Path) -> Table:
    """The numeric columns of a Parquet file."""
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, pa.ArrowIOError, OSError) as e:
        raise corrupt(path, e) from None
    return table_of(path, table)
