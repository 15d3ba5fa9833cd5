"""Allan deviation of logs too long for memory: two passes over chunks.

:func:`allan_stream` takes a *source*: a function that, each time it is
called, returns an iterable over the log's rate samples from the start, as
``(rows, channels)`` chunks. It reads the log twice. Pass 1 keeps one number
per 16 384 samples (the block sums, which fix the mean and the phase at
every block start); pass 2 rebuilds the phase block by block, exactly as
the in-memory :func:`imunoise.allan` does, and sweeps it through a window of
the last ``d * m_max + 1`` phase values. Memory is that window (8 bytes a
value a channel) plus a chunk, whatever the log's length; the result equals
the in-memory one to about 1e-13 relative (only the order of the final
additions differs), intervals included.

The window needed grows with the longest tau: ``2 m`` values for the Allan
kinds, ``3 m`` for the Hadamard kinds and the modified (and time)
variance, whose sliding sum of ``m`` second differences spans ``3 m``;
``4 m`` for the total variance (``2 m`` for the window, and the first
``2 m`` phase values kept for its reflected left end). Taus whose window
would pass ``max_memory`` are dropped with a warning that says how much
they need. Every kind is streamed (:data:`STREAM_KINDS`).

A log file is a source too: :func:`imunoise.io.chunks.chunk_source` takes
:func:`imunoise.read`'s options and gives its samples in SI, chunk by
chunk; over such a source, pass 1 also checks the timestamps and samples
(:class:`~imunoise.io.stream_timing.TimingScan`), finds the rate when the
log does not state it, and refuses a log that is not finite and uniform
as :meth:`Recording.require_uniform` does, before pass 2 starts.
:func:`stream_passes` is the same with hooks (each chunk, and a check
between the passes) and returns the timing too: ``imunoise analyze``
builds on it (:mod:`imunoise.stream_analysis`).

>>> import numpy as np, imunoise
>>> y = imunoise.simulate(600.0, 100.0, arw=1e-3, seed=2)
>>> source = lambda: (y[i : i + 7000, None] for i in range(0, y.size, 7000))
>>> s = imunoise.allan_stream(source, 100.0, taus="octave")
>>> m = imunoise.allan(y, 100.0, taus="octave")
>>> bool(np.allclose(s.adev, m.adev, rtol=1e-12, atol=0)), bool((s.alpha == m.alpha).all())
(True, True)
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from imunoise import _core
from imunoise.allan import (
    KINDS,
    AllanResult,
    _check_names,
    _check_rate,
    _factors,
    _noise_alpha,
    _results,
)
from imunoise.errors import InvalidParameterError, ShapeError, TooShortError
from imunoise.io.chunks import ChunkSource
from imunoise.io.stream_timing import TimingScan
from imunoise.recording import Timing, uniform_error

__all__ = ["STREAM_KINDS", "Streamed", "allan_stream", "npy_source", "stream_passes"]

STREAM_KINDS = KINDS
"""The kinds streamed: all of :data:`imunoise.allan.KINDS`."""

Source = Callable[[], Iterable[npt.ArrayLike]]


def _chunks(source: Source) -> Iterator[npt.NDArray[np.float64]]:
    for c in source():
        a = np.asarray(c, dtype=np.float64)
        if a.ndim == 1:
            a = a[:, None]
        if a.ndim != 2:
            raise ShapeError(f"a chunk has shape {a.shape}; give (rows, channels) chunks")
        yield a


def allan_stream(
    source: Source | ChunkSource,
    rate: float | None = None,
    *,
    kind: str = "overlapping",
    taus: str | npt.ArrayLike = "log",
    ci: float | None = 0.683,
    noise: int | str | None = None,
    max_memory: float = 512e6,
) -> AllanResult | tuple[AllanResult, ...]:
    """Allan-family deviation of a chunked rate log, in bounded memory.

    Parameters
    ----------
    source : callable or ChunkSource
        ``source()`` returns an iterable of ``(rows, channels)`` (or 1-D)
        float chunks, the whole log from the start, the same each call. A
        :class:`~imunoise.io.chunks.ChunkSource` (a log file) also has its
        timestamps checked in pass 1: a log that is not finite and uniform
        is refused as :meth:`Recording.require_uniform` refuses it.
    rate : float, optional
        Sample rate, Hz; for a ChunkSource, default: the log's (given,
        stated, or from its timestamps in pass 1).
    kind, taus, ci, noise
        As for :func:`imunoise.allan` (every kind).
    max_memory : float
        Bytes the phase window may take, all channels together (default 512 MB).

    Returns
    -------
    AllanResult, or a tuple of them when the chunks have several channels.

    """
    return stream_passes(
        source, rate, kind=kind, taus=taus, ci=ci, noise=noise, max_memory=max_memory
    ).results


@dataclass(frozen=True)
class Streamed:
    """What :func:`stream_passes` learnt: the results, the rate (Hz) and the log's timing."""

    results: AllanResult | tuple[AllanResult, ...]
    rate: float
    timing: Timing | None


def _first_pass(
    source: Source | ChunkSource,
    rate: float | None,
    observe: Callable[[npt.NDArray[np.float64]], None] | None,
) -> tuple[Any, int, float, Timing | None]:
    """(accumulator after pass 1, channels, rate, timing of a ChunkSource)."""
    acc = _core.AllanStream()
    channels = 0
    scan = None
    if isinstance(source, ChunkSource):
        scan = TimingScan(source.table, source.time_index, source.given_rate)
        for t, c in source.timed():
            scan.add(t, c)
            channels = c.shape[1]
            if scan.finite:  # else refused after the pass, with the count (as in memory)
                acc.scan(c)
            if observe is not None:
                observe(c)
    else:
        for c in _chunks(source):
            channels = c.shape[1]
            acc.scan(np.ascontiguousarray(c))
            if observe is not None:
                observe(c)
    timing = None
    if scan is not None and isinstance(source, ChunkSource):
        found, _, timing = scan.finish(source.names)
        error = uniform_error(
            timing,
            source.names,
            source.path,
            "Allan analysis",
            lambda _i, _c: scan.first_nonfinite(),
        )
        if error is not None:
            raise error
        rate = found if rate is None else rate
    if rate is None:
        raise InvalidParameterError("give the sample rate (rate=, Hz) of a plain chunk source")
    return acc, channels, rate, timing


def _checked(
    kind: str, ci: float | None, noise: int | str | None, rate: float | None
) -> int | None:
    """The noise exponent chosen, once the options are checked."""
    _check_names(kind, "rate", ci)
    if rate is not None:
        _check_rate(rate)
    return _noise_alpha(noise)


def _fitting(
    factors: list[int], kind: str, max_memory: float, channels: int, r: float
) -> tuple[list[int], int]:
    """(the factors whose window fits in ``max_memory``, the window), warning of those dropped."""
    d = {"overlapping": 2, "standard": 2, "total": 4}.get(kind, 3)
    window = int(max_memory // (8 * max(channels, 1)))
    fits = [m for m in factors if d * m + 1 <= window]
    if len(fits) < len(factors):
        big = min(m for m in factors if m not in fits)
        if not fits:
            raise InvalidParameterError(
                f"even the shortest tau needs more than max_memory={max_memory:g} bytes"
            )
        warnings.warn(
            f"taus from {big / r:g} s on are dropped: their window of {d} x tau needs "
            f"{(d * big + 1) * 8 * channels / 1e6:.0f} MB, more than max_memory="
            f"{max_memory / 1e6:.0f} MB",
            stacklevel=4,
        )
    return fits, window


def stream_passes(
    source: Source | ChunkSource,
    rate: float | None = None,
    *,
    kind: str = "overlapping",
    taus: str | npt.ArrayLike = "log",
    ci: float | None = 0.683,
    noise: int | str | None = None,
    max_memory: float = 512e6,
    observe: Callable[[int, npt.NDArray[np.float64]], None] | None = None,
    check: Callable[[float, Timing | None], None] | None = None,
) -> Streamed:
    """:func:`allan_stream`, with hooks: what an analysis does on the way.

    ``observe(pass, chunk)`` sees each ``(rows, channels)`` SI chunk of pass
    1 and 2 once it is taken in; ``check(rate, timing)`` runs between the
    passes, with the rate and (for a ChunkSource) the log's timing: raise
    to stop before pass 2.
    """
    alpha = _checked(kind, ci, noise, rate)

    acc, channels, found, timing = _first_pass(
        source, rate, None if observe is None else lambda c: observe(1, c)
    )
    r = _check_rate(found)
    if check is not None:
        check(r, timing)
    n = acc.samples()
    if n < 2:
        raise TooShortError(f"{n} samples are too few for any Allan variance")
    factors, explicit = _factors(taus, r, n + 1)
    fits, window = _fitting(factors, kind, max_memory, channels, r)
    acc.start(kind, fits, window)
    total = 0
    for c in _chunks(source):
        acc.sweep(np.ascontiguousarray(c))
        total += c.shape[0]
        if observe is not None:
            observe(2, c)
    if total != n:
        raise InvalidParameterError(
            f"the source gave {total} samples the second time and {n} the first; "
            "it must give the same log each time it is called"
        )
    raw = acc.finish(r, alpha, ci is not None)
    if explicit and raw and raw[0][0].size < len(factors):
        warnings.warn("taus too long for the record were dropped", stacklevel=3)
    results = _results(raw, kind=kind, rate=r, ci=ci, input_="rate")
    return Streamed(results[0] if channels == 1 else tuple(results), r, timing)


def npy_source(
    path: str | Path, *, columns: list[int] | None = None, rows: int = 1 << 20
) -> Source:
    """A source over a ``.npy`` file: ``rows`` rows a chunk, read as needed.

    The file is read with plain reads (not memory-mapped, so the pages read
    do not stay in the process's memory) and never written; each chunk is
    converted to float64 with the columns chosen, so memory holds one chunk
    at a time.
    """
    p = Path(path)
    if not p.is_file():
        raise InvalidParameterError(f"{p}: no such file")
    with p.open("rb") as f:
        version = np.lib.format.read_magic(f)
        read_header = (
            np.lib.format.read_array_header_1_0
            if version == (1, 0)
            else np.lib.format.read_array_header_2_0
        )
        shape, fortran, dtype = read_header(f)
        offset = f.tell()
    if len(shape) not in (1, 2) or fortran or dtype.hasobject:
        raise ShapeError(
            f"{p}: a C-ordered numeric array of shape (rows,) or (rows, channels) is needed, "
            f"not shape {shape}{' in Fortran order' if fortran else ''}"
        )
    width = 1 if len(shape) == 1 else int(shape[1])
    total = int(shape[0])

    def source() -> Iterator[npt.NDArray[np.float64]]:
        with p.open("rb") as f:
            f.seek(offset)
            for i in range(0, total, rows):
                count = min(rows, total - i)
                block = np.fromfile(f, dtype=dtype, count=count * width).reshape(count, width)
                if columns is not None:
                    block = block[:, columns]
                yield block.astype(np.float64, copy=False)

    return source
