"""Chunk sources (imunoise.io.chunks): every streamed format gives what imunoise.read gives.

Each log is written here with simulated gyro data (known truth: imunoise's
simulator), then read both ways: the chunks joined must equal the
in-memory samples exactly (the same per-element conversions), the timing
report must equal read()'s (sums to rounding), and the streamed Allan
deviation the in-memory one to 1e-12 relative. The head the layout is
settled from is made shorter than the logs, so chunks past it are checked.
"""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import scipy.io

import imunoise
from bags import write_ros1, write_ros2
from conftest import SHARED, need
from imunoise.errors import (
    CorruptFileError,
    InvalidParameterError,
    MissingDataError,
    NonFiniteError,
    NonUniformError,
    ReadError,
    TimestampError,
)
from imunoise.io import chunks
from imunoise.io.chunks import chunk_source
from imunoise.io.stream_timing import TimingScan

if TYPE_CHECKING:
    from collections.abc import Callable
    from pathlib import Path

RATE = 100.0
N = 6000
GYRO = imunoise.simulate(N / RATE, RATE, arw=1e-3, bias_instability=1e-4, channels=3, seed=21)
TIME = np.arange(N) / RATE
DEG = math.pi / 180


@pytest.fixture(autouse=True)
def short_head(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(chunks, "HEAD", 1500)


def _npy(d: Path) -> tuple[Path, dict[str, Any]]:
    f = d / "log.npy"
    np.save(f, np.column_stack([TIME, GYRO]))
    return f, {"gyro_units": "rad/s"}


def _npy_fortran(d: Path) -> tuple[Path, dict[str, Any]]:
    f = d / "f.npy"
    np.save(f, np.asfortranarray(np.column_stack([TIME, GYRO / DEG]).astype(np.float32)))
    return f, {"gyro_units": "deg/s"}


def _parquet(d: Path) -> tuple[Path, dict[str, Any]]:
    f = d / "log.parquet"
    cols: dict[str, Any] = {"time": pa.array(np.arange(N) * 10_000_000, pa.timestamp("ns"))}
    cols |= {f"gyro_{a}": GYRO[:, j] / DEG for j, a in enumerate("xyz")}
    cols["label"] = ["static"] * N
    pq.write_table(pa.table(cols), f, row_group_size=1700)
    return f, {"gyro_units": "deg/s"}


def _csv(d: Path) -> tuple[Path, dict[str, Any]]:
    f = d / "log.csv"
    with f.open("w") as fh:
        fh.write("# a comment\ntime_ms,gx [deg/s],gy [deg/s],gz [deg/s],temp\n")
        rows = np.column_stack([TIME * 1e3, GYRO / DEG, np.full(N, 25.0)])
        np.savetxt(fh, rows, delimiter=",", fmt="%.17g")
    return f, {}


def _whitespace(d: Path) -> tuple[Path, dict[str, Any]]:
    f = d / "log.txt"
    with f.open("w") as fh:
        np.savetxt(fh, np.column_stack([TIME, GYRO]), delimiter="   ", fmt="%.17g")
    return f, {"gyro_units": "rad/s"}


def _mat5(d: Path) -> tuple[Path, dict[str, Any]]:
    f = d / "v5.mat"
    scipy.io.savemat(f, {"imu": {"gyro": GYRO.T / DEG, "fs": RATE}})
    return f, {"gyro_units": "deg/s"}


def _mat73(d: Path) -> tuple[Path, dict[str, Any]]:
    f = d / "v73.mat"
    with h5py.File(f, "w", userblock_size=512) as h:
        for name, a in (("gyroReading", GYRO / DEG), ("t", TIME), ("temp", np.ones((N, 2)))):
            ds = h.create_dataset(name, data=np.atleast_2d(a).T if a.ndim == 2 else a[None, :])
            ds.attrs["MATLAB_class"] = np.bytes_("double")
        h.create_dataset("wide", data=GYRO.T[:1])  # (1, n) without MATLAB_class: transposed
    with f.open("r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64".ljust(116, b" "))
    return f, {"gyro_units": "deg/s", "columns": ["gx", "gy", "gz", "wide"]}


def _ros1(d: Path) -> tuple[Path, dict[str, Any]]:
    return write_ros1(d / "imu.bag", {"/imu": (N, RATE)}, gyro=GYRO), {}


def _ros2(d: Path) -> tuple[Path, dict[str, Any]]:
    return write_ros2(d / "b2", N, RATE, "sqlite3", gyro=GYRO), {}


def _mcap(d: Path) -> tuple[Path, dict[str, Any]]:
    return write_ros2(d / "b3", N, RATE, "mcap", gyro=GYRO), {}


WRITERS: dict[str, Callable[[Path], tuple[Path, dict[str, Any]]]] = {
    "npy": _npy,
    "npy-fortran-float32": _npy_fortran,
    "parquet": _parquet,
    "csv": _csv,
    "whitespace": _whitespace,
    "mat-v5": _mat5,
    "mat-v7.3": _mat73,
    "rosbag1": _ros1,
    "rosbag2-sqlite3": _ros2,
    "rosbag2-mcap": _mcap,
}


def _timing(src: chunks.ChunkSource) -> tuple[float, str, imunoise.recording.Timing]:
    scan = TimingScan(src.table, src.time_index, src.given_rate)
    for t, v in src.timed():
        scan.add(t, v)
    return scan.finish(src.names)


def _same_timing(got: dict[str, Any], want: dict[str, Any]) -> None:
    assert got.keys() == want.keys()
    for k, w in want.items():
        g = got[k]
        if isinstance(w, dict):
            _same_timing(g, w)
        elif isinstance(w, float):
            assert g == pytest.approx(w, rel=1e-12, abs=1e-15), k
        else:
            assert g == w, k


@pytest.mark.parametrize("fmt", list(WRITERS))
def test_streamed_equals_in_memory(tmp_path: Path, fmt: str) -> None:
    path, kw = WRITERS[fmt](tmp_path)
    before = path.read_bytes() if path.is_file() else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # guesses, the same both ways
        rec = imunoise.read(path, **kw)
        src = chunk_source(path, rows=1000, **kw)
    assert src.names == rec.names
    assert src.channels == rec.channels
    assert src.format == rec.format
    assert dict(src.meta) == dict(rec.meta)
    assert src.notes == rec.notes
    joined = np.concatenate(list(src()))
    np.testing.assert_array_equal(joined, rec.values)
    rate, source, timing = _timing(src)
    assert (rate, source) == (rec.rate, rec.timing.rate_source)
    _same_timing(timing.to_dict(), rec.timing.to_dict())
    got = imunoise.allan_stream(src, taus="octave")
    want = imunoise.allan(rec.values, rec.rate, taus="octave")
    assert isinstance(got, tuple)
    assert isinstance(want, tuple)
    assert len(got) == len(want) == len(rec.names)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g.tau, w.tau)
        np.testing.assert_array_equal(g.n, w.n)
        np.testing.assert_allclose(g.avar, w.avar, rtol=1e-12, atol=0)
        np.testing.assert_allclose(g.ci_low, w.ci_low, rtol=1e-12, atol=0)
    if before is not None:
        assert path.read_bytes() == before


def test_the_chunks_are_the_size_asked_for(tmp_path: Path) -> None:
    path, kw = _parquet(tmp_path)
    sizes = [c.shape for c in chunk_source(path, rows=1000, **kw)()]
    assert sizes == [(1000, 3)] * 6
    path, kw = _ros1(tmp_path)
    assert [c.shape[0] for c in chunk_source(path, rows=4000)()] == [4000, 2000]


def _csv_with(tmp_path: Path, edit: Callable[[np.ndarray], None]) -> Path:
    rows = np.column_stack([TIME, GYRO])
    edit(rows)
    f = tmp_path / "bad.csv"
    with f.open("w") as fh:
        fh.write("time,gx,gy,gz\n")
        np.savetxt(fh, rows, delimiter=",", fmt="%.17g")
    return f


def _same_error(path: Path, exc: type[Exception], **kw: Any) -> None:
    """read() (then require_uniform) and the streamed path raise the same error."""
    with pytest.raises(exc) as mem:
        imunoise.read(path, gyro_units="rad/s", **kw).require_uniform("Allan analysis")
    with pytest.raises(exc) as streamed:
        imunoise.allan_stream(chunk_source(path, gyro_units="rad/s", rows=700, **kw))
    assert str(streamed.value) == str(mem.value)


def test_backward_time_past_the_head_is_refused_as_read_does(tmp_path: Path) -> None:
    def back(rows: np.ndarray) -> None:
        rows[4321, 0] = rows[4319, 0]
        rows[5000, 0] = 0.0

    _same_error(_csv_with(tmp_path, back), TimestampError)


def test_nan_timestamp_past_the_head(tmp_path: Path) -> None:
    def nan(rows: np.ndarray) -> None:
        rows[3999, 0] = np.nan

    _same_error(_csv_with(tmp_path, nan), ReadError)


def test_gap_and_repeat_past_the_head_refused_pointing_to_fill(tmp_path: Path) -> None:
    def gap(rows: np.ndarray) -> None:
        rows[4000:, 0] += 0.5
        rows[5001, 0] = rows[5000, 0]

    _same_error(_csv_with(tmp_path, gap), NonUniformError)
    with pytest.raises(NonUniformError, match="--fill interpolate"):
        imunoise.allan_stream(chunk_source(_csv_with(tmp_path, gap), gyro_units="rad/s"))


def test_nan_sample_past_the_head(tmp_path: Path) -> None:
    def nan(rows: np.ndarray) -> None:
        rows[4567, 2] = np.nan
        rows[4600, 1] = np.inf

    _same_error(_csv_with(tmp_path, nan), NonFiniteError)


def test_bad_input_same_errors_as_read(tmp_path: Path) -> None:
    path, kw = _parquet(tmp_path)
    cases: list[tuple[Path, dict[str, Any], type[Exception]]] = [
        (tmp_path / "none.csv", {}, ReadError),
        (path, {"columns": ["gyro_w"], **kw}, MissingDataError),
        (path, {"gyro_units": "furlongs"}, InvalidParameterError),
        (path, {"rate": -1.0, **kw}, InvalidParameterError),
        (path, {"time_unit": "fortnights", **kw}, InvalidParameterError),
    ]
    (tmp_path / "empty.csv").write_text("")
    (tmp_path / "header.csv").write_text("t,gx\n")
    cases += [(tmp_path / "empty.csv", {}, ReadError), (tmp_path / "header.csv", {}, ReadError)]
    cut = tmp_path / "cut.parquet"
    cut.write_bytes(path.read_bytes()[:3000])
    cases.append((cut, {}, CorruptFileError))
    bag, _ = _ros1(tmp_path)
    cases.append((bag, {"topic": "/nope"}, MissingDataError))
    for p, options, exc in cases:
        with pytest.raises(exc) as mem:
            imunoise.read(p, **options)
        with pytest.raises(exc) as streamed:
            chunk_source(p, **options)
        if exc is CorruptFileError:  # pyarrow's own words differ by the call that failed
            head, tail = str(mem.value).split(" (")[0], str(mem.value)[-20:]
            assert str(streamed.value).startswith(head)
            assert str(streamed.value).endswith(tail)
        else:
            assert str(streamed.value) == str(mem.value), p


def test_what_is_not_streamed_says_so(tmp_path: Path) -> None:
    f = tmp_path / "a.npz"
    np.savez(f, gyro=GYRO, fs=RATE)
    with pytest.raises(InvalidParameterError, match="npz logs are not streamed"):
        chunk_source(f)
    path, kw = _csv(tmp_path)
    with pytest.raises(InvalidParameterError, match="fill='interpolate' is not streamed"):
        chunk_source(path, fill="interpolate", **kw)


def test_many_distinct_steps_fix_the_period_early(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Jittery float timestamps: every step differs. With the rate given the
    # period is known, and the report equals read()'s; without it, the rate
    # is the median of the steps seen before the cap, and a note says so.
    monkeypatch.setattr("imunoise.io.stream_timing.DISTINCT", 64)
    rng = np.random.default_rng(3)

    def jitter(rows: np.ndarray) -> None:
        rows[:, 0] += rng.uniform(-5e-4, 5e-4, N)
        rows[3000:, 0] += 0.1  # a gap after the cap

    f = _csv_with(tmp_path, jitter)
    rec = imunoise.read(f, rate=RATE, gyro_units="rad/s")
    rate, source, timing = _timing(chunk_source(f, rate=RATE, gyro_units="rad/s"))
    assert (rate, source) == (RATE, "given")
    _same_timing(timing.to_dict(), rec.timing.to_dict())
    src = chunk_source(f, gyro_units="rad/s")
    scan = TimingScan(src.table, src.time_index, None)
    for t, v in src.timed():
        scan.add(t, v)
    rate, source, timing = scan.finish(src.names)
    assert source == "timestamps"
    assert rate == pytest.approx(RATE, rel=2e-3)
    assert timing.gaps >= 1
    assert any("distinct values" in n for n in scan.notes)


REAL = SHARED / "real"
REAL_LOGS = [
    "rosbag1_boat_static/imu_static_1.bag",
    "rosbag1_robot_localization/test2.bag",
    "rosbag1_imu_tools_phidgets/phidgets_imu_upside_down.bag",
    "rosbag2_jackal_imu/jackal_imu_ros2_sqlite3",
    "rosbag2_jackal_imu/jackal_imu_ros2_mcap",
    "px4_ulog/sample.ulg",
    "px4_ulog/sample_appended_multiple.ulg",
]


@pytest.mark.parametrize("name", REAL_LOGS)
def test_real_logs_stream_as_they_read(name: str) -> None:
    path = need(REAL / name)
    rec = imunoise.read(path)
    src = chunk_source(path, rows=2000)
    assert src.channels == rec.channels
    assert src.notes == rec.notes
    np.testing.assert_array_equal(np.concatenate(list(src())), rec.values)
    rate, _, timing = _timing(src)
    assert rate == rec.rate
    _same_timing(timing.to_dict(), rec.timing.to_dict())
    # Allan of the samples, streamed (a plain source: no timing check) and in memory ...
    got = imunoise.allan_stream(src.__call__, rec.rate, taus="octave")
    want = imunoise.allan(rec.values, rec.rate, taus="octave")
    assert isinstance(got, tuple)
    assert isinstance(want, tuple)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(g.avar, w.avar, rtol=1e-12, atol=0)
    # ... and, from the file, the timing checked as in memory.
    if rec.timing.uniform:
        imunoise.allan_stream(src, taus="octave")
        return
    with pytest.raises(NonUniformError) as mem:
        rec.require_uniform("Allan analysis")
    with pytest.raises(NonUniformError) as streamed:
        imunoise.allan_stream(src, taus="octave")
    assert str(streamed.value) == str(mem.value)
