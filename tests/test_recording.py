"""The Recording and its timing report, on samples with known gaps, repeats, jitter and NaN."""

from __future__ import annotations

import numpy as np
import pytest

from imunoise.errors import MissingDataError, NonFiniteError, NonUniformError
from imunoise.recording import Channel, Recording, analyse_timing, fill_samples

GX = [Channel("gx", "gyro", "rad/s", "rad/s")]


def test_uniform_record() -> None:
    rec = Recording.from_arrays(np.arange(1000) / 200.0, np.zeros(1000), GX)
    t = rec.timing
    assert (len(rec), rec.rate, t.gaps, t.repeats, t.backward, t.nonfinite) == (
        1000,
        200.0,
        0,
        0,
        0,
        0,
    )
    assert t.duration == pytest.approx(999 / 200.0)
    assert t.mean_rate == pytest.approx(200.0)
    assert t.jitter < 1e-15
    assert t.uniform
    rec.require_uniform()  # no error


def test_gaps_counted_with_missing_time_and_first_place() -> None:
    t = np.arange(100) / 100.0
    t = np.delete(t, [10, 11, 12, 50])  # 3 samples missing after sample 9, 1 after sample 46
    tm = analyse_timing(
        t, np.zeros((t.size, 1)), ["gx"], 100.0, rate_source="given", timestamps=True
    )
    assert tm.gaps == 2
    assert tm.first_gap == 9
    assert tm.missing_time == pytest.approx(0.04)  # (0.04 - 0.01) + (0.02 - 0.01)
    assert tm.largest_gap == pytest.approx(0.04)
    assert "2 gap(s)" in tm.problems()[0]


def test_repeats_backward_jitter_and_nan() -> None:
    t = np.arange(20) / 10.0
    t[5] = t[4]  # a repeat at sample 5
    t[12] = t[11] - 0.05  # steps back after 11, then 0.15 s forward (a regular-size step? no: gap)
    v = np.zeros((20, 2))
    v[7, 1] = np.nan
    v[9, 0] = np.inf
    tm = analyse_timing(t, v, ["gx", "gy"], 10.0, rate_source="given", timestamps=True)
    assert (tm.repeats, tm.first_repeat) == (1, 5)
    assert (tm.backward, tm.first_backward) == (1, 11)
    assert (tm.nonfinite, tm.first_nonfinite, tm.first_nonfinite_channel) == (2, 7, "gy")
    assert not tm.uniform
    jit = np.arange(50) / 10.0 + np.where(np.arange(50) % 2, 0.02, 0.0)  # +-0.02 s: 20 % of T
    tj = analyse_timing(jit, np.zeros((50, 1)), ["gx"], 10.0, rate_source="given", timestamps=True)
    assert tj.max_jitter == pytest.approx(0.02)
    assert tj.jitter == pytest.approx(0.02, rel=0.02)  # steps alternate 0.12 / 0.08 s
    assert "jitters by up to 0.02 s (20 % of 0.1 s" in tj.problems()[0]


def test_require_uniform_names_the_first_problem_and_fill() -> None:
    v = np.zeros(100)
    v[42] = np.nan
    rec = Recording.from_arrays(None, v, GX, rate=100.0, source="log.csv")
    with pytest.raises(
        NonFiniteError, match=r"log.csv: channel gx: sample 42 is NaN .*--fill interpolate"
    ):
        rec.require_uniform("Allan analysis")
    t = np.delete(np.arange(100) / 100.0, [30])
    rec = Recording.from_arrays(t, np.zeros(99), GX, rate=100.0)
    with pytest.raises(
        NonUniformError, match=r"1 gap\(s\) .* after sample 29: Allan .*interpolate"
    ):
        rec.require_uniform("Allan analysis")


def test_fill_interpolate_mends_gaps_jitter_and_nan_exactly_on_a_line() -> None:
    # A straight line in time survives linear interpolation exactly.
    t = np.delete(np.arange(200) / 100.0, [20, 21, 22, 150])
    t[60] += 0.004  # 40 % jitter on one sample
    v = (3.0 * t + 1.0)[:, None].copy()
    v[100, 0] = np.nan
    t2, v2, actions = fill_samples(t, v, 100.0, "interpolate")
    assert t2.size == 200
    np.testing.assert_allclose(np.diff(t2), 0.01, atol=1e-12)
    np.testing.assert_allclose(v2[:, 0], 3.0 * t2 + 1.0, atol=1e-12)
    assert any("interpolated 1 NaN/Inf" in a for a in actions)
    assert any("2 gap(s) bridged" in a for a in actions)


def test_fill_drop_removes_repeats_backward_and_nonfinite() -> None:
    t = np.array([0.0, 0.1, 0.1, 0.3, 0.2, 0.4, 0.5])
    v = np.array([[0.0], [1.0], [2.0], [3.0], [4.0], [np.nan], [6.0]])
    t2, v2, actions = fill_samples(t, v, 10.0, "drop")
    assert t2.tolist() == [0.0, 0.1, 0.3, 0.5]
    assert v2[:, 0].tolist() == [0.0, 1.0, 3.0, 6.0]
    assert len(actions) == 3


def test_recording_access_and_dict() -> None:
    rec = Recording.from_arrays(
        None,
        np.arange(30.0).reshape(10, 3),
        [
            Channel("gx", "gyro", "rad/s"),
            Channel("gy", "gyro", "rad/s"),
            Channel("ax", "accel", "m/s^2"),
        ],
        rate=10.0,
    )
    assert rec["gy"].tolist() == list(np.arange(1.0, 30.0, 3))
    assert list(rec) == ["gx", "gy", "ax"]
    assert rec.select(["ax", "gx"]).values[1].tolist() == [5.0, 3.0]
    with pytest.raises(MissingDataError, match="no channel 'az'; it has gx, gy, ax"):
        rec["az"]
    with pytest.raises(ValueError, match="read-only"):
        rec.values[0, 0] = 1.0
    d = rec.to_dict()
    assert d["samples"] == 10
    assert d["timing"]["uniform"] is True
    assert "values" not in d
    assert rec.to_dict(samples=True)["values"]["ax"][0] == 2.0
