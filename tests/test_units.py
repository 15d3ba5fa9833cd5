"""Units: exact factors to SI, counts with a scale, refusals, and the magnitude guess."""

from __future__ import annotations

import math

import numpy as np
import pytest

from imunoise.errors import InvalidParameterError
from imunoise.units import STANDARD_GRAVITY, guess_unit, parse_unit


@pytest.mark.parametrize(
    ("text", "kind", "factor"),
    [
        ("rad/s", "gyro", 1.0),
        ("deg/s", "gyro", math.pi / 180),
        ("dps", "gyro", math.pi / 180),
        ("°/s", "gyro", math.pi / 180),
        ("deg/h", "gyro", math.pi / 180 / 3600),
        ("rad/h", "gyro", 1 / 3600),
        ("mdps", "gyro", math.pi / 180 / 1000),
        ("m/s^2", "accel", 1.0),
        ("m/s2", "accel", 1.0),
        ("g", "accel", 9.80665),
        ("mg", "accel", 9.80665e-3),
        ("counts:0.05deg/s", "gyro", 0.05 * math.pi / 180),
        ("counts:1/16.4 deg/s", "gyro", math.pi / 180 / 16.4),
        ("counts:1/2048g", "accel", 9.80665 / 2048),
        ("counts: 0.00333 g", "accel", 0.00333 * 9.80665),
    ],
)
def test_factors_are_exact(text: str, kind: str, factor: float) -> None:
    u = parse_unit(text)
    assert u.kind == kind
    assert u.factor == pytest.approx(factor, rel=1e-15)


def test_one_g_is_standard_gravity() -> None:
    # CGPM 1901: 9.80665 m/s^2 exactly.
    assert STANDARD_GRAVITY == 9.80665
    assert parse_unit("g").to_si(np.array([1.0, -2.0])).tolist() == [9.80665, -19.6133]


@pytest.mark.parametrize(
    ("text", "kind", "pattern"),
    [
        ("furlong/s", None, "unknown unit 'furlong/s'; use one of rad/s"),
        ("g", "gyro", "'g' is a accel unit, given for gyro"),
        ("deg/s", "accel", "is a gyro unit"),
        ("counts:x deg/s", None, "counts:SCALE UNIT"),
        ("counts:0 deg/s", None, "counts:SCALE UNIT"),
        ("counts:1/0g", None, "counts:SCALE UNIT"),
    ],
)
def test_bad_units_are_refused(text: str, kind: str | None, pattern: str) -> None:
    with pytest.raises(InvalidParameterError, match=pattern):
        parse_unit(text, kind)  # type: ignore[arg-type]


def test_guess_accelerometer_from_the_norm_at_rest() -> None:
    rng = np.random.default_rng(1)
    at_rest_g = np.column_stack([rng.normal(0, 0.01, 1000)] * 2 + [rng.normal(-1.0, 0.01, 1000)])
    assert guess_unit("accel", at_rest_g)[0].name == "g"
    assert guess_unit("accel", at_rest_g * 9.80665)[0].name == "m/s^2"
    assert guess_unit("accel", at_rest_g * 1000)[0].name == "mg"


def test_guess_gyro_from_magnitudes_and_round_steps() -> None:
    rng = np.random.default_rng(2)
    rad = rng.normal(0, 0.01, (5000, 3))
    assert guess_unit("gyro", rad)[0].name == "rad/s"
    assert guess_unit("gyro", np.degrees(rad) * 20)[0].name == "deg/s"
    # Small values that are all multiples of 0.01 (an LSB written in deg/s, the HiPNUC file).
    quantised = np.round(rad * 10, 2)
    unit, why = guess_unit("gyro", quantised)
    assert unit.name == "deg/s"
    assert "multiple of 0.01" in why
