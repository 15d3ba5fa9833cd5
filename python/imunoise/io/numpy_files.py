"""NumPy ``.npy`` and ``.npz`` logs.

A ``.npy`` holds one array: (n,) is one channel, (n, k) k channels (named as
a headerless text file's: 3 columns are gx, gy, gz; 6 are gx..az; a first
column that only grows is time), a structured array one channel per field.
A ``.npz`` holds named arrays, read as in
:func:`imunoise.io._common.table_from_variables` (``gyro`` (n, 3) gives gx,
gy, gz; ``fs_hz`` gives the rate; ``gyro_lsb_dps`` declares counts). Nothing
is unpickled: object arrays are refused.

>>> import tempfile, pathlib, numpy as np, imunoise
>>> p = pathlib.Path(tempfile.mkdtemp()) / "log.npz"
>>> np.savez(p, gyro=np.zeros((200, 3), np.int16), gyro_lsb_dps=0.05, fs_hz=100)
>>> rec = imunoise.read(p)
>>> rec.names, rec.rate, rec.channels[0].source_unit
(('gx', 'gy', 'gz'), 100.0, 'counts:0.05deg/s')
"""

from __future__ import annotations

import zipfile
from typing import TYPE_CHECKING

import numpy as np

from imunoise.errors import CorruptFileError, ReadError
from imunoise.io._common import Table, table_from_variables

if TYPE_CHECKING:
    from pathlib import Path

__all__ = ["read_table"]


def read_table(path: Path) -> Table:
    """The columns of a .npy or .npz file."""
    try:
        obj = np.load(path, mmap_mode=None, allow_pickle=False)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as e:
        if "pickle" in str(e):
            raise ReadError(
                f"{path}: holds Python objects (pickled), which imunoise does not load; "
                "save plain numeric arrays"
            ) from None
        raise CorruptFileError(
            f"{path}: not a readable NumPy file ({e}); is it truncated?"
        ) from None
    if isinstance(obj, np.lib.npyio.NpzFile):
        with obj:
            try:
                variables = {k: obj[k] for k in obj.files}
            except (ValueError, OSError, EOFError, zipfile.BadZipFile) as e:
                raise CorruptFileError(
                    f"{path}: an array in the .npz does not read ({e}); is it truncated?"
                ) from None
        t = table_from_variables(str(path), "npz", variables, transpose_wide=False)
        t.where = lambda i: f"row {i}"
        return t
    a = np.asarray(obj)
    if a.dtype.names:
        fields = a.dtype.names
        t = table_from_variables(str(path), "npy", {f: a[f] for f in fields}, transpose_wide=False)
        t.names, t.arrays = list(t.names), list(t.arrays)
    else:
        if a.dtype.kind not in "biuf":
            raise ReadError(f"{path}: holds {a.dtype} values, not numbers")
        if a.ndim == 1:
            a = a[:, None]
        if a.ndim != 2:
            raise ReadError(f"{path}: a {a.ndim}-D array {a.shape}; give (n,) or (n, channels)")
        t = Table(
            path=str(path),
            format="npy",
            names=[f"column {j}" for j in range(a.shape[1])],
            arrays=[np.asarray(a[:, j], dtype=np.float64) for j in range(a.shape[1])],
            headerless=True,
        )
    t.where = lambda i: f"row {i}"
    if t.arrays and t.arrays[0].shape[0] == 0:
        raise ReadError(f"{path}: an empty array, no samples")
    return t
