"""One log file, analysed: the work ``imunoise analyze`` and each ``imunoise batch`` task share.

:class:`AnalyzeOptions` holds everything that decides the result of
analysing a log: how to read it (the reader options of the command line)
and how to analyse it (method, confidence level, motion check, bootstrap
seed). It is a frozen, picklable value, so a batch sends it to its workers
and hashes it (:meth:`AnalyzeOptions.to_dict`) to tell whether a stored
result is still current.

:func:`log_data` keeps the gyro and accelerometer channels of a
:class:`~imunoise.recording.Recording`; :func:`analyze_file` reads a log
with the options and analyses it (:func:`imunoise.analysis.analyze`).

>>> import numpy as np, imunoise, tempfile, pathlib
>>> from imunoise.file_analysis import AnalyzeOptions, analyze_file
>>> g = imunoise.simulate(600.0, 50.0, arw=1e-4, seed=1, channels=1)      # rad/s
>>> path = pathlib.Path(tempfile.mkdtemp()) / "g.npy"
>>> np.save(path, np.column_stack([np.arange(g.shape[0]) / 50.0, g]))
>>> opts = AnalyzeOptions(gyro_units="rad/s")
>>> a = analyze_file(path, opts)
>>> round(a.rate), list(a.channels), a.channels["gx"].sensor
(50, ['gx'], 'gyro')
"""

from __future__ import annotations

import argparse
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from imunoise.analysis import Analysis, analyze
from imunoise.errors import InputError, InvalidParameterError
from imunoise.io import parse_columns, read
from imunoise.recording import Recording

__all__ = ["AnalyzeOptions", "LogData", "analyze_data", "analyze_file", "log_data", "read_data"]


@dataclass(frozen=True)
class AnalyzeOptions:
    """The options that decide the analysis of a log (reader options, then analysis options).

    The reader fields mirror :func:`imunoise.read` (``columns`` is the
    command line's text, parsed when the log is read); ``method``, ``ci``,
    ``allow_motion`` and ``seed`` those of :func:`imunoise.analysis.analyze`.
    """

    format: str | None = None
    rate: float | None = None
    topic: str | None = None
    columns: str | None = None
    gyro_units: str | None = None
    accel_units: str | None = None
    time_unit: str | None = None
    fill: str = "keep"
    method: str = "fit"
    ci: float = 0.683
    allow_motion: bool = False
    seed: int = 0

    def __post_init__(self) -> None:
        """Refuse a confidence level outside (0, 1)."""
        if not (0.0 < self.ci < 1.0):
            raise InvalidParameterError(f"--ci {self.ci}: give a level between 0 and 1")

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> AnalyzeOptions:
        """The options of a parsed ``analyze`` or ``batch`` command line."""
        return cls(**{k: getattr(args, k) for k in cls.__dataclass_fields__})

    def to_dict(self) -> dict[str, Any]:
        """Every option, JSON-ready (what a batch hashes and records)."""
        return asdict(self)

    def read_kwargs(self) -> dict[str, Any]:
        """The keyword arguments of :func:`imunoise.read`."""
        return {
            "format": self.format,
            "topic": self.topic,
            "columns": parse_columns(self.columns),
            "rate": self.rate,
            "gyro_units": self.gyro_units,
            "accel_units": self.accel_units,
            "time_unit": self.time_unit,
            "fill": self.fill,
        }

    def settings(self) -> dict[str, Any]:
        """The analysis settings the report lists."""
        return {
            "method": self.method,
            "ci": self.ci,
            "taus": "log (10 a decade)",
            "allow_motion": self.allow_motion,
        }


@dataclass(frozen=True)
class LogData:
    """The channels of a log that can be analysed.

    ``values`` is ``(n_samples, n_channels)`` in SI (rad/s, m/s^2);
    ``names`` and ``sensors`` (``"gyro"`` or ``"accel"``) one per column;
    ``rate`` in Hz; ``info`` what the result records of the input; ``topic``
    the ROS topic or ULog message it came from, if any.
    """

    values: npt.NDArray[np.float64]
    names: list[str]
    sensors: list[str]
    rate: float
    info: dict[str, Any] = field(default_factory=dict)
    topic: str | None = None


def _columns(values: npt.NDArray[np.float64], keep: list[int]) -> npt.NDArray[np.float64]:
    """Columns ``keep`` of ``(n_samples, n_channels)`` values, each channel contiguous.

    A run of adjacent columns is a view (a reader's ``(columns, rows)``
    block stays uncopied); any other choice is one copy, laid out channel
    by channel, the layout the core reads without a copy of its own.
    """
    if keep == list(range(keep[0], keep[-1] + 1)):
        return values[:, keep[0] : keep[-1] + 1]
    return values.T[keep].T


def log_data(rec: Recording, path: str | os.PathLike[str]) -> LogData:
    """The gyro and accelerometer channels of ``rec`` (read from ``path``), uniform in time.

    Raises
    ------
    NonUniformError
        The recording has gaps, repeats or jitter (mend it with ``fill``).
    InputError
        It has no gyro or accelerometer channel.

    """
    rec.require_uniform("Allan analysis")
    keep = [i for i, c in enumerate(rec.channels) if c.kind in ("gyro", "accel")]
    if not keep:
        raise InputError(
            f"{path}: no gyro or accelerometer channel among "
            f"{', '.join(rec.names)}; name them (gx, ax, ...) or choose with --columns"
        )
    return LogData(
        values=_columns(np.asarray(rec.values), keep),
        names=[rec.channels[i].name for i in keep],
        sensors=[rec.channels[i].kind for i in keep],
        rate=rec.rate,
        info={
            "path": str(path),
            "format": rec.format,
            "timing": rec.timing.to_dict(),
            "samples": len(rec),
        },
        topic=rec.meta.get("topic"),
    )


def read_data(path: str | os.PathLike[str], options: AnalyzeOptions) -> LogData:
    """Read the log at ``path`` with the reader options (guesses come as warnings)."""
    return log_data(read(Path(path), **options.read_kwargs()), path)


def analyze_data(data: LogData, options: AnalyzeOptions, **kwargs: Any) -> Analysis:
    """:func:`imunoise.analysis.analyze` of ``data`` with the analysis options.

    ``kwargs`` go to :func:`~imunoise.analysis.analyze` (e.g. ``on_step``).
    """
    return analyze(
        data.values,
        data.rate,
        names=data.names,
        sensors=data.sensors,
        method=options.method,
        allow_motion=options.allow_motion,
        ci=options.ci,
        seed=options.seed,
        input_info=data.info,
        **kwargs,
    )


def analyze_file(path: str | os.PathLike[str], options: AnalyzeOptions) -> Analysis:
    """Read the log at ``path`` and analyse it: what one batch task does."""
    return analyze_data(read_data(path, options), options)
