"""imunoise analyze: the main job, through the API and the command line."""

from __future__ import annotations

import csv
import io
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import imunoise
from conftest import SHARED, need
from imunoise.analysis import MotionError, analyze
from imunoise.cli import main
from imunoise.errors import InputError
from imunoise.report.analysis_report import print_tables
from imunoise.report.kalibr import kalibr_yaml

DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def imu_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "imu.csv"
    assert (
        main(
            [
                "simulate",
                str(out),
                "--sensor",
                "imu",
                "--duration",
                "3600",
                "--arw",
                "0.3",
                "--bias-instability",
                "5",
                "--vrw",
                "0.05",
                "--accel-bias-instability",
                "0.05",
                "--seed",
                "3",
            ]
        )
        == 0
    )
    return out


def test_analyze_recovers_the_simulated_terms(
    imu_csv: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    js, ky, rep = tmp_path / "a.json", tmp_path / "imu.yaml", tmp_path / "report"
    assert (
        main(["analyze", str(imu_csv), "--json", str(js), "--kalibr", str(ky), "--out", str(rep)])
        == 0
    )
    text = capsys.readouterr().out
    assert "deg/sqrt(h)" in text
    assert "rad/s/sqrt(Hz)" in text
    assert "discrete, per sample at 100 Hz" in text
    doc = json.loads(js.read_text())
    assert doc["imunoise_version"] == imunoise.__version__
    assert set(doc["channels"]) == {"gx", "gy", "gz", "ax", "ay", "az"}
    gx = doc["channels"]["gx"]
    assert gx["sensor"] == "gyro"
    assert gx["terms"]["N"]["unit"] == "deg/sqrt(h)"
    assert gx["terms"]["N"]["value"] == pytest.approx(0.3, rel=0.02)
    lo, hi = gx["terms"]["N"]["ci"]
    assert lo <= gx["terms"]["N"]["value"] <= hi
    assert gx["terms"]["B"]["value"] == pytest.approx(5.0, rel=0.35)
    ax = doc["channels"]["ax"]
    assert ax["terms"]["N"]["value"] == pytest.approx(0.05, rel=0.02)  # m/s/sqrt(h)
    assert ax["terms"]["B"]["unit"] == "mg"
    assert set(gx["allan"]) == {"tau_s", "adev", "ci_low", "ci_high", "n"}
    # Kalibr: continuous densities, the worst axis.
    y = ky.read_text()
    nd = float(y.split("gyroscope_noise_density:")[1].split()[0])
    assert nd == pytest.approx(0.3 / 60 * DEG, rel=0.03)
    assert "update_rate: 100" in y
    assert (rep / "report.html").exists()
    assert (rep / "allan_gyro.png").stat().st_size > 10_000


def test_kalibr_axis_and_inflation() -> None:
    g = imunoise.simulate(3600.0, 100.0, arw=1e-4, seed=1, channels=3) * [1.0, 2.0, 1.0]
    a = analyze(g, 100.0, names=["gx", "gy", "gz"], sensors=["gyro"] * 3)
    worst = kalibr_yaml(a)
    assert "from gy" in worst
    mean = kalibr_yaml(a, axis="mean", inflate=2.0)
    nd = float(mean.split("gyroscope_noise_density:")[1].split()[0])
    assert nd == pytest.approx(2.0 * 1e-4 * 4.0 / 3.0, rel=0.03)
    assert "x2 (asked for)" in mean
    assert "upper bound" in worst  # K not resolved on a 1 h white-noise log


def test_moving_log_is_refused_unless_asked() -> None:
    g = imunoise.simulate(600.0, 100.0, arw=1e-4, seed=2, channels=3)
    g[:, 2] += 0.5 * np.sin(np.arange(g.shape[0]) / 300.0)  # rad/s: rotating
    with pytest.raises(MotionError, match="channel gz moves"):
        analyze(g, 100.0, names=["gx", "gy", "gz"], sensors=["gyro"] * 3)
    a = analyze(g, 100.0, names=["gx", "gy", "gz"], sensors=["gyro"] * 3, allow_motion=True)
    assert any("gz moves" in n for n in a.notes)


@pytest.mark.parametrize("layout", ["C", "F", "strided"])
def test_column_summary_matches_numpy(layout: str) -> None:
    # The core's one pass: means, extremes, first non-finite, 1 s averages.
    rng = np.random.default_rng(4)
    base = 1e3 + rng.standard_normal((12_345, 8))
    v = {"C": base, "F": np.asfortranarray(base), "strided": base[:, ::2]}[layout]
    means, low, high, bad, windows = imunoise._core.column_summary(v, 100)
    # Compensated: as good as the exactly rounded sum (numpy's along axis 0
    # of a C array is a plain running sum, a few ulp off).
    exact = [math.fsum(v[:, j]) / v.shape[0] for j in range(v.shape[1])]
    np.testing.assert_allclose(means, exact, rtol=2e-16)
    np.testing.assert_array_equal(low, v.min(axis=0))
    np.testing.assert_array_equal(high, v.max(axis=0))
    assert (bad == -1).all()
    want = v[:12_300].reshape(123, 100, -1).mean(axis=1)
    np.testing.assert_allclose(windows, want, rtol=1e-14)
    v = v.copy()
    v[7000, 1], v[9000, 1], v[50, 2] = np.nan, np.inf, -np.inf
    bad = imunoise._core.column_summary(v, 100)[3]
    assert bad.tolist() == [-1, 7000, 50] + [-1] * (v.shape[1] - 3)


def test_first_bad_sample_is_named() -> None:
    g = imunoise.simulate(600.0, 100.0, arw=1e-4, seed=2, channels=3)
    g[900, 2], g[400, 1] = np.inf, np.nan
    with pytest.raises(InputError, match=r"channel gy: sample 400 is nan"):
        analyze(g, 100.0, names=["gx", "gy", "gz"], sensors=["gyro"] * 3)


def test_offset_is_removed_in_the_core() -> None:
    # analyze() hands the samples in uncentred; the core's phase removes the
    # mean, so a 10 deg/s offset changes neither the deviation nor the terms.
    g = imunoise.simulate(1800.0, 100.0, arw=1e-4, bias_instability=1e-5, seed=5, channels=2)
    names, kinds = ["gx", "gy"], ["gyro"] * 2
    a = analyze(g, 100.0, names=names, sensors=kinds)
    b = analyze(g + 10 * DEG, 100.0, names=names, sensors=kinds)
    for k in names:
        np.testing.assert_allclose(b.channels[k].allan.adev, a.channels[k].allan.adev, rtol=1e-9)
        assert b.channels[k].mean == pytest.approx(a.channels[k].mean + 10 * DEG, rel=1e-12)
        na, nb = a.channels[k].model.terms["N"].value, b.channels[k].model.terms["N"].value
        assert nb == pytest.approx(na, rel=1e-9)


def test_constant_channel_is_refused() -> None:
    g = imunoise.simulate(600.0, 100.0, arw=1e-4, seed=2, channels=2)
    g[:, 1] = 0.05
    with pytest.raises(InputError, match="channel gy is constant"):
        analyze(g, 100.0, names=["gx", "gy"], sensors=["gyro"] * 2)


@pytest.mark.parametrize(
    ("content", "extra", "message"),
    [
        ("t,gx\ns,rad/s\n0,0.1\n0.01,0.2\n", [], "too few"),
        (
            "t,gx\ns,rad/s\n" + "".join(f"{k / 100},{0.5 * np.sin(k / 50)}\n" for k in range(6000)),
            [],
            "does not look static",
        ),
        ("t,gx\ns,rad/s\n" + "".join(f"{k / 100},0.25\n" for k in range(3000)), [], "is constant"),
    ],
)
def test_cli_bad_logs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, extra: list[str], message: str
) -> None:
    f = tmp_path / "log.csv"
    f.write_text(content)
    js = tmp_path / "out.json"
    assert main(["analyze", str(f), "--json", str(js), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
    assert not js.exists()


def test_analyze_without_a_file_is_the_study_gyro(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analyze"]) == 0
    out = capsys.readouterr().out
    found = re.search(r"angle random walk\W+([0-9.]+)", out)
    assert found, out
    assert float(found.group(1)) == pytest.approx(1.426, rel=0.03)


ADIS = SHARED / "real" / "adis16405_calgary"


def test_adis16405_against_its_datasheet_and_the_smac_curve() -> None:
    path = need(ADIS / "adis_16405_imu1.rda")
    rec = imunoise.read(path, gyro_units="deg/s", accel_units="g")
    gyro = [i for i, c in enumerate(rec.channels) if c.kind == "gyro"]
    a = analyze(
        np.asarray(rec.values)[:, gyro],
        rec.rate,
        names=[rec.channels[i].name for i in gyro],
        sensors=["gyro"] * len(gyro),
    )
    for ch in a.channels.values():
        n = ch.model.terms["N"].value
        b = ch.model.terms["B"].value
        # Datasheet: about 3 deg/sqrt(h) (0.05 deg/s/sqrt(Hz)) and 25 deg/h in-run
        # stability; the data README's quick check found sigma(1 s) of 2.3-2.8
        # deg/sqrt(h) and ADEV minima of 12-34 deg/h (that is B of 18-51 deg/h).
        assert n is not None
        assert 2.0 < n < 3.5, (ch.name, n)
        assert b is not None
        assert 10.0 < b < 60.0, (ch.name, b)
    # SMAC-Group avar's maximal-overlap ADEV of an ADIS16405 gyro X
    # (deg/s, dyadic taus, 95 % intervals): another recording of the same
    # sensor type; the curves agree within a factor of 1.5 over the taus both
    # have (a different unit and day, so not to the interval).
    smac = need(SHARED / "allan_reference" / "smac_avar" / "smac_imu_allan_variance.csv")
    rows = list(
        csv.DictReader(ln for ln in smac.read_text().splitlines() if not ln.startswith("#"))
    )
    ref = [r for r in rows if "16405" in r["sensor"] and r["channel"] == "Gyro. X"]
    assert len(ref) > 10
    tau = np.array([float(r["tau_s"]) for r in ref])
    adev = np.array([float(r["adev"]) for r in ref])
    ours = a.channels["gx"].allan
    keep = (tau >= ours.tau[0]) & (tau <= ours.tau[-1])
    mine = np.exp(np.interp(np.log(tau[keep]), np.log(ours.tau), np.log(ours.adev))) / DEG
    ratio = mine / adev[keep]
    assert np.all((ratio > 1 / 1.5) & (ratio < 1.5)), ratio


def test_tables_plain_when_piped_and_rich_on_a_terminal() -> None:
    y = imunoise.simulate(2000.0, 100.0, arw=1e-3, channels=2, seed=4)
    a = analyze(y, 100.0, names=["gx", "gy"], sensors=["gyro", "gyro"])
    piped = io.StringIO()
    print_tables(a, file=piped)
    lines = piped.getvalue().splitlines()
    # A title and a header line per channel, one line a row, each value in
    # the header's column; N (deg/sqrt(h)) is the simulated 1e-3 rad/s/sqrt(Hz).
    assert lines[0].startswith("gx: gyro, mean ")
    assert lines[1].split()[:2] == ["term", "value"]
    row = next(r for r in lines if r.startswith("N angle random walk"))
    col = lines[1].index("value")
    assert float(row[col:].split()[0]) == pytest.approx(1e-3 * 60 / DEG, rel=0.03)
    assert row.rstrip().endswith("0.01 s")
    assert "┃" not in piped.getvalue()
    assert sum(r.startswith("gy: gyro") for r in lines) == 1

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty = Terminal()
    print_tables(a, file=tty)
    assert "┃" in tty.getvalue()
    assert "N angle random walk" in tty.getvalue()


def test_log_data_keeps_the_channels_uncopied_and_contiguous(imu_csv: Path) -> None:
    # The six sensor columns are adjacent in the parsed block: a view, each
    # channel contiguous, so neither the selection nor the core copies 48 MB.
    from imunoise.file_analysis import _columns, log_data

    rec = imunoise.read(imu_csv)
    data = log_data(rec, imu_csv)
    assert np.shares_memory(data.values, rec.values)
    assert data.values.flags.f_contiguous
    v = np.asarray(rec.values)
    picked = _columns(v, [0, 2])
    assert picked.flags.f_contiguous
    np.testing.assert_array_equal(picked, v[:, [0, 2]])
