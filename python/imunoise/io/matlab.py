"""MATLAB ``.mat`` logs: v4-v7 with scipy.io, v7.3 (HDF5) with h5py.

Every numeric variable is a candidate; structs are flattened to
``struct.field`` names (v5 through :func:`scipy.io.loadmat` with
``simplify_cells``, v7.3 through HDF5 groups). v7.3 stores arrays in
MATLAB's column-major order, so they are transposed back. Then
:func:`imunoise.io._common.table_from_variables` names the columns: an
(n, 3) ``gyroReading`` gives gx, gy, gz, a variable ``fs`` the rate, a
variable ``t`` or ``time`` the timestamps. ``topic=`` picks one variable (or
struct) when the file holds several logs.

>>> import tempfile, pathlib, numpy as np, scipy.io, imunoise
>>> p = pathlib.Path(tempfile.mkdtemp()) / "log.mat"
>>> scipy.io.savemat(p, {"gyro": np.zeros((100, 3)), "acc": np.ones((100, 3)), "fs": 50.0})
>>> rec = imunoise.read(p, gyro_units="deg/s", accel_units="g")
>>> rec.names, rec.rate
(('gx', 'gy', 'gz', 'ax', 'ay', 'az'), 50.0)
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import h5py
import numpy as np
import scipy.io

from imunoise.errors import CorruptFileError, MissingDataError
from imunoise.io._common import table_from_variables

if TYPE_CHECKING:
    from pathlib import Path

    from imunoise.io._common import Table

__all__ = ["HDF5", "chosen", "corrupt73", "read_table"]

HDF5 = b"\x89HDF\r\n\x1a\n"
"""The HDF5 signature (MAT v7.3 files are HDF5)."""


def _flatten(prefix: str, obj: Any, out: dict[str, Any]) -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    elif isinstance(obj, np.ndarray) and obj.dtype.kind in "biuf":
        out[prefix] = obj
    elif isinstance(obj, int | float) and not isinstance(obj, bool):
        out[prefix] = np.asarray(obj, dtype=np.float64)


def _v5(path: Path) -> dict[str, Any]:
    try:
        raw = scipy.io.loadmat(path, simplify_cells=True)
    except (ValueError, TypeError, OSError, EOFError, NotImplementedError) as e:
        raise CorruptFileError(f"{path}: not a readable MAT file ({e}); is it truncated?") from None
    out: dict[str, Any] = {}
    for k, v in raw.items():
        if not k.startswith("__"):
            _flatten(k, v, out)
    return out


def _v73(path: Path) -> dict[str, Any]:
    out: dict[str, Any] = {}
    try:
        with h5py.File(path, "r") as f:

            def visit(name: str, node: Any) -> None:
                if name.startswith("#") or not isinstance(node, h5py.Dataset):
                    return
                if node.dtype.kind not in "biuf":
                    return
                a = node[()]
                matlab = "MATLAB_class" in node.attrs
                if matlab and np.ndim(a) == 2:
                    a = a.T  # MATLAB writes column-major
                out[name.replace("/", ".")] = a

            f.visititems(visit)
    except (OSError, KeyError, ValueError) as e:
        raise corrupt73(path, e) from None
    return out


def corrupt73(path: Path, e: Exception) -> CorruptFileError:
    """The error for a v7.3 (HDF5) file h5py cannot read."""
    return CorruptFileError(f"{path}: not a readable MAT v7.3 (HDF5) file ({e}); is it truncated?")


def read_table(path: Path, topic: str | None = None) -> Table:
    """The columns of a MAT file (``topic``: one variable or struct)."""
    with path.open("rb") as f:
        head = f.read(520)
    variables = _v73(path) if head[512:520] == HDF5 or head.startswith(HDF5) else _v5(path)
    variables = chosen(path, variables, topic)
    t = table_from_variables(str(path), "mat", variables)
    t.where = lambda i: f"row {i}"
    return t


def chosen(path: Path, variables: dict[str, Any], topic: str | None) -> dict[str, Any]:
    """The variables of ``topic`` (a variable or a struct's fields; all when None)."""
    if topic is None:
        return variables
    out = {k: v for k, v in variables.items() if k == topic or k.startswith(topic + ".")}
    if not out:
        raise MissingDataError(
            f"{path}: no variable {topic!r}; it holds {', '.join(variables) or 'none'}"
        )
    return out
