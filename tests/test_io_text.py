"""Delimited text logs: layouts, headers, time units, columns, and bad files."""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING

import numpy as np
import pytest

import imunoise
from imunoise.errors import (
    GuessWarning,
    InvalidParameterError,
    MissingDataError,
    ReadError,
    TimestampError,
)

if TYPE_CHECKING:
    from pathlib import Path

RNG = np.random.default_rng(7)
N = 500
GYRO = RNG.normal(0.0, 0.5, (N, 3))  # deg/s
ACC = RNG.normal(0.0, 0.01, (N, 3)) + np.array([0.0, 0.0, 1.0])  # g
DEG = math.pi / 180


def _write(path: Path, header: str | None, time: np.ndarray | None, sep: str = ",") -> Path:
    cols = [GYRO, ACC] if time is None else [time[:, None], GYRO, ACC]
    data = np.hstack(cols)
    with path.open("w") as f:
        if header is not None:
            f.write(header + "\n")
        np.savetxt(f, data, delimiter=sep, fmt="%.10g")
    return path


def _check_values(rec: imunoise.Recording) -> None:
    assert rec.names == ("gx", "gy", "gz", "ax", "ay", "az")
    np.testing.assert_allclose(rec.values[:, :3], GYRO * DEG, rtol=1e-9)
    np.testing.assert_allclose(rec.values[:, 3:], ACC * 9.80665, rtol=1e-9)


@pytest.mark.parametrize(
    ("name", "scale", "unit"),
    [
        ("time", 1.0, "s"),
        ("t_ms", 1e3, "ms"),
        ("timestamp_us", 1e6, "us"),
        ("time [ns]", 1e9, "ns"),
    ],
)
def test_header_time_units_in_the_name(tmp_path: Path, name: str, scale: float, unit: str) -> None:
    t = 1000.0 + np.arange(N) / 200.0
    header = f"{name},gyro_x [deg/s],gyro_y [deg/s],gyro_z [deg/s],acc_x [g],acc_y [g],acc_z [g]"
    f = _write(tmp_path / "log.csv", header, np.round(t * scale, 3))
    rec = imunoise.read(f)
    assert rec.rate == pytest.approx(200.0, rel=1e-9)
    np.testing.assert_allclose(rec.time, t, rtol=1e-12)
    assert rec.timing.rate_source == "timestamps"
    assert rec.meta["time_column"] == name
    assert not any("guessed" in n for n in rec.notes), unit
    _check_values(rec)


@pytest.mark.parametrize(("scale", "unit"), [(1.0, "s"), (1e3, "ms"), (1e6, "us"), (1e9, "ns")])
def test_time_unit_guessed_from_the_steps(tmp_path: Path, scale: float, unit: str) -> None:
    t = np.arange(N) / 100.0
    f = _write(tmp_path / "log.csv", "t,gx,gy,gz,ax,ay,az", np.round(t * scale, 6))
    rec = imunoise.read(f, gyro_units="deg/s", accel_units="g")
    assert any(n.startswith(f"time unit of column 't': {unit}, detected") for n in rec.notes)
    assert rec.rate == pytest.approx(100.0)
    # Declared, the same file reads without a guess.
    rec2 = imunoise.read(f, gyro_units="deg/s", accel_units="g", time_unit=unit)
    np.testing.assert_array_equal(rec.time, rec2.time)


def test_headerless_whitespace_with_time_first(tmp_path: Path) -> None:
    # Runs of blanks and a blank at each line end, like the hfi log.
    f = tmp_path / "log.txt"
    t = 5.0 + np.arange(N) / 50.0
    rows = np.hstack([t[:, None], GYRO, ACC])
    f.write_text("".join("  " + "   ".join(f"{x:.10g}" for x in r) + " \n" for r in rows))
    rec = imunoise.read(f, gyro_units="deg/s", accel_units="g")
    assert rec.rate == pytest.approx(50.0)
    assert rec.meta["delimiter"] == "whitespace"
    assert any("column 0 taken as time" in n for n in rec.notes)
    _check_values(rec)


@pytest.mark.parametrize("sep", ["\t", ";", " "])
def test_tsv_semicolon_and_single_blank(tmp_path: Path, sep: str) -> None:
    f = _write(tmp_path / "log.txt", sep.join(["gx", "gy", "gz", "ax", "ay", "az"]), None, sep)
    rec = imunoise.read(f, rate=100.0, gyro_units="deg/s", accel_units="g")
    assert len(rec) == N
    assert rec.timing.timestamps is False
    assert rec.time[-1] == pytest.approx((N - 1) / 100.0)
    _check_values(rec)


def test_units_row_and_comments(tmp_path: Path) -> None:
    f = tmp_path / "log.csv"
    body = "\n".join(",".join(f"{x:.10g}" for x in r) for r in np.hstack([GYRO, ACC]))
    f.write_text("# logger v1\n# static test\nwx,wy,wz,ax,ay,az\ndps,dps,dps,g,g,g\n" + body + "\n")
    rec = imunoise.read(f, rate=100.0)  # units from the second line: no guess
    assert [c.source_unit for c in rec.channels] == ["deg/s"] * 3 + ["g"] * 3
    _check_values(rec)


def test_columns_by_index_name_and_mapping(tmp_path: Path) -> None:
    t = np.arange(N) / 100.0
    f = _write(tmp_path / "log.csv", "time,gx,gy,gz,ax,ay,az", t)
    kw = {"gyro_units": "deg/s", "accel_units": "g"}
    assert imunoise.read(f, columns=[2], **kw).names == ("gy",)
    assert imunoise.read(f, columns=["az", "gx"], **kw).names == ("az", "gx")
    rec = imunoise.read(f, columns="time=0,gz=1", **kw)  # the CLI's text form
    assert rec.names == ("gz",)
    np.testing.assert_allclose(rec["gz"], GYRO[:, 0] * DEG, rtol=1e-9)
    with pytest.raises(MissingDataError, match=r"column 9 asked for; the file has 7 column\(s\)"):
        imunoise.read(f, columns=[9], **kw)
    with pytest.raises(MissingDataError, match="no column 'mx'; it has 'time', 'gx'"):
        imunoise.read(f, columns=["mx"], **kw)


def test_other_columns_are_left_out_and_can_be_asked_for(tmp_path: Path) -> None:
    f = tmp_path / "log.csv"
    f.write_text("t,gx,temp\n0,0.1,20\n0.01,0.2,20.5\n0.02,0.3,21\n")
    rec = imunoise.read(f, gyro_units="rad/s")
    assert rec.names == ("gx",)
    assert any("temp" in n for n in rec.notes)
    rec = imunoise.read(f, gyro_units="rad/s", columns=["gx", "temp"])
    assert rec["temp"].tolist() == [20.0, 20.5, 21.0]
    assert rec.channels[1].kind == "other"


def test_nan_fields_are_kept_and_reported(tmp_path: Path) -> None:
    f = tmp_path / "log.csv"
    f.write_text("t,gx\n0,1\n0.1,\n0.2,nan\n0.3,4\n0.4,inf\n")
    rec = imunoise.read(f, gyro_units="rad/s")
    assert rec.timing.nonfinite == 3
    assert rec.timing.first_nonfinite == 1
    mended = imunoise.read(f, gyro_units="rad/s", fill="interpolate")
    assert mended["gx"].tolist() == pytest.approx([1.0, 2.0, 3.0, 4.0, 4.0])
    assert mended.timing.nonfinite == 0
    assert any("interpolated 3" in a for a in mended.timing.actions)


def test_unit_guess_warns_and_names_the_guess(tmp_path: Path) -> None:
    f = _write(tmp_path / "log.csv", "gx,gy,gz,ax,ay,az", None)
    with pytest.warns(GuessWarning) as got:
        rec = imunoise.read(f, rate=100.0)
    text = " ".join(str(w.message) for w in got)
    assert "gyro unit not given, guessed deg/s" in text
    assert "accel unit not given, guessed g" in text
    _check_values(rec)


# Bad input: each refused with the place and the way out (the CLI runs the same cases).
BAD_TEXT = {
    "empty.csv": ("", ReadError, "empty file"),
    "header_only.csv": ("t,gx,gy\n", ReadError, "a header only, no samples"),
    "text_in_column.csv": (
        "t,gx\n0,1\n0.1,2\n0.2,oops\n",
        ReadError,
        r"line 4, column 'gx': 'oops' is not a number",
    ),
    "short_row.csv": ("t,gx,gy\n0,1,2\n0.1,2\n", ReadError, "line 3 has a different number"),
    "backwards.csv": (
        "t,gx\n0,1\n0.1,1\n0.2,1\n0.15,1\n0.3,1\n",
        TimestampError,
        r"timestamps go backwards at line 5 .*--fill drop",
    ),
    "no_rate.csv": ("gx\n1\n2\n3\n", ReadError, r"no timestamps and no rate .*--rate HZ"),
    "nan_stamp.csv": (
        "t,gx\n0,1\n0.1,1\nnan,1\n0.3,1\n",
        ReadError,
        r"timestamp at line 4 \(column 't'\) is nan",
    ),
    "stuck_clock.csv": ("t,gx\n5,1\n5,1\n5,1\n", ReadError, "timestamps never advance"),
}


@pytest.mark.parametrize("name", sorted(BAD_TEXT))
def test_bad_text_files_are_refused(tmp_path: Path, name: str) -> None:
    content, error, pattern = BAD_TEXT[name]
    f = tmp_path / name
    f.write_text(content)
    with pytest.raises(error, match=pattern):
        imunoise.read(f, gyro_units="rad/s")
    assert f.read_text() == content


def test_backwards_timestamps_dropped_on_request(tmp_path: Path) -> None:
    f = tmp_path / "b.csv"
    f.write_text(BAD_TEXT["backwards.csv"][0])
    rec = imunoise.read(f, gyro_units="rad/s", fill="drop")
    assert rec.time.tolist() == [0.0, 0.1, 0.2, 0.3]
    assert "steps back" in rec.timing.actions[0]
    assert "line 5" in rec.timing.actions[0]


def test_missing_file() -> None:
    with pytest.raises(ReadError, match=r"nothere\.csv: no such file"):
        imunoise.read("nothere.csv")


def test_quoted_header_and_fields(tmp_path: Path) -> None:
    f = tmp_path / "q.csv"
    f.write_text('"time","gyro_x [rad/s]"\n"0.00","0.5"\n"0.01","0.25"\n"0.02","1e-3"\n')
    rec = imunoise.read(f)
    assert rec["gx"].tolist() == [0.5, 0.25, 0.001]
    assert rec.rate == pytest.approx(100.0)


def test_a_large_log_equals_numpy_loadtxt_exactly(tmp_path: Path) -> None:
    # About 6 MB, so the core parser splits it into pieces parsed in parallel;
    # every digit printed with %.17g must come back bit for bit (strtod's rounding).
    rng = np.random.default_rng(3)
    n = 60_000
    data = np.column_stack([np.arange(n) / 100.0, rng.standard_normal((n, 3)) * 1e-3])
    f = tmp_path / "big.csv"
    with f.open("w") as out:
        out.write("t,gx,gy,gz\n")
        np.savetxt(out, data, delimiter=",", fmt="%.17g")
    rec = imunoise.read(f, gyro_units="rad/s")
    want = np.loadtxt(f, delimiter=",", skiprows=1)
    assert np.array_equal(rec.time, want[:, 0])
    assert np.array_equal(rec.values, want[:, 1:])
    assert rec.values.flags.f_contiguous
    assert not rec.values.flags.writeable


def test_an_error_deep_in_a_large_log_names_its_line(tmp_path: Path) -> None:
    f = tmp_path / "deep.csv"
    lines = ["t,gx"] + [f"{i / 100:.2f},{i % 7 * 0.1:.1f}" for i in range(300_000)]
    lines[250_001] = "2500.00,1.2.3"
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(ReadError, match=r"line 250002, column 'gx': '1\.2\.3' is not a number"):
        imunoise.read(f, gyro_units="rad/s")


def test_blank_lines_in_the_data_are_skipped(tmp_path: Path) -> None:
    f = tmp_path / "gaps.csv"
    f.write_text("t,gx\n0,1\n\n0.01,2\r\n   \n0.02,3\n")
    rec = imunoise.read(f, gyro_units="rad/s")
    assert rec["gx"].tolist() == [1.0, 2.0, 3.0]


@pytest.mark.parametrize("quoted", [False, True])
def test_blocks_join_to_the_whole_table(tmp_path: Path, quoted: bool) -> None:
    from imunoise.io.text import iter_columns, read_table

    f = _write(tmp_path / "log.csv", "t,gx,gy,gz,ax,ay,az", np.arange(N) / 200.0)
    if quoted:  # quoted data go through pyarrow's streaming reader
        f.write_text(f.read_text().replace("\n1", '\n"1"', 3))
    table = read_table(f)
    names, blocks = iter_columns(f, block=1000)
    parts = list(blocks)
    assert names == table.names
    if not quoted:
        assert len(parts) > 10
    joined = np.hstack(parts)
    for j, col in enumerate(table.arrays):
        assert np.array_equal(joined[j], np.asarray(col))


def test_a_block_error_names_the_file_line(tmp_path: Path) -> None:
    from imunoise.io.text import iter_columns

    f = tmp_path / "late.csv"
    lines = ["t,gx"] + [f"{i / 100:.2f},0.5" for i in range(2000)]
    lines[1500] = "14.99,zz"
    f.write_text("\n".join(lines) + "\n")
    _, blocks = iter_columns(f, block=512)
    with pytest.raises(ReadError, match=r"line 1501, column 'gx': 'zz' is not a number"):
        list(blocks)


def test_filtered_columns_beside_the_raw_ones_are_left_out(tmp_path: Path) -> None:
    # The layout `imunoise denoise` writes: each raw channel, then its filtered copies.
    f = tmp_path / "denoised.csv"
    f.write_text("t,gx,gx_kf,gx_pf\n0,1,2,3\n0.01,4,5,6\n0.02,7,8,9\n")
    rec = imunoise.read(f, gyro_units="rad/s")
    assert rec.names == ("gx",)
    assert rec["gx"].tolist() == [1.0, 4.0, 7.0]
    assert any("gx_kf, gx_pf" in n for n in rec.notes)
    picked = imunoise.read(f, gyro_units="rad/s", columns={"time": "t", "gx": "gx_pf"})
    assert picked["gx"].tolist() == [3.0, 6.0, 9.0]


def test_two_columns_read_as_one_channel_without_an_exact_name_are_refused(
    tmp_path: Path,
) -> None:
    f = tmp_path / "two_gyros.csv"
    f.write_text("t,gyro_x,omega_x\n0,1,2\n0.01,4,5\n0.02,7,8\n")
    with pytest.raises(InvalidParameterError, match=r"gx given to more than one column"):
        imunoise.read(f, gyro_units="rad/s")


def _stamped(path: Path, t: np.ndarray) -> Path:
    """A two-column log ``t,gx`` with the stamps ``t`` (s) printed to 9 digits."""
    np.savetxt(
        path,
        np.column_stack([t, np.zeros_like(t)]),
        delimiter=",",
        fmt="%.9g",
        header="t,gx",
        comments="",
    )
    return path


@pytest.mark.parametrize("jitter", [0.0, 2e-4])
def test_rate_from_stamps_is_that_of_the_median_step(tmp_path: Path, jitter: float) -> None:
    # Without jitter the extremes of the steps decide the rate (no median is
    # taken); with it they do not, and the median is. Either way the rate is
    # 1 / median step to 9 digits, the median taken here by numpy.
    k = np.arange(20_000)
    t = k / 100.0 + RNG.uniform(-jitter, jitter, k.size)
    rec = imunoise.read(_stamped(tmp_path / "log.csv", t), gyro_units="rad/s")
    dt = np.diff(rec.time)
    assert rec.rate == float(f"{1.0 / np.median(dt[dt > 0]):.9g}")
    assert rec.timing.rate_source == "timestamps"
    assert rec.timing.jitter == pytest.approx(np.std(dt), rel=1e-9, abs=1e-15)
    assert rec.timing.max_jitter == pytest.approx(np.max(np.abs(dt - 1 / rec.rate)), rel=1e-12)
    # Each case takes its own path: the extremes agree on the rate only without jitter.
    assert (f"{1 / dt.min():.9g}" == f"{1 / dt.max():.9g}") is (jitter == 0.0)


def test_a_rate_given_far_from_the_stamps_is_warned_with_theirs(tmp_path: Path) -> None:
    f = _stamped(tmp_path / "log.csv", np.arange(1000) / 100.0)
    with pytest.warns(UserWarning, match=r"50 Hz, is not that of the timestamps \(100 Hz"):
        rec = imunoise.read(f, gyro_units="rad/s", rate=50.0)
    assert rec.rate == 50.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert imunoise.read(f, gyro_units="rad/s", rate=101.0).rate == 101.0  # within 5 %


def test_the_table_is_allocated_without_huge_pages_and_the_advice_restored(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # numpy's huge-page advice is off while the parser's table is
    # allocated, and back to what it was after, also when parsing fails.
    import importlib

    text = importlib.import_module("imunoise.io.text")
    toggle = text._madvise_toggle()
    # Every numpy the project takes (>= 1.26) has the switch.
    assert toggle is not None
    seen = []
    real = text._core.parse_text

    def spy(*args: object, **kwargs: object) -> object:
        seen.append(toggle(False))  # noqa: FBT003 (numpy's positional flag)
        return real(*args, **kwargs)

    monkeypatch.setattr(text._core, "parse_text", spy)
    good = tmp_path / "log.csv"
    good.write_text("t,v\n" + "".join(f"{i / 100},{i}\n" for i in range(300)))
    bad = tmp_path / "bad.csv"
    bad.write_text("t,v\n0,1\n0.01,x,3\n")
    before = toggle(True)  # noqa: FBT003
    try:
        for state in (True, False):
            toggle(state)
            assert imunoise.read(good).values.shape == (300, 1)
            with pytest.raises(imunoise.InputError, match="line 3"):
                imunoise.read(bad)
            assert toggle(state) is state  # restored
    finally:
        toggle(before)
    assert seen == [False, False, False, False]
