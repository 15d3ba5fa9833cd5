"""``imunoise analyze`` on a log read chunk by chunk: the same result in bounded memory.

:func:`analyze_streamed` does what :func:`imunoise.file_analysis.analyze_file`
does (read, check, Allan deviation with intervals, noise identification)
over a :class:`~imunoise.io.chunks.ChunkSource`, in the two passes of
:func:`imunoise.stream.stream_passes`:

* pass 1 checks the timestamps and samples (the errors
  :func:`imunoise.read` and :meth:`Recording.require_uniform` raise),
  sums each channel (its mean), keeps its first value, smallest and
  largest (the constant-channel check) and the Allan block sums;
* between the passes: a constant channel is refused;
* pass 2 sweeps the Allan window and averages each channel over 1 s
  windows (the rate is known only after pass 1): the static check of
  :func:`imunoise.analysis.static_check` runs on those averages after
  the pass, so a moving log is refused after pass 2, not before it;
* then each channel's noise terms are identified exactly as in memory.

Memory: the Allan window, one chunk, and one float per channel a second
of log (the 1 s averages). The result equals the in-memory one but for
rounding (the mean is a sum of chunk sums, not numpy's pairwise sum: Allan
deviations agree to 1e-12, the terms to about 1e-9). Only the gyro and
accelerometer channels are read (in memory, a non-finite value in another
channel asked for with ``--columns`` is refused too).

>>> import numpy as np, imunoise, tempfile, pathlib
>>> from imunoise.file_analysis import AnalyzeOptions, analyze_file
>>> g = imunoise.simulate(600.0, 50.0, arw=1e-4, seed=1, channels=1)      # rad/s
>>> path = pathlib.Path(tempfile.mkdtemp()) / "g.npy"
>>> np.save(path, np.column_stack([np.arange(g.shape[0]) / 50.0, g]))
>>> opts = AnalyzeOptions(gyro_units="rad/s")
>>> a, topic = analyze_streamed(path, opts)
>>> b = analyze_file(path, opts)
>>> bool(np.allclose(a.channels["gx"].allan.adev, b.channels["gx"].allan.adev, rtol=1e-12))
True
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from imunoise import _core
from imunoise.analysis import (
    Analysis,
    identified,
    motion_notes,
    refuse_constant,
    static_check_means,
)
from imunoise.errors import InputError
from imunoise.io.chunks import STREAMED, ChunkSource, chunk_source, float64_bytes
from imunoise.stream import stream_passes

if TYPE_CHECKING:
    import os
    from collections.abc import Callable

    from imunoise.file_analysis import AnalyzeOptions
    from imunoise.recording import Timing

__all__ = ["MODES", "THRESHOLD", "analyze_streamed", "gyro_accel", "use_streaming"]

F64 = npt.NDArray[np.float64]

MODES = ("auto", "always", "never")
"""``--stream``: past the threshold (default), always, never."""

THRESHOLD = 1e9
"""Default ``--stream-threshold``: bytes of float64 samples past which ``auto`` streams."""


def use_streaming(
    path: str | os.PathLike[str], options: AnalyzeOptions, mode: str, threshold: float
) -> bool:
    """Whether ``analyze`` streams the log (``mode`` one of :data:`MODES`).

    ``auto``: when the format streams, ``fill`` is keep, and the samples
    would take more than ``threshold`` bytes as float64 (see
    :func:`~imunoise.io.chunks.float64_bytes`).
    """
    if mode != "auto":
        return mode == "always"
    from imunoise.io import detect  # noqa: PLC0415

    try:
        fmt = options.format or detect(path)
    except (OSError, ValueError):
        return False  # the in-memory reader says what is wrong
    if fmt not in STREAMED or options.fill != "keep":
        return False
    return float64_bytes(path, fmt) > threshold


def gyro_accel(source: ChunkSource, path: str | os.PathLike[str]) -> ChunkSource:
    """``source`` with only its gyro and accelerometer channels (as :func:`log_data` keeps)."""
    keep = [i for i, c in enumerate(source.channels) if c.kind in ("gyro", "accel")]
    if not keep:
        raise InputError(
            f"{path}: no gyro or accelerometer channel among "
            f"{', '.join(source.names)}; name them (gx, ax, ...) or choose with --columns"
        )
    return dataclasses.replace(
        source,
        channels=tuple(source.channels[i] for i in keep),
        picks=tuple(source.picks[i] for i in keep),
        factors=tuple(source.factors[i] for i in keep),
    )


@dataclass
class _Sums:
    """Pass-1 and pass-2 tallies of each channel: sum, first, extremes, 1 s averages."""

    k: int
    n: int = 0
    total: F64 = field(default_factory=lambda: np.empty(0))
    first: F64 = field(default_factory=lambda: np.empty(0))
    low: F64 = field(default_factory=lambda: np.empty(0))
    high: F64 = field(default_factory=lambda: np.empty(0))
    win: int = 1
    rest: F64 = field(default_factory=lambda: np.empty((0, 0)))
    windows: list[F64] = field(default_factory=list)

    def pass1(self, c: F64) -> None:
        if self.n == 0:
            self.total = np.zeros(self.k)
            self.first = c[0].copy()
            self.low = np.full(self.k, np.inf)
            self.high = np.full(self.k, -np.inf)
        self.n += c.shape[0]
        self.total += c.sum(axis=0)
        np.minimum(self.low, c.min(axis=0), out=self.low)
        np.maximum(self.high, c.max(axis=0), out=self.high)

    def pass2(self, c: F64) -> None:
        block = np.concatenate((self.rest, c)) if self.rest.size else c
        m = block.shape[0] // self.win
        if m:
            # The same 1 s averages as the in-memory static check's (the core's pass).
            self.windows.append(_core.column_summary(block[: m * self.win], self.win)[4])
        self.rest = block[m * self.win :].copy()


def analyze_streamed(
    path: str | os.PathLike[str],
    options: AnalyzeOptions,
    *,
    rows: int = 1 << 18,
    source: ChunkSource | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[Analysis, str | None]:
    """:func:`~imunoise.file_analysis.analyze_file` of ``path``, streamed (see the module).

    ``source``: the log's chunk source when made already (else made with
    ``rows`` rows a chunk); ``progress(pass, rows)`` is called after each
    chunk of either pass.
    Returns the :class:`~imunoise.analysis.Analysis` (its ``input``: path,
    format, timing, samples, as in memory) and the ROS topic or ULog
    message read (None for other formats), for Kalibr's ``rostopic``.
    """
    if source is None:
        source = chunk_source(path, rows=rows, **options.read_kwargs())
    source = gyro_accel(source, path)
    names = list(source.names)
    sensors = [c.kind for c in source.channels]
    units = ["rad/s" if s == "gyro" else "m/s^2" for s in sensors]
    sums = _Sums(len(names))
    found: dict[str, Timing | None] = {}

    def observe(step: int, c: F64) -> None:
        if step == 1:
            sums.pass1(c)
        else:
            sums.pass2(c)
        if progress is not None:
            progress(step, c.shape[0])

    def check(rate: float, timing: Timing | None) -> None:
        found["timing"] = timing
        refuse_constant(sums.high - sums.low, sums.first, names, units)
        sums.win = max(1, round(rate))

    streamed = stream_passes(
        source, kind="overlapping", taus="log", ci=options.ci, observe=observe, check=check
    )
    timing = found["timing"]
    assert timing is not None
    windows = np.concatenate(sums.windows) if sums.windows else np.empty((0, len(names)))
    notes = motion_notes(static_check_means(windows, sensors, names), options.allow_motion)
    results = streamed.results
    per = results if isinstance(results, tuple) else (results,)
    means = sums.total / sums.n
    channels = identified(
        per, means, names, sensors, units, method=options.method, ci=options.ci, seed=options.seed
    )
    info = {
        "path": str(path),
        "format": source.format,
        "timing": timing.to_dict(),
        "samples": sums.n,
    }
    analysis = Analysis(rate=streamed.rate, channels=channels, notes=tuple(notes), input=info)
    return analysis, source.meta.get("topic")
