"""``imunoise analyze --stream``: the log read in chunks gives the in-memory path's output.

A simulated 6-axis IMU log (known terms) is analysed with ``--stream
always`` and ``--stream never``; the JSON documents must agree: equal in
every string, count and flag, and in every number to 1e-9 relative (the
streamed mean is a sum of chunk sums, numpy's a pairwise sum; the Allan
deviations themselves agree to 1e-12). Kalibr files likewise; bad logs give
the same one-line errors.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import imunoise
from bags import write_ros1
from imunoise.cli import main
from imunoise.cli.analyze_cmd import _stream_progress
from imunoise.file_analysis import AnalyzeOptions, analyze_file
from imunoise.io import chunks
from imunoise.stream_analysis import analyze_streamed, use_streaming

RATE = 50.0
N = 90_000  # 30 min
GYRO = imunoise.simulate(N / RATE, RATE, arw=5e-4, bias_instability=2e-5, channels=3, seed=4)
ACC = imunoise.simulate(N / RATE, RATE, arw=2e-3, channels=3, seed=5) + np.array([0, 0, 9.81])
DEG = math.pi / 180


def _close(got: Any, want: Any, where: str = "") -> None:
    """Equal structure, strings and ints; floats to 1e-9 relative."""
    if isinstance(want, dict):
        assert set(got) == set(want), where
        for k in want:
            _close(got[k], want[k], f"{where}.{k}")
    elif isinstance(want, list):
        assert len(got) == len(want), where
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            _close(g, w, f"{where}[{i}]")
    elif isinstance(want, float) and not isinstance(want, bool):
        assert got == pytest.approx(want, rel=1e-9, abs=1e-300), where
    else:
        assert got == want, where


@pytest.fixture(scope="module")
def imu_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    f = tmp_path_factory.mktemp("stream") / "imu.csv"
    with f.open("w") as fh:
        fh.write("time,gx [deg/s],gy [deg/s],gz [deg/s],ax [g],ay [g],az [g]\n")
        rows = np.column_stack([np.arange(N) / RATE, GYRO / DEG, ACC / 9.80665])
        np.savetxt(fh, rows, delimiter=",", fmt="%.17g")
    return f


def _run(f: Path, out: Path, *extra: str) -> tuple[dict[str, Any], dict[str, Any]]:
    js, ky = out / "a.json", out / "imu.yaml"
    out.mkdir()
    assert main(["analyze", str(f), "--json", str(js), "--kalibr", str(ky), *extra]) == 0
    return json.loads(js.read_text()), _fields(ky.read_text())


def _fields(text: str) -> dict[str, Any]:
    """The ``key: value`` lines of a Kalibr imu.yaml, numbers as floats."""
    out: dict[str, Any] = {}
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if sep and not line.lstrip().startswith("#"):
            try:
                out[key.strip()] = float(value)
            except ValueError:
                out[key.strip()] = value.strip()
    return out


def test_stream_always_and_never_write_the_same(
    imu_csv: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mem_json, mem_kalibr = _run(imu_csv, tmp_path / "never", "--stream", "never")
    mem_out = capsys.readouterr()
    got_json, got_kalibr = _run(imu_csv, tmp_path / "always", "--stream", "always")
    got_out = capsys.readouterr()
    assert "read in chunks" in got_out.err
    assert "read in chunks" not in mem_out.err
    _close(got_json, mem_json)
    _close(got_kalibr, mem_kalibr)
    assert got_out.out.count("\n") == mem_out.out.count("\n")  # the same tables
    assert got_json["channels"]["gx"]["terms"]["N"]["value"] == pytest.approx(
        math.degrees(5e-4) * 60, rel=0.03
    )  # and right: the simulated ARW, deg/sqrt(h)


def test_auto_streams_past_the_threshold(
    imu_csv: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    opts = AnalyzeOptions()
    assert not use_streaming(imu_csv, opts, "auto", 1e9)
    assert use_streaming(imu_csv, opts, "auto", 1e6)
    assert not use_streaming(imu_csv, AnalyzeOptions(fill="drop"), "auto", 1e6)
    assert use_streaming(imu_csv, opts, "always", 1e12)
    assert not use_streaming(imu_csv, opts, "never", 0)
    _run(imu_csv, tmp_path / "a", "--stream-threshold", "1e6")
    assert "read in chunks" in capsys.readouterr().err
    assert main(["analyze", str(imu_csv), "--stream-threshold", "-1"]) == 2
    assert "--stream-threshold -1: give a number of bytes >= 0" in capsys.readouterr().err


@pytest.mark.parametrize("fmt", ["parquet", "rosbag1"])
def test_other_formats_analyse_the_same_streamed(
    tmp_path: Path, fmt: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(chunks, "HEAD", 3000)
    n = 20_000 if fmt == "rosbag1" else N
    if fmt == "parquet":
        f = tmp_path / "imu.parquet"
        t = pa.array(np.arange(n) * 20_000_000, pa.timestamp("ns"))
        cols = {"t": t} | {f"gyro_{a}": GYRO[:n, j] for j, a in enumerate("xyz")}
        pq.write_table(pa.table(cols), f, row_group_size=7000)
        opts = AnalyzeOptions(gyro_units="rad/s")
    else:
        f = write_ros1(tmp_path / "imu.bag", {"/imu": (n, RATE)}, extra=False, gyro=GYRO[:n])
        opts = AnalyzeOptions(columns="gx,gy,gz")
    want = analyze_file(f, opts).to_dict()
    got, topic = analyze_streamed(f, opts, rows=4096)
    _close(got.to_dict(), want)
    assert topic == ("/imu" if fmt == "rosbag1" else None)


def _csv(tmp_path: Path, gyro: np.ndarray) -> Path:
    f = tmp_path / "bad.csv"
    with f.open("w") as fh:
        fh.write("t,gx,gy,gz\n")
        np.savetxt(fh, np.column_stack([np.arange(gyro.shape[0]) / RATE, gyro]), delimiter=",")
    return f


@pytest.mark.parametrize("bad", ["moving", "constant", "gap"])
def test_bad_logs_same_error_both_ways(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], bad: str
) -> None:
    g = GYRO[:20_000].copy()
    if bad == "moving":
        g[5000:9000, 1] += 0.5  # rad/s, for 80 s
    elif bad == "constant":
        g[:, 2] = 0.25
    f = _csv(tmp_path, g)
    if bad == "gap":
        lines = f.read_text().splitlines()
        f.write_text("\n".join(lines[:12_000] + lines[12_100:]) + "\n")
    errs = []
    for mode in ("never", "always"):
        js = tmp_path / f"{mode}.json"
        code = main(
            ["analyze", str(f), "--gyro-units", "rad/s", "--stream", mode, "--json", str(js)]
        )
        assert code == 2
        assert not js.exists()
        errs.append(capsys.readouterr().err.strip().splitlines()[-1])
    assert errs[0].startswith("error: ")
    assert errs[1] == errs[0]
    assert {"moving": "does not look static", "constant": "is constant", "gap": "gap"}[bad] in errs[
        0
    ]


def test_what_does_not_stream_says_so(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "g.npz"
    np.savez(f, gyro=GYRO[:5000], fs=RATE)
    assert main(["analyze", str(f), "--gyro-units", "rad/s", "--stream", "always"]) == 2
    assert "npz logs are not streamed" in capsys.readouterr().err
    assert main(["analyze", str(f), "--gyro-units", "rad/s"]) == 0  # auto: in memory


def test_progress_bar_counts_both_passes(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    seen: list[tuple[float, int]] = []
    import rich.progress

    real = rich.progress.Progress.update

    def spy(self: Any, task: Any, **kw: Any) -> None:
        real(self, task, **kw)
        t = self.tasks[0]
        seen.append((t.completed, t.fields["samples"]))

    monkeypatch.setattr(rich.progress.Progress, "update", spy)
    with _stream_progress(1000, None) as step:
        assert step is not None
        for p in (1, 2):
            for _ in range(4):
                step(p, 25)
    assert seen[3] == (0.0, 100)  # pass 1 of a text log: rows unknown, samples counted
    assert seen[-1] == (2000.0, 200)  # both passes: 2 x the bytes, every sample twice
