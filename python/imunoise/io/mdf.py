r"""ASAM MDF 3 and 4 measurement files (INCA, CANape, Vector loggers: ``.mf4``, ``.mdf``, ``.dat``).

Read with ``asammdf``. An MDF file holds *channel groups*, each a record of
channels sampled together on the group's own time channel (its *raster*:
10 ms, 1 ms, or the times of an event). The channels are chosen with
``columns=`` (``--columns``) by name, ``NAME@GROUP`` where a name is in
several groups, or a pattern (``*YawRate*``, ``ADIS.*``: shell wildcards,
case-sensitive, tried when no channel has the name as given); a mapping
``{"gz": "YawRate"}`` names the channel as well. Without ``columns``, the
channels whose unit (or name) says gyro or accelerometer are read.

Each channel's values are those its conversion rule gives (linear,
rational, algebraic, lookup tables, as the file defines them; asammdf
applies them); a rule that gives text (value-to-text tables) is refused. The
unit is the one the channel declares (deg/s, rad/s, m/s^2, g, ...), and
converted to SI by :mod:`imunoise.units`. Channels of different groups with
different time channels are refused (:class:`~imunoise.errors.MixedRasterError`)
unless ``raster=`` (``--raster SECONDS|CHANNEL``) names the raster to
resample onto (see :mod:`imunoise.io._series`). A file cut short or
damaged raises :class:`~imunoise.errors.CorruptFileError`.

>>> import tempfile, pathlib, numpy as np, imunoise
>>> from asammdf import MDF, Signal
>>> p = pathlib.Path(tempfile.mkdtemp()) / "bench.mf4"
>>> t = np.arange(1000) / 100.0
>>> with MDF(version="4.10") as m:
...     _ = m.append([Signal(np.full(1000, 0.5), t, name="YawRate", unit="deg/s")])
...     _ = m.save(p)
>>> rec = imunoise.read(p)
>>> rec.names, rec.rate, rec.channels[0].source_unit, round(float(rec["YawRate"][0]), 6)
(('YawRate',), 100.0, 'deg/s', 0.008727)
"""

from __future__ import annotations

import contextlib
import fnmatch
import gc
import math
import re
import sys
from typing import TYPE_CHECKING, Any

import numpy as np
from asammdf import MDF

from imunoise.errors import CorruptFileError, InvalidParameterError, MissingDataError, ReadError
from imunoise.io._series import Series, kind_of, near_names, rate_of, to_table

if TYPE_CHECKING:
    from collections.abc import Iterator, Mapping, Sequence
    from pathlib import Path

    from imunoise.io._common import Table

__all__ = ["inventory", "inventory_lines", "read_table"]

_CONVERSIONS_4 = {
    0: "identity",
    1: "linear",
    2: "rational",
    3: "algebraic",
    4: "table, interpolated",
    5: "table",
    6: "range table",
    7: "value to text",
    8: "range to text",
    9: "text to value",
    10: "text to text",
    11: "bitfield text",
}
_CONVERSIONS_3 = {
    0: "linear",
    1: "table, interpolated",
    2: "table",
    6: "polynomial",
    7: "exponential",
    8: "logarithmic",
    9: "rational",
    10: "formula",
    11: "value to text",
    12: "range to text",
    65535: "identity",
}


@contextlib.contextmanager
def _quiet_teardown() -> Iterator[None]:
    """Silence asammdf's ``__del__`` of a file object it failed to open (a traceback on stderr)."""
    hook = sys.unraisablehook
    sys.unraisablehook = lambda _u: None
    try:
        yield
    finally:
        sys.unraisablehook = hook


def _open(path: Path) -> Any:
    message = None
    with _quiet_teardown():
        try:
            return MDF(str(path))
        except Exception as e:  # noqa: BLE001  (asammdf raises anything on a damaged file)
            message = f"{type(e).__name__}: {e}"
        gc.collect()  # the half-built object sits in a cycle: tear it down while quiet
    raise CorruptFileError(
        f"{path}: not a readable MDF file ({message}); it looks truncated or damaged: give the "
        "whole file (an MDF logger finalises it on closing)"
    )


def _conversion(mdf: Any, ch: Any) -> str:
    conv = getattr(ch, "conversion", None)
    if conv is None:
        return "identity"
    table = _CONVERSIONS_4 if str(mdf.version) >= "4" else _CONVERSIONS_3
    return table.get(int(conv.conversion_type), f"type {conv.conversion_type}")


def _channels(mdf: Any) -> list[tuple[str, int, int]]:
    """(name, group, index) of every channel that is not its group's time channel."""
    out = []
    for gi, group in enumerate(mdf.groups):
        master = mdf.masters_db.get(gi)
        out += [(ch.name, gi, ci) for ci, ch in enumerate(group.channels) if ci != master]
    return out


def _missing(path: Path, ref: str, names: list[str]) -> MissingDataError:
    near = near_names(ref, sorted(set(names)))
    hint = f"near names: {', '.join(repr(n) for n in near)}" if near else "no name near it"
    return MissingDataError(
        f"{path}: no channel {ref!r} ({hint}); the file has {len(set(names))} channels "
        "(imunoise info lists them); choose with columns= (--columns), by name or pattern"
    )


def _resolve(path: Path, ref: str | int, chans: list[tuple[str, int, int]]) -> list[int]:
    """Indices into ``chans`` that ``ref`` designates (a name, NAME@GROUP, or a pattern)."""
    if isinstance(ref, int):
        raise InvalidParameterError(
            f"{path}: column {ref} by index does not apply to an MDF file; name the channel"
        )
    names = [c[0] for c in chans]
    group: int | None = None
    m = re.fullmatch(r"(?P<name>.+)@(?P<group>\d+)", ref)
    if m is not None and m.group("name") in names:
        ref, group = m.group("name"), int(m.group("group"))
    hits = [i for i, c in enumerate(chans) if c[0] == ref and group in (None, c[1])]
    if not hits:
        hits = [i for i, c in enumerate(chans) if c[0].lower() == ref.lower()]
    if not hits and any(ch in ref for ch in "*?"):
        hits = [i for i, c in enumerate(chans) if fnmatch.fnmatchcase(c[0], ref)]
        if not hits:
            raise _missing(path, ref.strip("*?"), names)
        return hits
    if not hits:
        raise _missing(path, ref, names)
    if len(hits) > 1 and group is None:
        groups = ", ".join(f"{ref}@{chans[i][1]}" for i in hits)
        raise InvalidParameterError(
            f"{path}: channel {ref!r} is in {len(hits)} groups; choose one: {groups}"
        )
    return hits[:1]


def _series(path: Path, mdf: Any, name: str, group: int, index: int) -> Series:
    where = f"group {group}"
    try:
        sig = mdf.get(name, group=group, index=index)
    except Exception as e:  # noqa: BLE001  (asammdf's errors on bad records are of any kind)
        raise CorruptFileError(
            f"{path}: channel {name!r} ({where}) does not read ({type(e).__name__}: {e}); "
            "the file looks damaged"
        ) from None
    samples = np.asarray(sig.samples)
    ch = mdf.groups[group].channels[index]
    if samples.dtype.kind not in "biuf":
        what = _conversion(mdf, ch)
        raise ReadError(
            f"{path}: channel {name!r} ({where}) is not numeric: its conversion ({what}) "
            f"gives {samples.dtype} values; choose a numeric channel"
        )
    if samples.ndim != 1:
        raise ReadError(
            f"{path}: channel {name!r} ({where}) is an array of shape {samples.shape[1:]} per "
            "sample; choose a scalar channel"
        )
    unit = str(sig.unit or "")
    return Series(
        name,
        np.asarray(sig.timestamps, dtype=np.float64),
        samples.astype(np.float64),
        unit,
        where,
    )


def _refs(
    columns: Sequence[str | int] | Mapping[str, str | int] | str | int | None,
) -> tuple[list[str | int], dict[str, str | int] | None]:
    if columns is None:
        return [], None
    if isinstance(columns, str | int):
        return [columns], None
    if hasattr(columns, "items"):
        mapping = dict(columns.items())
        mapping.pop("time", None)
        mapping.pop("t", None)
        return list(mapping.values()), mapping
    return list(columns), None


def read_table(
    path: Path,
    columns: Sequence[str | int] | Mapping[str, str | int] | str | int | None = None,
    raster: float | str | None = None,
) -> tuple[Table, Any]:
    """The chosen channels of the MDF file ``path`` on one raster, and ``columns`` resolved.

    The second item is what :func:`~imunoise.io._common.build` is to pick
    from the table: the channel names (patterns expanded), or the mapping
    with its values resolved.
    """
    mdf = _open(path)
    try:
        chans = _channels(mdf)
        refs, mapping = _refs(columns)
        resolved: dict[str | int, list[int]] = {}
        if refs:
            picked: list[int] = []
            for r in refs:
                resolved[r] = _resolve(path, r, chans)
                picked += [i for i in resolved[r] if i not in picked]
        else:
            picked = [
                i for i, (n, g, c) in enumerate(chans) if kind_of(n, _unit(mdf, g, c)) != "other"
            ]
            if not picked:
                shown = ", ".join(sorted({c[0] for c in chans})[:30])
                raise MissingDataError(
                    f"{path}: no channel whose unit or name says gyro or accelerometer (the "
                    f"file has {shown}{' ...' if len(chans) > 30 else ''}); choose with "
                    "columns= (--columns NAME,PATTERN*,...)"
                )
        labels = _labels([chans[i] for i in picked])
        series = []
        for i, label in zip(picked, labels, strict=True):
            s = _series(path, mdf, *chans[i])
            s.name = label
            series.append(s)
        table = to_table(str(path), "mdf", series, raster)
        table.meta = {"groups": _groups(mdf), "mdf_version": str(mdf.version)}
    finally:
        mdf.close()
    label_of = dict(zip(picked, labels, strict=True))
    if mapping is not None:
        out: Any = {k: label_of[resolved[v][0]] for k, v in mapping.items()}
        return table, out
    return table, list(label_of.values())


def _labels(chosen: list[tuple[str, int, int]]) -> list[str]:
    """Each chosen channel's name, ``NAME@GROUP`` where the name is chosen twice."""
    names = [c[0] for c in chosen]
    return [n if names.count(n) == 1 else f"{n}@{g}" for n, g, _ in chosen]


def _unit(mdf: Any, group: int, index: int) -> str:
    ch = mdf.groups[group].channels[index]
    unit = getattr(ch, "unit", "") or ""
    conv = getattr(ch, "conversion", None)
    text = "text" in _conversion(mdf, ch)  # a text table's "unit" is one of its texts
    if conv is not None and getattr(conv, "unit", None) and not text:
        unit = conv.unit
    return str(unit)


def _groups(mdf: Any) -> list[dict[str, Any]]:
    """Per channel group: samples, rate (Hz), and its channels with unit and conversion."""
    out = []
    for gi, group in enumerate(mdf.groups):
        master = mdf.masters_db.get(gi)
        n = int(group.channel_group.cycles_nr)
        rate = float("nan")
        if master is not None and n > 1:
            rate = rate_of(np.asarray(mdf.get_master(gi), dtype=np.float64))
        out.append(
            {
                "group": gi,
                "samples": n,
                "rate_hz": None if math.isnan(rate) else float(f"{rate:.9g}"),
                "channels": [
                    {
                        "name": ch.name,
                        "unit": _unit(mdf, gi, ci),
                        "conversion": _conversion(mdf, ch),
                    }
                    for ci, ch in enumerate(group.channels)
                    if ci != master
                ],
            }
        )
    return out


def inventory(path: Path) -> dict[str, Any]:
    """What the MDF file holds: its version and channel groups (see :func:`inventory_lines`)."""
    mdf = _open(path)
    try:
        return {"mdf_version": str(mdf.version), "groups": _groups(mdf)}
    finally:
        mdf.close()


def inventory_lines(meta: Mapping[str, Any]) -> list[str]:
    """Lines for ``imunoise info``: one per channel group, then its channels with units."""
    groups = meta["groups"]
    lines = [f"MDF:       version {meta.get('mdf_version', '?')}, {len(groups)} channel group(s)"]
    for g in groups:
        rate = g["rate_hz"]
        at = f"at {rate:.6g} Hz (raster {1 / rate:.6g} s)" if rate else "(no raster)"
        lines.append(f"  group {g['group']}: {g['samples']} samples {at}")
        lines += [
            f"    {c['name']:<48} {('[' + c['unit'] + ']') if c['unit'] else '-':<12} "
            f"{c['conversion']}"
            for c in g["channels"]
        ]
    return lines
