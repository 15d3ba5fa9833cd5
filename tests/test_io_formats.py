"""NumPy, MATLAB (v5, v7.3), Parquet, R, ROS 1/2 bags and ULog: small files written here."""

from __future__ import annotations

import math
import shutil
from typing import TYPE_CHECKING

import h5py
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import rdata
import scipy.io

import imunoise
from bags import write_ros1, write_ros2
from conftest import SHARED, need
from imunoise.errors import (
    CorruptFileError,
    MissingDataError,
    ReadError,
    UnsupportedFormatError,
)
from imunoise.io import detect

if TYPE_CHECKING:
    from pathlib import Path

RNG = np.random.default_rng(11)
N = 400
GYRO = RNG.normal(0.0, 0.5, (N, 3))  # deg/s
ACC = RNG.normal(0.0, 0.01, (N, 3)) + np.array([0.0, 0.0, -1.0])  # g
DEG = math.pi / 180
KW = {"gyro_units": "deg/s", "accel_units": "g"}


def _check(rec: imunoise.Recording, rate: float) -> None:
    assert rec.names == ("gx", "gy", "gz", "ax", "ay", "az")
    assert rec.rate == pytest.approx(rate)
    np.testing.assert_allclose(rec.values[:, :3], GYRO * DEG, rtol=1e-12)
    np.testing.assert_allclose(rec.values[:, 3:], ACC * 9.80665, rtol=1e-12)


def test_npy_plain_and_structured(tmp_path: Path) -> None:
    f = tmp_path / "a.npy"
    np.save(f, np.hstack([GYRO, ACC]))
    assert detect(f) == "npy"
    _check(imunoise.read(f, rate=100.0, **KW), 100.0)
    s = np.zeros(N, dtype=[(n, "f8") for n in ("time", "gx", "gy", "gz", "ax", "ay", "az")])
    s["time"] = np.arange(N) / 250.0
    for j, n in enumerate(("gx", "gy", "gz")):
        s[n], s["a" + n[1]] = GYRO[:, j], ACC[:, j]
    np.save(tmp_path / "s.npy", s)
    _check(imunoise.read(tmp_path / "s.npy", **KW), 250.0)


def test_npz_counts_rate_and_time(tmp_path: Path) -> None:
    counts = RNG.integers(-100, 100, (N, 3)).astype(np.int16)
    f = tmp_path / "c.npz"
    np.savez(f, gyro_counts=counts, gyro_lsb_dps=0.05, fs_hz=100)
    rec = imunoise.read(f)
    assert rec.rate == 100.0
    assert rec.timing.rate_source == "file"
    assert rec.channels[0].source_unit == "counts:0.05deg/s"
    np.testing.assert_allclose(rec.values, counts * 0.05 * DEG, rtol=1e-15)
    # Declared counts in a gyro unit do the same.
    np.savez(tmp_path / "d.npz", gyro=counts, t=np.arange(N) / 100.0)
    rec2 = imunoise.read(tmp_path / "d.npz", gyro_units="counts:0.05deg/s")
    np.testing.assert_array_equal(rec.values, rec2.values)


def test_mat_v5_with_struct_and_transposed(tmp_path: Path) -> None:
    f = tmp_path / "v5.mat"
    scipy.io.savemat(f, {"imu": {"gyro": GYRO.T, "acc": ACC.T, "fs": 200.0}})  # MATLAB's 3 x n
    rec = imunoise.read(f, **KW)
    _check(rec, 200.0)
    assert any("transposed" in n for n in rec.notes)
    with pytest.raises(MissingDataError, match=r"no variable 'other'; it holds imu\.gyro"):
        imunoise.read(f, topic="other", **KW)


def test_mat_v73_hdf5(tmp_path: Path) -> None:
    # What MATLAB's save -v7.3 writes: a 512-byte header, then HDF5 with column-major arrays.
    f = tmp_path / "v73.mat"
    with h5py.File(f, "w", userblock_size=512) as h:
        for name, a in (("gyroReading", GYRO), ("accReading", ACC), ("t", np.arange(N) / 50.0)):
            d = h.create_dataset(name, data=np.atleast_2d(a).T if a.ndim == 2 else a[None, :])
            d.attrs["MATLAB_class"] = np.bytes_("double")
    with f.open("r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64".ljust(116, b" "))
    assert detect(f) == "mat"
    _check(imunoise.read(f, **KW), 50.0)


def test_parquet_with_a_timestamp_column(tmp_path: Path) -> None:
    f = tmp_path / "log.parquet"
    cols = {"time": pa.array(np.arange(N) * 10_000_000, pa.timestamp("ns"))}
    for j, ax in enumerate("xyz"):
        cols[f"gyro_{ax}"] = GYRO[:, j]
    for j, ax in enumerate("xyz"):
        cols[f"acc_{ax}"] = ACC[:, j]
    cols["label"] = ["static"] * N
    pq.write_table(pa.table(cols), f)
    rec = imunoise.read(f, **KW)
    _check(rec, 100.0)
    assert any("label" in n for n in rec.notes)


def test_r_files_written_by_rdata(tmp_path: Path) -> None:
    f = tmp_path / "m.rds"
    rdata.write_rds(f, np.hstack([GYRO, ACC]))
    _check(imunoise.read(f, rate=100.0, **KW), 100.0)
    rda = tmp_path / "two.rda"
    rdata.write_rda(rda, {"first": np.hstack([GYRO, ACC]), "second": np.zeros((N, 6))})
    with pytest.raises(MissingDataError, match=r"2 numeric objects \(first, second\); choose"):
        imunoise.read(rda, rate=100.0, **KW)
    _check(imunoise.read(rda, topic="first", rate=100.0, **KW), 100.0)


def test_rda_freq_attribute_from_the_real_file() -> None:
    # rdata writes no attribute beyond dim, so the `freq` one is tested on the real gmwm file.
    f = need(SHARED / "real" / "adis16405_calgary" / "adis_16405_imu1.rda")
    rec = imunoise.read(f, **KW)
    assert (rec.rate, rec.timing.rate_source) == (100.0, "file")


def test_ros1_bag_topics(tmp_path: Path) -> None:
    bag = write_ros1(tmp_path / "two.bag", {"/imu": (100, 100.0), "/imu2": (60, 50.0)})
    rec = imunoise.read(bag, topic="/imu")
    assert (len(rec), rec.rate, rec.format) == (100, 100.0, "rosbag1")
    np.testing.assert_allclose(rec["gz"], 3e-3 * np.arange(100), rtol=1e-12)
    np.testing.assert_allclose(rec["az"], 9.81 + 1e-3 * np.arange(100), rtol=1e-12)
    assert rec.meta["start_time_s"] == 1.6e9
    assert len(imunoise.read(bag, topic="/imu2")) == 60
    with pytest.raises(MissingDataError, match=r"2 Imu topics \(/imu, /imu2\); choose one"):
        imunoise.read(bag)
    with pytest.raises(MissingDataError, match=r"no topic '/nope'; the bag holds /chatter"):
        imunoise.read(bag, topic="/nope")
    with pytest.raises(MissingDataError, match="'/chatter' holds std_msgs/msg/String"):
        imunoise.read(bag, topic="/chatter")


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_ros2_bags(tmp_path: Path, storage: str) -> None:
    bag = write_ros2(tmp_path / "b", 120, 200.0, storage)
    rec = imunoise.read(bag)
    assert (len(rec), rec.rate, rec.format, rec.meta["topic"]) == (
        120,
        200.0,
        "rosbag2",
        "/imu/data",
    )
    np.testing.assert_allclose(rec["gy"], 2e-3 * np.arange(120), rtol=1e-12)
    inner = next(bag.glob("*.db3" if storage == "sqlite3" else "*.mcap"))
    assert len(imunoise.read(inner)) == 120  # the file inside the folder reads too


@pytest.mark.parametrize("cut", ["half", "header", "zeroed"])
def test_damaged_ros1_bag(tmp_path: Path, cut: str) -> None:
    good = write_ros1(tmp_path / "good.bag", {"/imu": (200, 100.0)}).read_bytes()
    bad = tmp_path / "bad.bag"
    damaged = {
        "half": good[: len(good) // 2],
        "header": good[:20],
        "zeroed": good[:4200] + bytes(2000) + good[6200:],
    }[cut]
    bad.write_bytes(damaged)
    with pytest.raises(CorruptFileError, match=r"bad\.bag: .*damaged"):
        imunoise.read(bad)
    assert bad.read_bytes() == damaged


def test_truncated_mcap(tmp_path: Path) -> None:
    bag = write_ros2(tmp_path / "b", 200, 100.0, "mcap")
    f = next(bag.glob("*.mcap"))
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    with pytest.raises(CorruptFileError, match="truncated or damaged"):
        imunoise.read(bag)


def test_ulog_truncated_and_topics(tmp_path: Path) -> None:
    src = need(SHARED / "real" / "px4_ulog" / "sample_appended_multiple.ulg")
    f = tmp_path / "cut.ulg"
    f.write_bytes(src.read_bytes()[:200_001])
    with pytest.raises(CorruptFileError, match=r"cut\.ulg: truncated: message \d+"):
        imunoise.read(f)
    with pytest.raises(MissingDataError, match="no topic 'sensor_gyro'; the log holds actuator"):
        imunoise.read(src, topic="sensor_gyro")
    rec = imunoise.read(src, topic="vehicle_attitude", columns=["q[0]"])
    assert rec.names == ("q[0]",)
    assert rec.channels[0].kind == "other"


def test_unsupported_and_unknown_files(tmp_path: Path) -> None:
    mdf = tmp_path / "x.mf4"
    mdf.write_bytes(b"MDF     4.10    " + bytes(100))
    with pytest.raises(CorruptFileError, match=r"not a readable MDF file .*truncated"):
        imunoise.read(mdf)
    blob = tmp_path / "x.bin"
    blob.write_bytes(bytes(range(256)))
    with pytest.raises(UnsupportedFormatError, match="a binary file of no known kind"):
        imunoise.read(blob)
    empty = tmp_path / "e.npy"
    empty.write_bytes(b"")
    with pytest.raises(ReadError, match="empty file"):
        imunoise.read(empty)


def test_real_mdf_and_can_logs_say_what_to_choose() -> None:
    # Read by imunoise.io.mdf and imunoise.io.can (tests/test_io_mdf_can.py): without a
    # choice of channels (MDF) or a database (CAN) they say what is needed.
    real = need(SHARED / "real")
    with pytest.raises(MissingDataError, match="no channel whose unit or name says gyro"):
        imunoise.read(real / "mdf4_asap2_demo" / "ASAP2_Demo_V171.mf4")
    for name in ("issue_1256.asc", "test_CanMessage.blf"):
        with pytest.raises(MissingDataError, match="a CAN log needs its database"):
            imunoise.read(real / "can_logs" / name)


def test_bag_folder_copied_is_read_like_the_original(tmp_path: Path) -> None:
    src = need(SHARED / "real" / "rosbag2_jackal_imu" / "jackal_imu_ros2_sqlite3")
    dst = tmp_path / "bag"
    shutil.copytree(src, dst)
    a, b = imunoise.read(src), imunoise.read(dst)
    np.testing.assert_array_equal(a.values, b.values)
