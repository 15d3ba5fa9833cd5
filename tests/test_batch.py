"""imunoise batch: many logs on a real Dask cluster, a fleet summary, resuming, failures.

One local cluster of two worker *processes* serves the whole module (started
once, about 5 s here): processes, not threads, because a worker must be able
to die (``os._exit``) without taking pytest with it, and because that is
what ``imunoise batch`` runs by default. The batch goes through the command
line with ``--scheduler`` set to that cluster's address: the path a user's
cluster takes; the fixture itself is :func:`imunoise.batch.connect`'s local
cluster, the default path.

The fleet: 24 simulated 3-axis gyro logs, each 300 s at 50 Hz, all named
``imu.csv`` in their own unit folder (so their result folders must not
collide), with known angle random walk N_i = 0.20 + 0.05 i deg/sqrt(h), and
a 25th whose line 5001 is damaged.
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from imunoise.batch import analyze_task, connect, expand, log_folder, run_batch
from imunoise.cli import main
from imunoise.errors import InputError
from imunoise.file_analysis import AnalyzeOptions

UNITS = 24
TRUTH = {f"sn{i:02d}": 0.20 + 0.05 * i for i in range(UNITS)}  # N, deg/sqrt(h)
BAD = "sn24"


def _simulate(path: Path, arw: float, seed: int) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    argv = ["simulate", str(path), "--sensor", "gyro", "--duration", "300", "--rate", "50"]
    assert main([*argv, "--arw", str(arw), "--seed", str(seed)]) == 0


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("fleet")
    for i, (sn, arw) in enumerate(TRUTH.items()):
        _simulate(root / sn / "imu.csv", arw, seed=100 + i)
    _simulate(root / BAD / "imu.csv", 0.5, seed=99)
    lines = (root / BAD / "imu.csv").read_text().splitlines()
    lines[5000] = "100.0,0.0001,zz!,"  # line 5001 of the file
    (root / BAD / "imu.csv").write_text("\n".join(lines) + "\n")
    return root


@pytest.fixture(scope="module")
def cluster() -> Any:
    # retries=1: a task whose worker dies twice is reported (see test_worker_death).
    with connect(workers=2, retries=1) as client:
        yield client


@pytest.fixture(scope="module")
def first_run(fleet: Path, cluster: Any, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("out")
    status = _batch(fleet, out, cluster)
    assert status == 1  # one log failed
    return out


def _batch(fleet: Path, out: Path, cluster: Any, *extra: str) -> int:
    address = cluster.scheduler.address
    return main(["batch", str(fleet / "*" / "imu.csv"), "--out", str(out), "--scheduler", address,
                 "--retries", "1", *extra])  # fmt: skip


def _summary(out: Path) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads((out / "summary.json").read_text())
    return doc


def test_summary_rows_and_the_recovered_white_noise(first_run: Path) -> None:
    doc = _summary(first_run)
    rows = doc["logs"]
    assert [Path(r["file"]).parent.name for r in rows] == [*TRUTH, BAD]
    assert doc["counts"] == {"logs": UNITS + 1, "ok": UNITS, "failed": 1, "reused": 0}
    bad = rows[-1]
    assert bad["status"] == "failed"
    assert "line 5001" in bad["error"]
    assert "'zz!' is not a number" in bad["error"]
    assert bad["channels"] == {}
    # Same basename, different folders: 25 distinct result folders.
    assert len({r["folder"] for r in rows}) == UNITS + 1
    ratios = []
    inside = 0
    for r in rows[:-1]:
        assert r["status"] == "ok", r["error"]
        assert r["error"] is None
        assert r["samples"] == 15000
        assert r["rate_hz"] == 50.0
        truth = TRUTH[Path(r["file"]).parent.name]
        assert set(r["channels"]) == {"gx", "gy", "gz"}
        for c in r["channels"].values():
            n = c["terms"]["N"]
            assert n["unit"] == "deg/sqrt(h)"
            assert set(c["terms"]) == {"N", "B", "K"}
            lo, hi = n["ci"]
            assert lo <= n["value"] <= hi
            inside += lo <= truth <= hi
            ratios.append(n["value"] / truth)
        folder = first_run / r["folder"]
        analysis = json.loads((folder / "analysis.json").read_text())
        assert (
            analysis["channels"]["gx"]["terms"]["N"]["value"]
            == r["channels"]["gx"]["terms"]["N"]["value"]
        )
        assert (folder / "report" / "report.html").is_file()
        assert (folder / "report" / "allan_gyro.png").is_file()
    ratios_a = np.array(ratios)
    # 72 estimates of N, each from 15000 samples; measured here: the ratio to
    # the truth has mean 0.995 and sd 0.021 (the intervals' half-width is
    # 1.9 %). Bounds: every ratio within 0.10 of 1 (4.5 sd), the mean within
    # 0.015 (6 sd of a mean of 72).
    assert np.all(np.abs(ratios_a - 1) < 0.10), ratios_a
    assert abs(ratios_a.mean() - 1) < 0.015, ratios_a.mean()
    # The 68.3 % intervals hold the truth in 41 of the 72 here (57 %: where
    # the fit keeps a spurious B or K term, N comes out low). Fewer than 30
    # (42 %, 2.7 binomial sd under 41) would be a broken interval.
    assert inside >= 30, inside
    assert (first_run / "spread_gyro_N.png").stat().st_size > 10_000


def test_summary_csv_matches_the_json(first_run: Path) -> None:
    with (first_run / "summary.csv").open(newline="") as f:
        table = list(csv.DictReader(f))
    rows = _summary(first_run)["logs"]
    assert len(table) == len(rows) == UNITS + 1
    for line, r in zip(table, rows, strict=True):
        assert line["status"] == r["status"]
        assert line["file"] == r["file"]
        if r["status"] == "ok":
            n = r["channels"]["gz"]["terms"]["N"]
            assert float(line["gz N [deg/sqrt(h)]"]) == n["value"]  # repr round-trips
            assert float(line["gz N low [deg/sqrt(h)]"]) == n["ci"][0]
            assert float(line["gz N high [deg/sqrt(h)]"]) == n["ci"][1]
            assert line["error"] == ""
        else:
            assert line["gz N [deg/sqrt(h)]"] == ""
            assert "line 5001" in line["error"]


def test_a_rerun_skips_current_logs_and_redoes_changed_ones(
    fleet: Path, first_run: Path, cluster: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    out = first_run
    mtimes = {r["folder"]: (out / r["folder"] / "analysis.json").stat().st_mtime_ns
              for r in _summary(out)["logs"] if r["status"] == "ok"}  # fmt: skip
    assert _batch(fleet, out, cluster) == 1
    doc = _summary(out)
    assert doc["counts"] == {"logs": UNITS + 1, "ok": UNITS, "failed": 1, "reused": UNITS}
    for folder, t in mtimes.items():
        assert (out / folder / "analysis.json").stat().st_mtime_ns == t
    assert "ok (current, skipped)" in capsys.readouterr().err

    # Change one log's content (new noise, N = 2 deg/sqrt(h)) and mend the bad one.
    _simulate(fleet / "sn03" / "imu.csv", 2.0, seed=7)
    _simulate(fleet / BAD / "imu.csv", 0.5, seed=99)
    assert _batch(fleet, out, cluster) == 0
    rows = {Path(r["file"]).parent.name: r for r in _summary(out)["logs"]}
    redone = {sn for sn, r in rows.items() if not r["reused"]}
    assert redone == {"sn03", BAD}
    assert all(r["status"] == "ok" for r in rows.values())
    n = rows["sn03"]["channels"]["gx"]["terms"]["N"]["value"]
    assert n == pytest.approx(2.0, rel=0.05)
    assert (
        json.loads((out / rows["sn03"]["folder"] / "analysis.json").read_text())["channels"]["gx"][
            "terms"
        ]["N"]["value"]
        == n
    )

    # Other options: the logs are redone (two of them, for time).
    two = [str(fleet / sn / "imu.csv") for sn in ("sn00", "sn01")]
    argv = ["batch", *two, "--out", str(out), "--scheduler", cluster.scheduler.address]
    assert main([*argv, "--ci", "0.9"]) == 0
    doc = _summary(out)
    assert doc["counts"]["reused"] == 0
    assert doc["options"]["ci"] == 0.9
    assert [r["status"] for r in doc["logs"]] == ["ok", "ok"]


def _attempt(tally: Path, path: str) -> int:
    """Record one attempt at ``path``; how many there were."""
    tally.mkdir(exist_ok=True)
    with (tally / Path(path).parent.name).open("a") as f:
        f.write("x")
    return (tally / Path(path).parent.name).stat().st_size


def flaky_task(path: str, out: str, options: AnalyzeOptions) -> dict[str, Any]:
    """Runs on a worker: dies or raises as the log's folder name says, else analyses."""
    name = Path(path).parent.name
    n = _attempt(Path(out) / "tally", path)
    if name == "dies" or (name == "dies_once" and n == 1):
        os._exit(1)  # the worker process dies mid-task
    if name == "raises":
        raise RuntimeError(f"attempt {n} went wrong")
    return analyze_task(path, out, options)


def test_worker_death_is_retried_or_reported(fleet: Path, cluster: Any, tmp_path: Path) -> None:
    logs = []
    for name in ("dies", "dies_once", "raises"):
        logs.append(tmp_path / name / "imu.csv")
        logs[-1].parent.mkdir()
        logs[-1].write_bytes((fleet / "sn00" / "imu.csv").read_bytes())
    out = tmp_path / "out"
    result = run_batch(cluster, logs, out, AnalyzeOptions(), retries=1, task=flaky_task)
    rows = {Path(r["file"]).parent.name: r for r in result.rows}
    assert len(result.rows) == 3
    assert result.failed == 2
    # Its worker died twice (retries=1): reported, with the reason.
    assert rows["dies"]["status"] == "failed"
    assert "worker analysing it died each time it was tried (2 times)" in rows["dies"]["error"]
    # Died once, then ran on another worker.
    assert rows["dies_once"]["status"] == "ok"
    assert rows["dies_once"]["channels"]["gx"]["terms"]["N"]["value"] == pytest.approx(
        TRUTH["sn00"], rel=0.05
    )
    # An unexpected exception is retried once by Dask, then reported.
    assert rows["raises"]["status"] == "failed"
    assert rows["raises"]["error"] == "RuntimeError: attempt 2 went wrong (tried 2 times)"
    tally = {p.name: p.stat().st_size for p in (out / "tally").iterdir()}
    assert tally == {"dies": 2, "dies_once": 2, "raises": 2}


def test_an_unreachable_scheduler_is_said_at_once(
    fleet: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = str(fleet / "sn00" / "imu.csv")
    argv = ["batch", log, "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9"]
    assert main([*argv, "--connect-timeout", "1"]) == 2
    err = capsys.readouterr().err
    assert "error: cannot reach the Dask scheduler at tcp://127.0.0.1:9" in err
    assert "after 1 s" in err  # distributed's own words: the timeout was applied
    assert "Traceback" not in err
    assert not (tmp_path / "o" / "summary.csv").exists()
    assert main(["batch", log, "--out", str(tmp_path / "o"), "--scheduler", "nohost"]) == 2
    assert "missing port number" in capsys.readouterr().err


def test_usage_errors(fleet: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = ["--out", str(tmp_path / "o")]
    pattern = str(fleet / "*" / "imu.bag")
    assert main(["batch", pattern, *out]) == 2
    assert f"error: {pattern}: the pattern matches no file" in capsys.readouterr().err
    assert main(["batch", str(fleet / "nope.csv"), *out]) == 2
    assert "nope.csv: no such file" in capsys.readouterr().err
    assert main(["batch", str(fleet), *out]) == 2
    assert "is a folder" in capsys.readouterr().err
    log = str(fleet / "sn00" / "imu.csv")
    assert main(["batch", log, *out, "--scheduler", "tcp://h:1", "--workers", "2"]) == 2
    assert "--workers sets the size of the local cluster" in capsys.readouterr().err
    assert main(["batch", log, *out, "--ci", "1.5"]) == 2
    assert "--ci 1.5" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_expand_sorts_and_deduplicates(fleet: Path) -> None:
    a = str(fleet / "sn0*" / "imu.csv")
    got = expand([a, str(fleet / "sn01" / "imu.csv"), str(fleet / "**" / "imu.csv")])
    assert got == sorted((fleet / sn / "imu.csv").resolve() for sn in [*TRUTH, BAD])
    with pytest.raises(InputError, match="matches no file"):
        expand([str(fleet / "x*")])
    # The output folder's own files are not logs.
    assert expand([str(fleet / "**" / "imu.csv")], exclude=fleet / "sn0") == got
    assert len(expand([str(fleet / "**" / "imu.csv")], exclude=fleet / "sn00")) == UNITS
    assert log_folder(fleet / "sn00" / "imu.csv") != log_folder(fleet / "sn01" / "imu.csv")
    assert log_folder(fleet / "sn00" / "imu.csv").startswith("imu-")
