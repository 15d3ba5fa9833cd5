"""``imunoise info`` and the shared reader options; bad logs through every command."""

from __future__ import annotations

import json
import subprocess
import sys
from typing import TYPE_CHECKING

import numpy as np
import pytest

from bags import write_ros1
from conftest import SHARED, need
from imunoise.cli import main

if TYPE_CHECKING:
    from pathlib import Path


def _csv(path: Path, n: int = 2000, rate: float = 100.0, drop: tuple[int, ...] = ()) -> Path:
    rng = np.random.default_rng(3)
    t = np.delete(np.arange(n) / rate, list(drop))
    g = rng.normal(0, 0.2, (t.size, 3))
    with path.open("w") as f:
        f.write("time,gx,gy,gz\n")
        np.savetxt(f, np.column_stack([t, g]), delimiter=",", fmt="%.9g")
    return path


def test_info_prints_channels_rate_and_timing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = _csv(tmp_path / "log.csv", drop=(500, 501))
    out = tmp_path / "info.json"
    assert main(["info", str(f), "--gyro-units", "deg/s", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "samples:   1998" in text
    assert "rate:      100 Hz nominal (from timestamps)" in text
    assert "gx     gyro   rad/s   deg/s" in text
    assert "gaps:      1 (0.02 s missing" in text
    assert "uniform:   no" in text
    doc = json.loads(out.read_text())
    assert doc["samples"] == 1998
    assert doc["timing"]["gaps"]["count"] == 1
    assert doc["timing"]["gaps"]["first_after_sample"] == 499
    assert doc["channels"][0]["unit"] == "rad/s"
    assert doc["channels"][0]["std"] == pytest.approx(0.2 * np.pi / 180, rel=0.05)


def test_info_lists_bag_topics(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_ros1(tmp_path / "b.bag", {"/imu": (50, 50.0)})
    assert main(["info", str(bag)]) == 0
    text = capsys.readouterr().out
    assert "topic:     /imu" in text
    assert "/chatter" in text
    assert "std_msgs/msg/String" in text


def test_info_on_a_real_bag(capsys: pytest.CaptureFixture[str]) -> None:
    bag = need(SHARED / "real" / "rosbag1_boat_static" / "imu_static_1.bag")
    assert main(["info", str(bag)]) == 0
    text = capsys.readouterr().out
    assert "samples:   1071" in text
    assert "/mag1" in text


def test_allan_refuses_gaps_and_points_to_fill(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = _csv(tmp_path / "gappy.csv", drop=(700,))
    assert main(["allan", str(f), "--gyro-units", "rad/s", "--taus", "octave"]) == 2
    err = capsys.readouterr().err
    assert "error: " in err
    assert "1 gap(s) in the timestamps" in err
    assert "after sample 699" in err
    assert "--fill interpolate" in err
    assert "Traceback" not in err
    args = ["allan", str(f), "--gyro-units", "rad/s", "--taus", "octave", "--fill", "interpolate"]
    assert main(args) == 0
    assert f"{f} gx" in capsys.readouterr().out


def test_allan_reads_a_real_log_through_the_reader(capsys: pytest.CaptureFixture[str]) -> None:
    f = need(SHARED / "real" / "rosbag2_jackal_imu" / "jackal_imu_ros2_mcap")
    assert main(["allan", str(f), "--columns", "gz", "--taus", "octave"]) == 0
    out = capsys.readouterr().out
    assert "OADEV [rad/s]" in out
    assert "at 50 Hz" in out


def _bad_inputs(tmp: Path) -> dict[str, tuple[list[str], str]]:
    """name -> (arguments after the command, text the error must hold)."""
    (tmp / "empty.csv").write_text("")
    (tmp / "header.csv").write_text("time,gx\n")
    (tmp / "text.csv").write_text("time,gx\n0,1\n0.01,x1\n")
    (tmp / "back.csv").write_text("time,gx\n0,1\n0.01,1\n0.005,1\n0.02,1\n")
    good = write_ros1(tmp / "good.bag", {"/imu": (100, 100.0)}).read_bytes()
    (tmp / "cut.bag").write_bytes(good[: len(good) // 2])
    ulg = SHARED / "real" / "px4_ulog" / "sample_appended_multiple.ulg"
    if ulg.exists():
        (tmp / "cut.ulg").write_bytes(ulg.read_bytes()[:100_001])
    (tmp / "x.mf4").write_bytes(b"MDF     4.10    " + bytes(64))
    cases = {
        "empty": (["empty.csv"], "empty file"),
        "header only": (["header.csv"], "a header only, no samples"),
        "text in a number column": (["text.csv"], "line 3, column 'gx': 'x1' is not a number"),
        "backwards": (["back.csv"], "timestamps go backwards at line 4"),
        "truncated bag": (["cut.bag"], "not a readable ROS bag"),
        "missing topic": (["good.bag", "--topic", "/gyro"], "no topic '/gyro'; the bag holds"),
        "MDF": (["x.mf4"], "not a readable MDF file"),
        "no file": (["nothere.csv"], "nothere.csv: no such file"),
        "bad unit": (["back.csv", "--gyro-units", "furlong"], "unknown unit 'furlong'"),
    }
    if ulg.exists():
        cases["truncated ULog"] = (["cut.ulg"], "truncated: message")
    return cases


CASE_NAMES = [
    "empty",
    "header only",
    "text in a number column",
    "backwards",
    "truncated bag",
    "missing topic",
    "MDF",
    "no file",
    "bad unit",
    "truncated ULog",
]


@pytest.mark.parametrize("command", ["info", "allan"])
@pytest.mark.parametrize("case", CASE_NAMES)
def test_bad_logs_through_the_cli(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    command: str,
    case: str,
) -> None:
    cases = _bad_inputs(tmp_path)
    if case not in cases:
        pytest.skip(f"reference data absent for {case}: {SHARED}")
    args, message = cases[case]
    monkeypatch.chdir(tmp_path)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    out = tmp_path / "out.json"
    status = main([command, *args, "--json", str(out)])
    err = capsys.readouterr().err
    assert status == 2
    errors = [ln for ln in err.splitlines() if not ln.startswith("warning: ")]
    assert len(errors) == 1, err
    assert errors[0].startswith("error: ")
    assert message in errors[0]
    assert "Traceback" not in err
    assert not out.exists()
    assert not list(tmp_path.glob(".out.json.*"))
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before


def test_bad_log_through_the_console(tmp_path: Path) -> None:
    (tmp_path / "h.csv").write_text("t,gx\n")
    p = subprocess.run(
        [sys.executable, "-m", "imunoise", "info", str(tmp_path / "h.csv")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert p.returncode == 2
    assert p.stderr.startswith("error: ")
    assert "a header only" in p.stderr
    assert "Traceback" not in p.stderr
