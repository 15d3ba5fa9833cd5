"""MDF files and CAN logs: logs written here with known truth, the real ones, and bad input.

The logs written here carry simulated gyros (``imunoise.simulate``, white
rate noise N = 1e-3 rad/s/sqrt(s), i.e. 3.4377 deg/sqrt(h)): the MDF one as
raw integer counts with a linear conversion in the file, the CAN one as
int16 counts of 0.01 deg/s packed here with numpy (not with cantools, so the
decoding is checked against an independent encoder) and decoded with the
small DBC below. ``imunoise analyze`` must recover N within 3 % (its 1-sigma
error on 300 s at 100 Hz is about 1.5 %).
"""

from __future__ import annotations

import json
import math
import re
from typing import TYPE_CHECKING

import can
import numpy as np
import pytest
from asammdf import MDF, Signal

import imunoise
from conftest import SHARED, need
from imunoise.cli import main
from imunoise.errors import (
    CorruptFileError,
    DatabaseMismatchError,
    MissingDataError,
    MixedRasterError,
    ReadError,
)
from imunoise.io import detect

if TYPE_CHECKING:
    from pathlib import Path

REAL = SHARED / "real"
N_RAD = 1e-3  # rad/s/sqrt(s)
N_DEG_H = N_RAD * 180 / math.pi * 60  # deg/sqrt(h) = 3.4377
RATE = 100.0
DURATION = 300.0

DBC = """VERSION ""

NS_ :

BS_:

BU_: IMU

BO_ 256 Gyro: 6 IMU
 SG_ YawRate : 0|16@1- (0.01,0) [-327.68|327.67] "deg/s" Vector__XXX
 SG_ RollRate : 16|16@1- (0.01,0) [-327.68|327.67] "deg/s" Vector__XXX
 SG_ PitchRate : 32|16@1- (0.01,0) [-327.68|327.67] "deg/s" Vector__XXX

BO_ 257 Accel: 3 IMU
 SG_ AccelX : 0|16@1- (0.001,-1) [-33.768|31.767] "m/s^2" Vector__XXX
 SG_ Counter : 16|8@1+ (1,0) [0|255] "" Vector__XXX
"""


def _gyro_counts(seed: int = 5) -> np.ndarray:
    """(n, 3) int16 counts of 0.01 deg/s of three simulated gyros."""
    g = imunoise.simulate(DURATION, RATE, arw=N_RAD, seed=seed, channels=3)
    return np.round(np.rad2deg(g) / 0.01).astype("<i2")


def write_can(path: Path, *, accel_rate: float | None = 50.0, n: int | None = None) -> Path:
    """A CAN log of the Gyro frame at 100 Hz (and the Accel frame at ``accel_rate``)."""
    counts = _gyro_counts()[:n]
    start = 1_700_000_000.0
    frames = [(start + k / RATE, 0x100, counts[k].tobytes()) for k in range(counts.shape[0])]
    if accel_rate is not None:
        m = int(counts.shape[0] * accel_rate / RATE)
        raw = np.round((np.full(m, 9.81) + 1.0) / 0.001).astype("<i2")
        frames += [
            (start + 0.003 + k / accel_rate, 0x101, raw[k].tobytes() + bytes([k % 256]))
            for k in range(m)
        ]
    frames.append((start + 0.5, 0x7FF, b"\x01\x02"))  # an id the DBC does not know
    frames.sort()
    with can.Logger(path) as log:
        for t, fid, data in frames:
            log(can.Message(timestamp=t, arbitration_id=fid, data=data, is_extended_id=False))
    return path


@pytest.fixture(scope="module")
def bench(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("bench")
    (d / "imu.dbc").write_text(DBC)
    out = {"dbc": d / "imu.dbc", "blf": write_can(d / "bench.blf")}
    counts = _gyro_counts(seed=7)
    t = np.arange(counts.shape[0]) / RATE
    lin = {"a": 0.01, "b": 0.0}  # linear conversion of the file: deg/s = 0.01 * counts
    sigs = [
        Signal(counts[:, j], t, name=f"Gyro{ax}", unit="deg/s", conversion=lin)
        for j, ax in enumerate("XYZ")
    ]
    t2 = np.arange(2 * counts.shape[0]) / (2 * RATE)
    acc = Signal(np.full(t2.size, 1.0), t2, name="AccX", unit="g")
    for name, version in (("bench.mf4", "4.10"), ("bench3.mdf", "3.30")):
        with MDF(version=version) as m:
            m.append(sigs, comment="gyro 100 Hz")
            m.append([acc], comment="accel 200 Hz")
            m.save(d / name)
        out[name] = d / name
    return out


def _analyze(args: list[str], tmp: Path) -> dict:
    js = tmp / "a.json"
    assert main(["analyze", *args, "--json", str(js)]) == 0
    return json.loads(js.read_text())["channels"]


def _check_n(channels: dict, names: list[str]) -> None:
    for name in names:
        n = channels[name]["terms"]["N"]
        assert n["unit"] == "deg/sqrt(h)"
        assert n["value"] == pytest.approx(N_DEG_H, rel=0.03), name


def test_mdf_gyros_by_pattern_and_analyze_recovers_n(
    bench: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rec = imunoise.read(bench["bench.mf4"], columns="Gyro*")
    assert rec.names == ("gx", "gy", "gz")  # recognised as gyro axes by their names
    assert rec.format == "mdf"
    assert rec.rate == 100.0
    assert len(rec) == int(DURATION * RATE)
    assert [c.source_unit for c in rec.channels] == ["deg/s"] * 3
    # The linear conversion of the file and deg/s -> rad/s, exactly.
    counts = _gyro_counts(seed=7)
    np.testing.assert_allclose(rec["gy"], counts[:, 1] * 0.01 * math.pi / 180, rtol=1e-15)
    _check_n(_analyze([str(bench["bench.mf4"]), "--columns", "Gyro*"], tmp_path), rec.names)
    capsys.readouterr()


def test_mdf3_and_dat_read_like_mdf4(bench: dict[str, Path], tmp_path: Path) -> None:
    four = imunoise.read(bench["bench.mf4"], columns=["GyroX", "GyroZ"])
    three = imunoise.read(bench["bench3.mdf"], columns=["GyroX", "GyroZ"])
    dat = tmp_path / "inca.dat"
    dat.write_bytes(bench["bench3.mdf"].read_bytes())
    assert detect(dat) == "mdf"
    np.testing.assert_array_equal(three.values, four.values)
    np.testing.assert_array_equal(
        imunoise.read(dat, columns=["GyroX", "GyroZ"]).values, three.values
    )


def test_mdf_default_channels_mixed_rasters_and_resampling(bench: dict[str, Path]) -> None:
    # Without columns: every channel whose unit says gyro or accel; here on two rasters.
    with pytest.raises(
        MixedRasterError, match=r"on 2 rasters: .*AccX \(group 1: 60000 samples at 200 Hz\)"
    ):
        imunoise.read(bench["bench.mf4"])
    rec = imunoise.read(bench["bench.mf4"], columns={"gz": "GyroZ", "ax": "AccX"}, raster="GyroZ")
    assert rec.names == ("gz", "ax")
    assert rec.rate == 100.0
    assert rec.channels[1].source_unit == "g"
    np.testing.assert_allclose(rec["ax"], 9.80665)
    assert any("resampled AccX linearly onto the raster of GyroZ" in n for n in rec.notes)
    rec = imunoise.read(bench["bench.mf4"], columns="GyroX,AccX", raster=0.02)
    assert rec.rate == 50.0
    assert len(rec) == int(DURATION * 50)  # the common span 0 .. 299.99 s on 0.02 s


def test_mdf_missing_channel_lists_near_names(bench: dict[str, Path]) -> None:
    with pytest.raises(MissingDataError, match=r"no channel 'GyroQ' \(near names: .*'GyroX'"):
        imunoise.read(bench["bench.mf4"], columns=["GyroQ"])
    with pytest.raises(MissingDataError, match="no channel 'Yaw'"):
        imunoise.read(bench["bench.mf4"], columns=["Yaw*"])


def test_truncated_mdf(bench: dict[str, Path], tmp_path: Path) -> None:
    data = bench["bench.mf4"].read_bytes()
    for frac in (0.5, 0.999):
        cut = tmp_path / f"cut{frac}.mf4"
        cut.write_bytes(data[: int(len(data) * frac)])
        with pytest.raises(
            CorruptFileError, match=r"not a readable MDF file .*truncated or damaged"
        ):
            imunoise.read(cut, columns="GyroX")


def test_can_blf_decoded_with_the_dbc_and_analyze_recovers_n(
    bench: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sig = "YawRate,RollRate,PitchRate"
    rec = imunoise.read(bench["blf"], dbc=bench["dbc"], signals=sig)
    assert rec.format == "can"
    assert rec.names == ("YawRate", "RollRate", "PitchRate")
    assert len(rec) == int(DURATION * RATE)
    assert rec.rate == pytest.approx(100.0, rel=1e-6)  # epoch stamps: float64 rounding
    assert rec.timing.uniform
    assert rec.meta["start_time_s"] == 1_700_000_000.0
    counts = _gyro_counts()
    np.testing.assert_allclose(rec.values, counts * 0.01 * math.pi / 180, rtol=1e-12)
    _check_n(
        _analyze([str(bench["blf"]), "--dbc", str(bench["dbc"]), "--signals", sig], tmp_path),
        list(rec.names),
    )
    capsys.readouterr()


def test_can_offset_scaling_other_ids_and_mixed_rates(bench: dict[str, Path]) -> None:
    acc = imunoise.read(bench["blf"], dbc=bench["dbc"], signals=["AccelX"])
    assert acc.rate == pytest.approx(50.0, rel=1e-6)
    np.testing.assert_allclose(acc["ax"], 9.81, atol=1e-12)  # 0.001 * raw - 1, m/s^2
    assert acc.channels[0].kind == "accel"
    with pytest.raises(
        MixedRasterError, match=r"AccelX \(frame Accel 0x101: 15000 samples at 50 Hz\)"
    ):
        imunoise.read(bench["blf"], dbc=bench["dbc"], signals="YawRate,AccelX")
    both = imunoise.read(bench["blf"], dbc=bench["dbc"], signals="YawRate,AccelX", raster="YawRate")
    assert both.names == ("YawRate", "ax")
    # The span both cover: Accel frames run from 3 ms to 299.983 s, Gyro frames from 0 to 299.99.
    assert len(both) == int(DURATION * RATE) - 2
    counter = imunoise.read(bench["blf"], dbc=bench["dbc"], signals="Accel.Counter")
    assert counter.channels[0].kind == "other"
    np.testing.assert_array_equal(counter["Counter"][:300], np.arange(300) % 256)


@pytest.mark.parametrize("ext", ["asc", "trc", "log"])
def test_can_text_logs_agree_with_blf(bench: dict[str, Path], tmp_path: Path, ext: str) -> None:
    f = write_can(tmp_path / f"bench.{ext}", accel_rate=None, n=2000)
    assert detect(f) == "can"
    rec = imunoise.read(f, dbc=bench["dbc"], signals="YawRate")
    blf = imunoise.read(bench["blf"], dbc=bench["dbc"], signals="YawRate")
    np.testing.assert_array_equal(rec.values, blf.values[:2000])
    np.testing.assert_allclose(rec.time, blf.time[:2000], atol=1e-6)  # text: us or 0.1 ms


def test_can_missing_signal_and_database(bench: dict[str, Path], tmp_path: Path) -> None:
    with pytest.raises(
        MissingDataError, match=r"no signal 'YawRat' in the database \(near names: 'YawRate'"
    ):
        imunoise.read(bench["blf"], dbc=bench["dbc"], signals="YawRat")
    with pytest.raises(
        MissingDataError, match=r"needs its database .* the log holds ids 0x100 \(30000 frames\)"
    ):
        imunoise.read(bench["blf"])
    bad = tmp_path / "bad.dbc"
    bad.write_text("BO_ x y z\n")
    with pytest.raises(ReadError, match="not a readable CAN database"):
        imunoise.read(bench["blf"], dbc=bad, signals="YawRate")


def test_dbc_that_does_not_match_the_log(bench: dict[str, Path]) -> None:
    log = need(REAL / "can_logs" / "issue_1256.asc")
    with pytest.raises(
        DatabaseMismatchError,
        match=r"no frame of id 0x100 \(message Gyro of imu.dbc, which carries YawRate\); the log "
        r"holds ids 0x64 \(795 frames\), 0x11 \(265 frames\), 0x12 \(159 frames\).*none of them",
    ):
        imunoise.read(log, dbc=bench["dbc"], signals="YawRate")


def test_truncated_blf(bench: dict[str, Path], tmp_path: Path) -> None:
    data = bench["blf"].read_bytes()
    cut = tmp_path / "cut.blf"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(CorruptFileError, match="truncated: its header says"):
        imunoise.read(cut, dbc=bench["dbc"], signals="YawRate")
    # A header that says no size (a logger that died) is checked object by object.
    whole = bytearray(data[: len(data) - 100])
    whole[16:24] = bytes(8)
    cut.write_bytes(bytes(whole))
    with pytest.raises(CorruptFileError, match="runs past the end of the file"):
        imunoise.read(cut, dbc=bench["dbc"], signals="YawRate")


def test_options_for_other_formats_are_refused(tmp_path: Path) -> None:
    f = tmp_path / "g.csv"
    f.write_text("t,gx\n0,0.1\n0.01,0.2\n0.02,0.1\n")
    with pytest.raises(imunoise.errors.InvalidParameterError, match="applies to CAN logs"):
        imunoise.read(f, dbc="x.dbc", gyro_units="rad/s")
    with pytest.raises(imunoise.errors.InvalidParameterError, match="applies to MDF files"):
        imunoise.read(f, raster=0.01, gyro_units="rad/s")


# --- the real files (../shared/data/real, README sections 9 and 10)


def test_real_inca_mdf4_rasters_and_conversions() -> None:
    f = need(REAL / "mdf4_asap2_demo" / "ASAP2_Demo_V171.mf4")
    rec = imunoise.read(f, columns=["ASAM.M.SCALAR.FLOAT64.IDENTICAL"])
    assert len(rec) == 12_402
    assert rec.rate == 1000.0
    assert rec.channels[0].unit == "hours"  # the unit of the file, not SI: not a sensor
    x4 = imunoise.read(f, columns=["ASAM.M.SCALAR.UBYTE.FORM_X_PLUS_4"])
    assert (len(x4), x4.rate) == (1_240, 100.0)
    with MDF(f) as m:
        raw = m.get("ASAM.M.SCALAR.UBYTE.FORM_X_PLUS_4", raw=True).samples
    np.testing.assert_array_equal(x4.values[:, 0], raw.astype(float) + 4.0)  # rational: x + 4
    d = imunoise.read(f, columns=["ASAM.M.SCALAR.SBYTE.IDENTICAL.DISCRETE"])
    assert (len(d), d.rate) == (124, 10.0)
    with pytest.raises(ReadError, match=r"is not numeric: its conversion \(value to text\)"):
        imunoise.read(f, columns=["ASAM.M.SCALAR.UBYTE.TAB_VERB_NO_DEFAULT_VALUE"])
    with pytest.raises(MixedRasterError, match=r"at 100 Hz.*at 1000 Hz"):
        imunoise.read(
            f, columns=["ASAM.M.SCALAR.UBYTE.FORM_X_PLUS_4", "ASAM.M.SCALAR.FLOAT64.IDENTICAL"]
        )


def test_real_can_logs() -> None:
    from imunoise.io.can import inventory

    inv = inventory(need(REAL / "can_logs" / "issue_1256.asc"))
    ids = {e["id"]: e for e in inv["can_ids"]}
    assert sum(e["frames"] for e in ids.values()) == 1_457
    assert len(ids) == 6
    assert (ids["0x64"]["frames"], ids["0x11"]["frames"], ids["0x12"]["frames"]) == (795, 265, 159)
    assert ids["0x64"]["rate_hz"] == pytest.approx(100.0, rel=1e-3)
    small = inventory(need(REAL / "can_logs" / "logfile.asc"))
    assert sum(e["frames"] for e in small["can_ids"]) + small["skipped_frames"] == 20
    for name in ("test_CanMessage.blf", "test_CanFdMessage.blf"):
        blf = inventory(need(REAL / "can_logs" / name))
        assert sum(e["frames"] for e in blf["can_ids"]) == 2


# --- the CLI


def test_info_lists_groups_ids_and_signals(
    bench: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["info", str(bench["bench.mf4"]), "--columns", "Gyro*"]) == 0
    out = capsys.readouterr().out
    assert "group 0: 30000 samples at 100 Hz (raster 0.01 s)" in out
    assert "group 1: 60000 samples at 200 Hz (raster 0.005 s)" in out
    assert "GyroX" in out
    assert "[deg/s]" in out
    assert "linear" in out
    # A CAN log without a choice of signals: the ids, and what the DBC decodes.
    assert main(["info", str(bench["blf"]), "--dbc", str(bench["dbc"])]) == 0
    out = capsys.readouterr().out
    assert re.search(r"0x100 +30000 frames +100 Hz +6 B +Gyro\n", out)
    assert "signals: YawRate [deg/s], RollRate [deg/s], PitchRate [deg/s]" in out
    assert re.search(r"0x7FF +1 frames +- +2 B +\(not in the database\)", out)
    assert "channels:  none read" in out
    assert "2 rasters" in out
    real = REAL / "mdf4_asap2_demo" / "ASAP2_Demo_V171.mf4"
    if real.exists():
        assert main(["info", str(real)]) == 0
        out = capsys.readouterr().out
        assert "MDF:       version 4.10, 7 channel group(s)" in out
        assert "group 4: 12402 samples at 1000 Hz" in out
        assert "ASAM.M.SCALAR.UBYTE.FORM_X_PLUS_4" in out
        assert "rational" in out


def _bad(tmp: Path, bench: dict[str, Path]) -> dict[str, tuple[list[str], str]]:
    mf4, blf, dbc = str(bench["bench.mf4"]), str(bench["blf"]), str(bench["dbc"])
    (tmp / "cut.mf4").write_bytes(bench["bench.mf4"].read_bytes()[:20_000])
    (tmp / "cut.blf").write_bytes(bench["blf"].read_bytes()[:20_000])
    return {
        "missing channel": ([mf4, "--columns", "GyroQ"], "(near names: 'GyroZ', 'GyroY', 'GyroX')"),
        "missing signal": ([blf, "--dbc", dbc, "--signals", "Yaw"], "near names: 'YawRate'"),
        "mixed rasters": ([mf4, "--columns", "GyroX,AccX"], "on 2 rasters"),
        "mixed rates": ([blf, "--dbc", dbc, "--signals", "YawRate,AccelX"], "--raster SIGNAL"),
        "truncated MDF": (["cut.mf4", "--columns", "GyroX"], "not a readable MDF file"),
        "truncated BLF": (["cut.blf", "--dbc", dbc, "--signals", "YawRate"], "truncated"),
        "bad raster": ([mf4, "--columns", "GyroX,AccX", "--raster", "Gyro"], "near: GyroX"),
    }


@pytest.mark.parametrize(
    "case",
    [
        "missing channel",
        "missing signal",
        "mixed rasters",
        "mixed rates",
        "truncated MDF",
        "truncated BLF",
        "bad raster",
    ],
)
@pytest.mark.parametrize("command", ["info", "analyze"])
def test_bad_bench_logs_through_the_cli(  # noqa: PLR0917  (fixtures and parameters)
    bench: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    command: str,
    case: str,
) -> None:
    args, message = _bad(tmp_path, bench)[case]
    monkeypatch.chdir(tmp_path)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    out = tmp_path / "out.json"
    assert main([command, *args, "--json", str(out)]) == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if not ln.startswith("warning: ")]
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    assert message in lines[0]
    assert "Traceback" not in err
    assert not out.exists()
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before
