"""The exceptions imunoise raises.

Every error is an :class:`ImunoiseError`; errors caused by the input (bad
data, bad parameters) are also :class:`ValueError`, so ``except ValueError``
keeps working for callers that do not know imunoise. Each message says what
was wrong, where (channel, sample index, file) and what to do. The Rust core
raises the same classes.

>>> import numpy as np, imunoise
>>> try:
...     imunoise.allan(np.array([0.0, np.nan, 1.0, 2.0]), rate=100.0)
... except imunoise.NonFiniteError as e:
...     print(e)
sample 1 is NaN: Allan analysis needs finite samples; drop or interpolate non-finite samples first
"""

from __future__ import annotations

__all__ = [
    "ConstantSeriesError",
    "CorruptFileError",
    "DatabaseMismatchError",
    "FitError",
    "GuessWarning",
    "ImunoiseError",
    "InputError",
    "InvalidParameterError",
    "MissingDataError",
    "MixedRasterError",
    "NonFiniteError",
    "NonUniformError",
    "ReadError",
    "SchedulerError",
    "ShapeError",
    "TextParseError",
    "TimestampError",
    "TooShortError",
    "UnsupportedFormatError",
]


class ImunoiseError(Exception):
    """Base class of every error imunoise raises on purpose."""


class InputError(ImunoiseError, ValueError):
    """The data or the parameters given cannot be used as they are."""


class NonFiniteError(InputError):
    """A sample is NaN or infinite (the message names channel and index)."""


class TooShortError(InputError):
    """The record is too short for what was asked of it."""


class InvalidParameterError(InputError):
    """A parameter is outside its domain (rate <= 0, unknown name, ...)."""


class ShapeError(InputError):
    """An array has the wrong number of dimensions or the wrong length."""


class ConstantSeriesError(InputError):
    """The series does not vary (zero spread), so nothing can be estimated from it."""


class FitError(InputError):
    """A model cannot be fitted to these data (the order, or the data, do not allow it)."""


class ReadError(InputError):
    """A log cannot be read: missing, empty, not a table of numbers (names file and place)."""


class TextParseError(ReadError):
    """A field of a text table is not a number, or a line has the wrong number of fields.

    Raised by the core's text parser with ``line`` (1-based, in the file),
    ``column`` (0-based; None for a wrong field count) and ``text`` (the
    field or the line); the text reader turns it into a message that names
    the file and the column.
    """

    def __init__(
        self, message: str, line: int = 0, column: int | None = None, text: str = ""
    ) -> None:
        """Keep the message and where the problem is."""
        super().__init__(message)
        self.line = line
        self.column = column
        self.text = text


class CorruptFileError(ReadError):
    """A log is truncated or damaged (a bag, ULog, MAT or Parquet file that does not parse)."""


class UnsupportedFormatError(ReadError):
    """A file whose format imunoise does not read (the message lists those it does)."""


class MissingDataError(ReadError):
    """A topic, column, variable or field asked for is absent (the message lists those there)."""


class MixedRasterError(ReadError):
    """Channels asked for are sampled on different rasters (MDF groups, CAN frames at other rates).

    The message lists each channel's raster and the way out: one raster at a
    time, or ``raster=`` (``--raster``) to resample onto one.
    """


class DatabaseMismatchError(MissingDataError):
    """A CAN database (DBC, ARXML, KCD) does not describe the frames of the log it is given."""


class TimestampError(ReadError):
    """Timestamps go backwards (the message names the row and the way out)."""


class NonUniformError(InputError):
    """An analysis that needs uniform sampling was given gaps, repeats or jitter."""


class GuessWarning(UserWarning):
    """imunoise guessed something the file did not say (a unit, a time unit, channel names)."""


class SchedulerError(ImunoiseError):
    """The Dask scheduler of a batch cannot be reached, or its local cluster cannot start."""
