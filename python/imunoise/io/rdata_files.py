"""R data files (``.rda``/``.RData`` and ``.rds``), read with the pure-Python ``rdata``.

A numeric matrix (the gmwm ``imu`` object, for one) gives one column per
matrix column, named by its ``dimnames`` (``Gyro. X`` is gx); a data frame
one column per numeric column; a plain vector one column. An attribute
``freq`` (or ``fs``, ``rate``) is the rate in Hz. ``topic=`` picks the object
of an ``.rda`` holding several. R's ``NA`` becomes NaN.

>>> import tempfile, pathlib, numpy as np, rdata, imunoise
>>> p = pathlib.Path(tempfile.mkdtemp()) / "gyro.rds"
>>> rdata.write_rds(p, np.zeros((100, 3)))
>>> imunoise.read(p, rate=100.0, gyro_units="deg/s").names
('gx', 'gy', 'gz')
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import rdata
from rdata.parser import RObjectType

from imunoise.errors import CorruptFileError, MissingDataError, ReadError
from imunoise.io._common import Table

if TYPE_CHECKING:
    from collections.abc import Iterator
    from pathlib import Path

__all__ = ["read_table"]

_RATE_ATTRS = ("freq", "fs", "rate", "frequency", "fs_hz")
_R_INT_NA = -(2**31)


def _pairs(obj: Any) -> Iterator[tuple[str | None, Any]]:
    """The (tag, value) pairs of an R pairlist."""
    while obj is not None and obj.info.type == RObjectType.LIST:
        car, cdr = obj.value
        tag = obj.tag
        while tag is not None and not isinstance(tag.value, bytes):
            tag = tag.value if hasattr(tag.value, "info") else None
        yield (tag.value.decode("utf-8", "replace") if tag is not None else None), car
        obj = cdr


def _strings(obj: Any) -> list[str]:
    if obj is None or obj.info.type != RObjectType.STR:
        return []
    return [
        (c.value.decode("utf-8", "replace") if isinstance(c.value, bytes) else "NA")
        for c in obj.value
    ]


def _numeric(obj: Any) -> np.ndarray[Any, np.dtype[np.float64]] | None:
    if obj.info.type == RObjectType.REAL:
        return np.asarray(obj.value, dtype=np.float64)
    if obj.info.type == RObjectType.INT:
        v = np.asarray(obj.value)
        out = v.astype(np.float64)
        out[v == _R_INT_NA] = np.nan
        return out
    return None


def _columns(name: str, obj: Any) -> tuple[list[str], list[Any], dict[str, Any]] | None:
    """(column names, (n,) arrays, attributes) of a matrix, data frame or vector, or None."""
    attrs = {k or "": v for k, v in _pairs(obj.attributes)}
    values = _numeric(obj)
    if values is not None:
        dim = attrs.get("dim")
        if dim is not None and len(dim.value) == 2:
            n, k = (int(x) for x in dim.value)
            mat = values.reshape((k, n)).T  # R is column-major
            names = [f"column {j}" for j in range(k)]
            dimnames = attrs.get("dimnames")
            if dimnames is not None and dimnames.info.type == RObjectType.VEC:
                parts = dimnames.value
                if len(parts) == 2:
                    got = _strings(parts[1])
                    if len(got) == k:
                        names = got
            return names, [mat[:, j] for j in range(k)], attrs
        return [name], [values], attrs
    if obj.info.type == RObjectType.VEC:
        names = _strings(attrs.get("names"))
        cols = []
        keep = []
        for nm, item in zip(names, obj.value, strict=False):
            v = _numeric(item)
            if v is not None:
                keep.append(nm)
                cols.append(v)
        if cols and len({c.shape[0] for c in cols}) == 1:
            return keep, cols, attrs
    return None


def _parse(path: Path) -> Any:
    try:
        return rdata.parser.parse_file(path)
    except Exception as e:  # noqa: BLE001  (rdata and the decompressors raise many kinds)
        raise CorruptFileError(
            f"{path}: not a readable R data file ({type(e).__name__}: {e}); is it truncated?"
        ) from None


def _rate(attrs: dict[str, Any]) -> float | None:
    """The rate an attribute ``freq`` (``fs``, ``rate``, ...) states, Hz."""
    for a in _RATE_ATTRS:
        if a in attrs:
            v = _numeric(attrs[a])
            if v is not None and v.size == 1 and v[0] > 0:
                return float(v[0])
    return None


def read_table(path: Path, topic: str | None = None) -> Table:
    """The numeric matrix (data frame, vector) of an R file as a table."""
    parsed = _parse(path)
    obj = parsed.object
    objects = list(_pairs(obj)) if obj.info.type == RObjectType.LIST else [(path.stem, obj)]
    found = {}
    for nm, o in objects:
        cols = _columns(nm or path.stem, o)
        if cols is not None:
            found[nm or path.stem] = cols
    if not found:
        listed = ", ".join(str(nm) for nm, _ in objects) or "nothing"
        raise MissingDataError(f"{path}: no numeric matrix, data frame or vector in it ({listed})")
    if topic is not None:
        if topic not in found:
            raise MissingDataError(
                f"{path}: no object {topic!r}; numeric objects in it: {', '.join(found)}"
            )
        chosen = topic
    elif len(found) == 1:
        chosen = next(iter(found))
    else:
        raise MissingDataError(
            f"{path}: {len(found)} numeric objects ({', '.join(found)}); choose one with "
            "topic= (--topic)"
        )
    names, arrays, attrs = found[chosen]
    if not arrays or arrays[0].shape[0] == 0:
        raise ReadError(f"{path}: object {chosen!r} holds no samples")
    rate = _rate(attrs)
    headerless = all(n.startswith("column ") for n in names)
    return Table(
        path=str(path),
        format="rdata",
        names=names,
        arrays=[np.ascontiguousarray(a) for a in arrays],
        headerless=headerless,
        rate=rate,
        where=lambda i: f"row {i + 1} of {chosen}",
        meta={"object": chosen, "objects": list(found)},
    )
