"""Kalibr ``imu.yaml``: the four noise figures Kalibr (and VINS, OpenVINS) read.

Kalibr takes continuous-time densities: ``*_noise_density`` is the white
noise N (rad/s/sqrt(Hz) for gyros, m/s^2/sqrt(Hz) for accelerometers) and
``*_random_walk`` the bias random walk K (rad/s^2/sqrt(Hz), m/s^3/sqrt(Hz)).
It discretises them with ``update_rate``. One value serves all three axes,
so one axis is chosen (by default the worst, the largest), and the values
may be inflated: Kalibr's own advice is to inflate static-log figures,
which miss the vibration and temperature of real motion. Where a log is too
short to resolve K on an axis, its upper bound from the curve
(``min ADEV(tau) sqrt(3/tau)``) stands in, and the comment says so.
"""

from __future__ import annotations

import numpy as np

from imunoise.analysis import Analysis, ChannelAnalysis
from imunoise.errors import InputError, InvalidParameterError

__all__ = ["kalibr_yaml"]


def _walk_bound(c: ChannelAnalysis) -> float:
    """Upper bound on K from the curve: K sqrt(tau/3) <= ADEV(tau) at every tau.

    Taken on the upper end of each point's interval, at its tightest tau.
    """
    r = c.allan
    high = np.where(np.isfinite(r.ci_high), r.ci_high, r.adev)
    return float(np.min(high * np.sqrt(3.0 / r.tau)))


def _pick(chans: list[ChannelAnalysis], key: str, axis: str) -> tuple[float, str]:
    vals = [(c.model.continuous[key].value, c.name) for c in chans]
    if key == "random_walk":
        vals = [
            (v, n) if v is not None else (_walk_bound(c), f"{n} (upper bound: not resolved)")
            for (v, n), c in zip(vals, chans, strict=True)
        ]
    known = [(v, n) for v, n in vals if v is not None]
    if not known:
        raise InputError(
            f"no {chans[0].sensor} channel has an identified {key.replace('_', ' ')}; "
            "a longer static log is needed"
        )
    if axis == "max":
        return max(known)
    if axis == "mean":
        return sum(v for v, _ in known) / len(known), "mean of " + ", ".join(n for _, n in known)
    for v, n in known:
        if n == axis:
            return v, n
    raise InvalidParameterError(f"axis {axis!r} is not one of {', '.join(n for _, n in known)}")


def kalibr_yaml(
    analysis: Analysis, *, axis: str = "max", inflate: float = 1.0, rostopic: str | None = None
) -> str:
    """The text of a Kalibr ``imu.yaml`` from an analysis.

    Parameters
    ----------
    analysis : Analysis
        Must hold at least one gyro or accelerometer channel.
    axis : str
        ``"max"`` (worst axis, default), ``"mean"``, or a channel name.
    inflate : float
        Factor applied to every figure (>= 1 recommended for real use).
    rostopic : str or None
        The IMU topic, when the log came from a bag.

    """
    if not inflate > 0:
        raise InvalidParameterError(f"inflate {inflate} must be positive")
    lines = [
        f"# Kalibr IMU noise model, written by imunoise from a static log at {analysis.rate:g} Hz.",
        "# noise_density: white noise N, continuous time; random_walk: bias random walk K,",
        "# continuous time (Kalibr discretises both with update_rate).",
        (
            f"# Axis chosen: {axis} (one value serves all three axes). "
            f"Inflation: x{inflate:g} {'(none)' if inflate == 1.0 else '(asked for)'}."
        ),
    ]
    for sensor, word, units in (
        ("accel", "accelerometer", ("m/s^2/sqrt(Hz)", "m/s^3/sqrt(Hz)")),
        ("gyro", "gyroscope", ("rad/s/sqrt(Hz)", "rad/s^2/sqrt(Hz)")),
    ):
        chans = [c for c in analysis.channels.values() if c.sensor == sensor]
        if not chans:
            continue
        nd, nd_axis = _pick(chans, "noise_density", axis)
        rw, rw_axis = _pick(chans, "random_walk", axis)
        lines += [
            f"{word}_noise_density: {nd * inflate:.6e}  # {units[0]}, from {nd_axis}",
            f"{word}_random_walk: {rw * inflate:.6e}  # {units[1]}, from {rw_axis}",
        ]
    if rostopic:
        lines.append(f"rostopic: {rostopic}")
    lines.append(f"update_rate: {analysis.rate:g}  # Hz")
    return "\n".join(lines) + "\n"
