"""The main job: from a static log to each axis's noise terms.

:func:`analyze` removes each channel's mean, computes its overlapping Allan
deviation with intervals (all channels in parallel, in the Rust core),
checks that the log is static and no channel is constant, and identifies
the IEEE 952 terms (:func:`imunoise.identify`). The result, an
:class:`Analysis`, feeds the terminal table, the JSON, the Kalibr
``imu.yaml`` and the report.

>>> import numpy as np, imunoise
>>> from imunoise.analysis import analyze
>>> g = imunoise.simulate(3600.0, 100.0, arw=1e-4, seed=1, channels=3)   # rad/s
>>> a = analyze(g, 100.0, names=["gx", "gy", "gz"], sensors=["gyro"] * 3)
>>> sorted(a.channels), a.channels["gx"].model.terms["N"].unit
(['gx', 'gy', 'gz'], 'deg/sqrt(h)')
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from imunoise import __version__, _core
from imunoise.allan import AllanResult, allan
from imunoise.errors import InputError, InvalidParameterError, ShapeError
from imunoise.noise import NoiseModel, identify

__all__ = [
    "Analysis",
    "ChannelAnalysis",
    "MotionError",
    "analyze",
    "identified",
    "motion_notes",
    "refuse_constant",
    "static_check",
    "static_check_means",
]

#: Thresholds of the static check, on 1 s averages: gyro rate [rad/s]
#: (5 deg/s) and specific-force magnitude change [m/s^2].
MOTION_GYRO = math.radians(5.0)
MOTION_ACCEL = 0.5
#: Fraction of 1 s windows allowed above the thresholds (short disturbances).
MOTION_FRACTION = 0.01


class MotionError(InputError):
    """The log does not look static (Allan analysis of noise needs a static log)."""


@dataclass(frozen=True)
class ChannelAnalysis:
    """One channel's Allan deviation and noise model."""

    name: str
    sensor: str
    unit: str
    mean: float
    allan: AllanResult
    model: NoiseModel

    def to_dict(self) -> dict[str, Any]:
        """The JSON schema of ``imunoise analyze --json`` for one channel."""
        m = self.model.to_dict()
        a = self.allan.to_dict()
        return {
            "sensor": self.sensor,
            "unit": self.unit,
            "mean": self.mean,
            "method": m["method"],
            "terms": m["terms"],
            "continuous": m["continuous"],
            "discrete": m["discrete"],
            "allan": {k: a[k] for k in ("tau_s", "adev", "ci_low", "ci_high", "n")},
        }


@dataclass(frozen=True)
class Analysis:
    """Every channel of a log, analysed."""

    rate: float
    channels: dict[str, ChannelAnalysis]
    notes: tuple[str, ...] = ()
    input: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The ``--json`` document."""
        return {
            "imunoise_version": __version__,
            "input": dict(self.input),
            "notes": list(self.notes),
            "channels": {k: c.to_dict() for k, c in self.channels.items()},
        }


def static_check(
    values: npt.NDArray[np.float64], rate: float, sensors: Sequence[str], names: Sequence[str]
) -> list[str]:
    """Reasons the log is not static (empty when it is); short bursts as notes.

    A 1 s average of a gyro axis more than 5 deg/s from the axis median, or
    an accelerometer axis more than 0.5 m/s^2 from its median, counts as
    motion; a log with more than 1 % of such windows is moving.
    ``values``: ``(n_samples, n_channels)``, SI.
    """
    v = np.asarray(values, dtype=np.float64)
    windows = _core.column_summary(v if v.ndim == 2 else v[:, None], _window(rate))[4]
    return static_check_means(windows, sensors, names)


def _window(rate: float) -> int:
    """Samples of the static check's 1 s averages at ``rate`` Hz.

    1 for a rate that is not finite: :func:`imunoise.allan` then refuses it by name.
    """
    return max(1, round(rate)) if math.isfinite(rate) else 1


def static_check_means(
    means: npt.NDArray[np.float64], sensors: Sequence[str], names: Sequence[str]
) -> list[str]:
    """:func:`static_check` from the 1 s averages, ``(windows, channels)`` (a streamed log's)."""
    if means.shape[0] < 2:
        return []
    dev = np.abs(means - np.median(means, axis=0))
    limit = np.array([MOTION_GYRO if s == "gyro" else MOTION_ACCEL for s in sensors])
    moving = dev > limit
    out = []
    for j, name in enumerate(names):
        frac = float(moving[:, j].mean())
        if frac > MOTION_FRACTION:
            out.append(
                f"channel {name} moves: {100 * frac:.1f} % of its 1 s averages are more than "
                f"{limit[j]:g} {'rad/s' if sensors[j] == 'gyro' else 'm/s^2'} from its median "
                f"(first at {np.argmax(moving[:, j]):d} s)"
            )
        elif frac > 0:
            warnings.warn(
                f"channel {name}: {int(moving[:, j].sum())} short disturbance(s) "
                f"(first at {np.argmax(moving[:, j]):d} s); they raise the Allan deviation",
                stacklevel=4,
            )
    return out


def _validated(
    values: npt.ArrayLike,
    names: Sequence[str],
    sensors: Sequence[str],
    units: Sequence[str] | None,
    window: int,
) -> tuple[npt.NDArray[np.float64], list[str], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(values as (n, k) float64, units, means (k,), ``window``-sample means), or the reason.

    One pass of the core over every channel (``_core.column_summary``)
    gives the means, the extremes for the constant check, the first
    non-finite sample and the static check's window averages.
    """
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 1:
        v = v[:, None]
    if v.ndim != 2 or v.shape[1] != len(names) or len(sensors) != len(names):
        raise ShapeError(
            f"values of shape {v.shape} do not match {len(names)} names and "
            f"{len(sensors)} sensor kinds"
        )
    for s in sensors:
        if s not in ("gyro", "accel"):
            raise InvalidParameterError(f"sensor kind {s!r}: choose 'gyro' or 'accel'")
    unit_list = (
        list(units) if units is not None else ["rad/s" if s == "gyro" else "m/s^2" for s in sensors]
    )
    means, low, high, bad, windows = _core.column_summary(v, window)
    if (bad >= 0).any():
        # The earliest bad sample, the leftmost channel among equals.
        j = int(np.argmin(np.where(bad >= 0, bad, np.iinfo(np.int64).max)))
        i = int(bad[j])
        raise InputError(
            f"channel {names[j]}: sample {i} is {v[i, j]}; mend the log first "
            "(--fill interpolate or drop)"
        )
    if v.shape[0]:
        refuse_constant(high - low, v[0], names, unit_list)
    return v, unit_list, means, windows


def refuse_constant(
    spread: npt.NDArray[np.float64],
    first: npt.NDArray[np.float64],
    names: Sequence[str],
    units: Sequence[str],
) -> None:
    """Refuse a channel whose ``spread`` (max - min) is 0; ``first``: each one's first sample."""
    for j, name in enumerate(names):
        if spread[j] == 0.0:
            raise InputError(
                f"channel {name} is constant ({first[j]:g} {units[j]}): a dead, saturated "
                "or coarsely quantized axis has no noise to analyse; leave it out (--columns)"
            )


def analyze(
    values: npt.ArrayLike,
    rate: float,
    *,
    names: Sequence[str],
    sensors: Sequence[str],
    units: Sequence[str] | None = None,
    method: str = "fit",
    taus: str | npt.ArrayLike = "log",
    allow_motion: bool = False,
    ci: float = 0.683,
    seed: int = 0,
    input_info: dict[str, Any] | None = None,
    on_step: Callable[[str, int, int], None] | None = None,
) -> Analysis:
    """Allan deviation and IEEE 952 terms of every channel of a static log.

    Parameters
    ----------
    values : (n_samples, n_channels) array_like
        Samples in SI: rad/s for gyro channels, m/s^2 for accelerometers.
    rate : float
        Sample rate, Hz.
    names, sensors : sequences of str
        Channel names and their sensor kinds (``"gyro"`` or ``"accel"``).
    units : sequence of str, optional
        Unit of each channel (defaults: rad/s, m/s^2).
    method : str
        ``"fit"`` or ``"slopes"`` (see :func:`imunoise.identify`).
    taus : str or array_like
        Tau grid (default about 10 a decade).
    allow_motion : bool
        Go on with a log that does not look static.
    ci : float
        Confidence level of the Allan intervals and the terms'.
    seed : int
        Seed of the bootstrap intervals.
    input_info : dict, optional
        What to record of the input (path, format, timing) in the result.
    on_step : callable, optional
        Called as ``on_step(what, done, total)`` as the work proceeds (the
        command line's progress bar).

    Raises
    ------
    MotionError
        The log is not static and ``allow_motion`` is False.
    InputError
        A channel is constant (a quantized, dead or saturated axis).

    """
    v, unit_list, means, windows = _validated(values, names, sensors, units, _window(rate))
    notes = motion_notes(static_check_means(windows, sensors, names), allow_motion)
    steps = 1 + len(names)
    if on_step:
        on_step(f"Allan deviation of {len(names)} channels", 0, steps)
    # The core integrates each channel into phase with its mean removed
    # (compensated), so the samples go in as they are, uncopied.
    results = allan(v, rate, taus=taus, ci=ci)
    per = results if isinstance(results, tuple) else (results,)
    channels = identified(
        per, means, names, sensors, unit_list, method=method, ci=ci, seed=seed, on_step=on_step
    )
    return Analysis(
        rate=float(rate), channels=channels, notes=tuple(notes), input=dict(input_info or {})
    )


def motion_notes(reasons: list[str], allow_motion: bool) -> list[str]:
    """The notes of a moving log (``reasons`` from :func:`static_check`), or MotionError."""
    if reasons and not allow_motion:
        raise MotionError(
            "the log does not look static: "
            + "; ".join(reasons)
            + ". Allan analysis of sensor noise needs a static log; "
            "pass --allow-motion to analyse it anyway"
        )
    return list(reasons)


def identified(
    per: Sequence[AllanResult],
    means: npt.NDArray[np.float64],
    names: Sequence[str],
    sensors: Sequence[str],
    units: Sequence[str],
    *,
    method: str,
    ci: float,
    seed: int,
    on_step: Callable[[str, int, int], None] | None = None,
) -> dict[str, ChannelAnalysis]:
    """Each channel's noise model identified from its Allan deviation ``per[j]``.

    The channels are identified on a pool of threads, one a core: the
    bootstrap's chi-squared quantiles (scipy ufuncs) and the core's fits
    both release the GIL. Each channel's bootstrap is seeded by ``seed``
    alone, so the results are those of a loop, in any order.
    """
    steps = 1 + len(names)
    channels = {}
    with ThreadPoolExecutor(max_workers=min(len(names), os.cpu_count() or 1) or 1) as pool:
        futures = [
            pool.submit(identify, per[j], method, sensor=sensors[j], ci=ci, seed=seed)
            for j in range(len(names))
        ]
        models = []
        for j, (name, fut) in enumerate(zip(names, futures, strict=True)):
            if on_step:
                on_step(f"noise terms of {name}", 1 + j, steps)
            models.append(fut.result())
    for j, (name, model) in enumerate(zip(names, models, strict=True)):
        channels[name] = ChannelAnalysis(
            name=name,
            sensor=sensors[j],
            unit=units[j],
            mean=float(means[j]),
            allan=per[j],
            model=model,
        )
    return channels
