"""Every real log in ../shared/data/real reads to the sample counts and rates of its README.

The expected figures are those of /work/shared/data/real/README.md (counted there
with pyreadr/rdata, rosbags, pyulog and scipy); units are those it states.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import imunoise
from conftest import SHARED, need

REAL = SHARED / "real"

# (path, reader options, samples, nominal rate Hz, mean rate Hz or None, duration s)
CASES = [
    *[
        (
            f"adis16405_calgary/adis_16405_imu{k}.rda",
            {"gyro_units": "deg/s", "accel_units": "g"},
            1_000_000,
            100.0,
            None,
            9999.99,
        )
        for k in (1, 2, 3, 4, 5)
    ],
    (
        "hipnuc_ch104/ch104.mat",
        {"rate": 100.0, "gyro_units": "deg/s", "accel_units": "g"},
        321_253,
        100.0,
        None,
        3212.52,
    ),
    (
        "hfi_static_10hz/imu_data.txt",
        {"gyro_units": "rad/s", "accel_units": "g"},
        27_963,
        10.0,
        9.86,
        2835.3,
    ),
    ("rosbag1_boat_static/imu_static_1.bag", {}, 1_071, 10.0, 10.0, 107.0),
    ("rosbag1_boat_static/imu_static_2.bag", {}, 1_144, 10.0, 10.0, 114.3),
    ("rosbag1_robot_localization/test1.bag", {}, 11_865, 30.01, 30.01, 395.3),
    ("rosbag1_robot_localization/test2.bag", {}, 3_061, 50.0, 50.0, 61.2),
    ("rosbag2_jackal_imu/jackal_imu_ros2_sqlite3", {}, 3_061, 50.0, 50.0, 61.2),
    ("rosbag2_jackal_imu/jackal_imu_ros2_mcap", {}, 3_061, 50.0, 50.0, 61.2),
    ("rosbag1_imu_tools_phidgets/phidgets_imu_upside_down.bag", {}, 13_964, 250.0, 248.3, 56.2),
    ("px4_ulog/sample.ulg", {}, 17_070, 250.0, 247.8, 68.9),
    ("px4_ulog/sample_appended_multiple.ulg", {}, 2_373, 250.0, None, 9.6),
]


@pytest.mark.parametrize(
    ("path", "kw", "n", "rate", "mean_rate", "duration"), CASES, ids=[c[0] for c in CASES]
)
def test_real_log_counts_and_rates(  # noqa: PLR0917  (the columns of CASES)
    path: str, kw: dict, n: int, rate: float, mean_rate: float | None, duration: float
) -> None:
    f = need(REAL / path)
    before = f.stat().st_mtime_ns if f.is_file() else None
    rec = imunoise.read(f, **kw)
    assert len(rec) == n
    assert rec.rate == pytest.approx(rate, rel=2e-3)  # README: rates to 2-4 digits
    if mean_rate is not None:
        assert rec.timing.mean_rate == pytest.approx(mean_rate, abs=0.05)  # README rounds
    assert rec.duration == pytest.approx(duration, abs=0.06)
    assert rec.names == ("gx", "gy", "gz", "ax", "ay", "az")
    assert np.isfinite(rec.values).all()
    if before is not None:
        assert f.stat().st_mtime_ns == before


def _g_norm(rec: imunoise.Recording) -> float:
    return float(np.median(np.linalg.norm(rec.values[:, 3:], axis=1)) / 9.80665)


def test_static_logs_read_one_g_in_the_units_of_the_readme() -> None:
    # README: |a| about 1.017 g (ADIS), 1.007 g (HiPNUC), 1.074 (hfi), a_z about -9.88 (Phidgets).
    with pytest.warns(imunoise.errors.GuessWarning, match="guessed deg/s"):
        adis = imunoise.read(need(REAL / "adis16405_calgary/adis_16405_imu1.rda"))
    assert [c.source_unit for c in adis.channels] == ["deg/s"] * 3 + ["g"] * 3
    assert _g_norm(adis) == pytest.approx(1.017, abs=0.005)
    with pytest.warns(imunoise.errors.GuessWarning, match="multiple of 0.01"):
        hip = imunoise.read(need(REAL / "hipnuc_ch104/ch104.mat"), rate=100.0)
    assert [c.source_unit for c in hip.channels] == ["deg/s"] * 3 + ["g"] * 3
    assert _g_norm(hip) == pytest.approx(1.007, abs=0.005)
    phid = imunoise.read(need(REAL / "rosbag1_imu_tools_phidgets/phidgets_imu_upside_down.bag"))
    assert float(np.mean(phid["az"])) == pytest.approx(-9.88, abs=0.02)


def test_adis_rda_and_its_counts_npz_agree() -> None:
    # README: counts x LSB give back the .rda values to within 4e-16 (imu1).
    rda = imunoise.read(
        need(REAL / "adis16405_calgary/adis_16405_imu1.rda"), gyro_units="deg/s", accel_units="g"
    )
    npz = imunoise.read(need(REAL / "adis16405_calgary/adis_16405_imu1_counts.npz"))
    assert npz.channels[0].source_unit == "counts:0.05deg/s"
    assert npz.rate == 100.0
    np.testing.assert_allclose(npz.values, rda.values, rtol=0, atol=1e-12)
    # The gyro steps are exactly 0.05 deg/s: the quantisation the README names.
    steps = np.unique(np.round(np.diff(np.sort(np.unique(rda["gx"]))) / (0.05 * math.pi / 180), 9))
    assert steps[0] == 1.0


def test_imu4_keeps_its_disturbance() -> None:
    # README: imu4 has gyro spikes up to 17 deg/s; nothing is cleaned on reading.
    rec = imunoise.read(
        need(REAL / "adis16405_calgary/adis_16405_imu4.rda"), gyro_units="deg/s", accel_units="g"
    )
    peak = float(np.max(np.abs(rec.values[:, :3]))) * 180 / math.pi
    assert 15.0 < peak < 20.0


def test_non_uniform_logs_are_reported_and_mended() -> None:
    # hfi: dt takes 0.10, 0.11 and 0.12 s (README): jitter up to 0.02 s, no gap.
    hfi = imunoise.read(
        need(REAL / "hfi_static_10hz/imu_data.txt"), gyro_units="rad/s", accel_units="g"
    )
    assert hfi.timing.max_jitter == pytest.approx(0.02, abs=1e-6)
    assert hfi.timing.gaps == 0
    assert not hfi.timing.uniform
    with pytest.raises(imunoise.errors.NonUniformError, match=r"jitters by up to 0\.02 s"):
        hfi.require_uniform("Allan analysis")
    mended = imunoise.read(
        need(REAL / "hfi_static_10hz/imu_data.txt"),
        gyro_units="rad/s",
        accel_units="g",
        fill="interpolate",
    )
    assert mended.timing.uniform
    assert len(mended) == round(2835.33 * 10) + 1
    # Phidgets: "some drops" (mean 248.3 Hz against 250): gaps counted and located.
    ph = imunoise.read(need(REAL / "rosbag1_imu_tools_phidgets/phidgets_imu_upside_down.bag"))
    assert ph.timing.gaps > 0
    assert ph.timing.first_gap is not None
    dt = np.diff(ph.time)
    T = 1 / ph.rate
    gaps = dt > 1.5 * T
    assert ph.timing.gaps == int(gaps.sum())
    assert ph.timing.missing_time == pytest.approx(float(np.sum(dt[gaps] - T)), rel=1e-12)
    assert ph.timing.first_gap == int(np.argmax(gaps))
