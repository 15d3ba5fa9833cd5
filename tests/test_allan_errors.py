"""Bad input to imunoise.allan: a clear ImunoiseError that says what and where."""

from __future__ import annotations

import numpy as np
import pytest

import imunoise
from imunoise import (
    InvalidParameterError,
    NonFiniteError,
    ShapeError,
    TooShortError,
)


def test_nan_names_the_sample() -> None:
    y = np.zeros(100)
    y[42] = np.nan
    with pytest.raises(NonFiniteError, match=r"sample 42 is NaN"):
        imunoise.allan(y, 100.0)


def test_inf_in_a_channel_names_channel_and_sample() -> None:
    y = np.zeros((100, 3))
    y[7, 2] = np.inf
    with pytest.raises(NonFiniteError, match=r"channel 2: sample 7 is inf"):
        imunoise.allan(y, 100.0)


def test_nan_in_angle_input() -> None:
    x = np.arange(50.0)
    x[3] = -np.inf
    with pytest.raises(NonFiniteError, match="sample 3 is -inf"):
        imunoise.allan(x, 1.0, input="angle")


def test_errors_are_value_errors() -> None:
    with pytest.raises(ValueError, match="rate"):
        imunoise.allan(np.zeros(10), 0.0)


@pytest.mark.parametrize("rate", [0.0, -1.0, np.nan, np.inf, "fast"])
def test_bad_rate(rate: object) -> None:
    with pytest.raises(InvalidParameterError, match="rate"):
        imunoise.allan(np.zeros(100), rate)  # type: ignore[arg-type]


def test_tau_below_sample_period() -> None:
    with pytest.raises(InvalidParameterError, match=r"tau 0.001 s .* below the sample period"):
        imunoise.allan(np.zeros(1000), 100.0, taus=[0.001, 1.0])


def test_too_short_for_any_tau() -> None:
    with pytest.raises(TooShortError, match="2 samples are too few"):
        imunoise.allan(np.zeros(2), 1.0, kind="hadamard")
    with pytest.raises(TooShortError, match="too few"):
        imunoise.allan(np.zeros(1), 1.0)
    with pytest.raises(TooShortError):
        imunoise.allan(np.arange(100.0), 1.0, taus=[60.0])


def test_long_taus_are_dropped_with_a_warning() -> None:
    with pytest.warns(UserWarning, match="60 s .* too long"):
        r = imunoise.allan(np.random.default_rng(0).standard_normal(100), 1.0, taus=[1.0, 60.0])
    assert r.tau.tolist() == [1.0]


def test_wrong_shape() -> None:
    with pytest.raises(ShapeError, match=r"shape \(2, 3, 4\)"):
        imunoise.allan(np.zeros((2, 3, 4)), 1.0)
    with pytest.raises(ShapeError, match="no channels"):
        imunoise.allan(np.zeros((10, 0)), 1.0)
    with pytest.raises(ShapeError):
        imunoise.allan(["a", "b"], 1.0)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"kind": "allan"}, "unknown Allan kind 'allan'; choose one of standard"),
        ({"taus": "weekly"}, "unknown tau grid"),
        ({"input": "phase"}, "unknown input"),
        ({"ci": 1.5}, "confidence level"),
        ({"noise": "pink"}, "unknown noise type"),
        ({"noise": 5}, "noise exponent"),
        ({"taus": [1.0, -2.0]}, "position 1"),
    ],
)
def test_bad_parameters(kwargs: dict[str, object], pattern: str) -> None:
    with pytest.raises(InvalidParameterError, match=pattern):
        imunoise.allan(np.zeros(1000), 10.0, **kwargs)  # type: ignore[arg-type]


def test_multichannel_gives_one_result_per_column() -> None:
    rng = np.random.default_rng(3)
    data = rng.standard_normal((20_000, 3)) * np.array([1.0, 2.0, 4.0])
    rs = imunoise.allan(data, 100.0, taus="octave")
    assert isinstance(rs, tuple)
    assert len(rs) == 3
    for c, r in enumerate(rs):
        alone = imunoise.allan(np.ascontiguousarray(data[:, c]), 100.0, taus="octave")
        np.testing.assert_array_equal(r.adev, alone.adev)
        np.testing.assert_array_equal(r.ci_high, alone.ci_high)


def test_result_is_frozen_and_serialisable() -> None:
    r = imunoise.allan(np.random.default_rng(0).standard_normal(1000), 10.0)
    with pytest.raises(AttributeError):
        r.kind = "standard"  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        r.adev[0] = 1.0
    d = r.to_dict()
    assert d["tau_s"] == r.tau.tolist()
    assert d["kind"] == "overlapping"
    assert len(d["ci_low"]) == len(r)
