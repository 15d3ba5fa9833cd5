"""imunoise.allan against published reference values.

Sources (provenance in ../shared/data/allan_reference/README.md and
VECTORS.md):

* NBS14 10- and 1000-point sets, NIST SP 1065 (2008) pp. 107-108, as
  ``nbs14/nbs14_expected_devs.csv``; tolerance 1e-4 relative (as upstream).
* PHASE.DAT with Stable32 1.60 octave runs: deviation, count, noise alpha and
  the 1-sigma confidence interval (Stable32 prints 5 digits: 1e-3).
* The OCXO record with Stable32 all-tau runs (1e-4), and its octave runs
  with intervals (2e-3: Stable32 ran on a differently normalised file).
* Simulated pink frequency noise with Stable32's noise identification.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

import imunoise
from conftest import ALLAN_REF, column, need, stable32

KIND_OF = {
    "adev": "standard",
    "oadev": "overlapping",
    "mdev": "modified",
    "tdev": "time",
    "hdev": "hadamard",
    "ohdev": "overlapping_hadamard",
    "totdev": "total",
}


def _expected() -> list[tuple[str, str, float, float]]:
    path = ALLAN_REF / "nbs14" / "nbs14_expected_devs.csv"
    if not path.exists():
        return []
    lines = [ln for ln in path.read_text().splitlines() if not ln.startswith("#")]
    return [
        (r["dataset"], r["statistic"], float(r["tau_s"]), float(r["expected"]))
        for r in csv.DictReader(lines)
        if r["statistic"] in KIND_OF
    ]


@pytest.mark.parametrize(("dataset", "stat", "tau", "want"), _expected())
def test_nbs14_published_tables(dataset: str, stat: str, tau: float, want: float) -> None:
    if dataset == "nbs14_10pt":
        y = column(ALLAN_REF / "nbs14" / "nbs14_10pt_freq.txt")
        x = column(ALLAN_REF / "nbs14" / "nbs14_10pt_phase.txt")
    else:
        y = column(ALLAN_REF / "nbs14" / "nbs14_1000pt_freq.txt")
        x = np.concatenate([[0.0], np.cumsum(y - y.mean())])
    for data, inp in ((y, "rate"), (x, "angle")):
        r = imunoise.allan(data, 1.0, kind=KIND_OF[stat], taus=[tau], input=inp)
        assert r.tau.tolist() == [tau]
        assert r.adev[0] == pytest.approx(want, rel=1e-4), (inp, r.adev[0])


def test_nbs14_table_is_complete() -> None:
    rows = _expected()
    if not rows:
        need(ALLAN_REF / "nbs14" / "nbs14_expected_devs.csv")
    # 7 kinds x (2 taus of the 10-point set + 3 of the 1000-point set).
    assert len(rows) == 7 * 5


OCTAVE_FILES = [
    ("adev", "standard"),
    ("oadev", "overlapping"),
    ("mdev", "modified"),
    ("tdev", "time"),
    ("hdev", "hadamard"),
    ("ohdev", "overlapping_hadamard"),
    ("totdev", "total"),
]


@pytest.mark.parametrize(("stat", "kind"), OCTAVE_FILES)
def test_phase_dat_octave_with_confidence_intervals(
    phase_dat: np.ndarray, stat: str, kind: str
) -> None:
    ref = stable32(ALLAN_REF / "allantools" / "phasedat" / f"phase_dat_{stat}_octave.txt")
    r = imunoise.allan(phase_dat, 1.0, kind=kind, taus=ref[:, 1], input="angle")
    np.testing.assert_array_equal(r.m, ref[:, 0])
    np.testing.assert_array_equal(r.n, ref[:, 2])
    np.testing.assert_array_equal(r.alpha, ref[:, 3])
    np.testing.assert_allclose(r.adev, ref[:, 5], rtol=1e-4)
    np.testing.assert_allclose(r.ci_low, ref[:, 4], rtol=1.5e-3)
    np.testing.assert_allclose(r.ci_high, ref[:, 6], rtol=1.5e-3)


def test_phase_dat_oadev_edf_against_stable32(phase_dat: np.ndarray) -> None:
    # EDF column of VECTORS.md section 3 (Greenhall EDF, alpha = 0, d = 2).
    edf = [782.0, 540.7, 306.1, 166.0, 86.4, 43.4, 21.2, 9.55]
    r = imunoise.allan(phase_dat, 1.0, taus="octave", input="angle")
    np.testing.assert_allclose(r.edf[:8], edf, rtol=2e-3)


@pytest.mark.parametrize("stat", ["adev", "oadev", "mdev", "tdev", "hdev", "ohdev", "totdev"])
def test_ocxo_all_tau_against_stable32(stat: str) -> None:
    f = column(ALLAN_REF / "allantools" / "ocxo" / "ocxo_frequency.txt")
    y = (f - 1e7) / 1e7
    ref = stable32(ALLAN_REF / "allantools" / "ocxo" / f"stable32_{stat}_alltau.txt")
    r = imunoise.allan(y, 1.0, kind=KIND_OF[stat], taus=ref[:, 1], ci=None)
    np.testing.assert_array_equal(r.m, ref[:, 0])
    np.testing.assert_allclose(r.adev, ref[:, 5], rtol=1e-4)


@pytest.mark.parametrize("stat", ["adev", "oadev", "mdev", "tdev", "hdev", "ohdev", "totdev"])
def test_ocxo_octave_intervals_against_stable32(stat: str) -> None:
    f = column(ALLAN_REF / "allantools" / "ocxo" / "ocxo_frequency.txt")
    y = (f - 1e7) / 1e7
    ref = stable32(ALLAN_REF / "allantools" / "ocxo" / f"{stat}_octave.txt")
    if stat == "totdev":
        # Stable32 ran these octave files on f/1e7 (mean 1.0, spread 1e-11:
        # "Average = 1.000000e+00" in the header), and its total deviation
        # loses about 1 % to that offset beyond AF 128. The all-tau file,
        # run on the offset-free record, is checked to 1e-4 above.
        ref = ref[ref[:, 0] <= 128]
    r = imunoise.allan(y, 1.0, kind=KIND_OF[stat], taus=ref[:, 1], noise=None)
    np.testing.assert_array_equal(r.m, ref[:, 0])
    np.testing.assert_allclose(r.adev, ref[:, 5], rtol=2e-3)
    # Where at least 30 tau-averages exist, both identify the noise by the
    # lag-1 autocorrelation and must agree, and so must the intervals.
    # Beyond (the last few octaves), Stable32 switches to its B1-ratio test
    # and imunoise carries the last identified type forward: the intervals
    # may differ there, but must still bracket the estimate.
    acf = len(y) // r.m >= 30
    if stat == "totdev":
        # SP 1065 Table 7 gives the total variance's EDF for rate noises
        # only; for phase noise (alpha > 0) imunoise uses the overlapping
        # Allan EDF, a conservative choice that is not Stable32's.
        acf &= r.alpha <= 0
    assert acf.sum() >= 4
    np.testing.assert_array_equal(r.alpha[acf], ref[acf, 3])
    np.testing.assert_allclose(r.ci_low[acf], ref[acf, 4], rtol=2e-3)
    np.testing.assert_allclose(r.ci_high[acf], ref[acf, 6], rtol=2e-3)
    assert np.all(r.ci_low < r.adev)
    assert np.all(r.adev < r.ci_high)


def test_pink_frequency_noise_identification() -> None:
    y = column(ALLAN_REF / "allantools" / "pink_frequency" / "pink_frequency.txt")
    ref = stable32(ALLAN_REF / "allantools" / "pink_frequency" / "s32_oadev_octave.txt")
    r = imunoise.allan(y, 1.0, taus=ref[:9, 1])
    # VECTORS.md section 5: AF 1..256 give -1, -2, -2, -2, -2, -2, 0, 0, 0.
    np.testing.assert_array_equal(r.alpha, [-1, -2, -2, -2, -2, -2, 0, 0, 0])
    np.testing.assert_array_equal(r.alpha, ref[:9, 3])
    np.testing.assert_allclose(r.adev, ref[:9, 5], rtol=1e-4)


@pytest.mark.parametrize("stat", ["adev", "oadev", "mdev", "tdev", "hdev", "ohdev"])
def test_pink_frequency_at_tau0_42s(stat: str) -> None:
    y = column(ALLAN_REF / "allantools" / "pink_frequency" / "pink_frequency.txt")
    ref = stable32(ALLAN_REF / "allantools" / "pink_frequency" / f"{stat}.txt")
    r = imunoise.allan(y, 1.0 / 42.0, kind=KIND_OF[stat], taus=ref[:, 1], ci=None)
    np.testing.assert_allclose(r.tau, ref[:, 1], rtol=1e-12)
    np.testing.assert_allclose(r.adev, ref[:, 5], rtol=1e-4)


def test_exact_alternating_sequence() -> None:
    # VECTORS.md section 6: OADEV(m) = sqrt(2)/m for odd m, 0 for even m.
    y = np.where(np.arange(1000) % 2 == 0, 1.0, -1.0)
    r = imunoise.allan(y, 1.0, taus=np.arange(1, 10), ci=None)
    odd = r.m % 2 == 1
    np.testing.assert_allclose(
        r.adev[odd], [1.414214, 0.471405, 0.282843, 0.202031, 0.157135], rtol=5e-6
    )  # 6 printed digits
    np.testing.assert_allclose(r.adev[odd], np.sqrt(2) / r.m[odd], rtol=1e-12)
    assert np.all(r.adev[~odd] < 1e-12)
    np.testing.assert_array_equal(r.n[odd], [999, 995, 991, 987, 983])


def test_exact_rate_ramp() -> None:
    # y_k = a k, R = a / tau0^2: ADEV(tau) = R tau / sqrt(2).
    y = 0.01 * np.arange(5000.0)
    r = imunoise.allan(y, 1.0, kind="standard", taus="octave", ci=None)
    np.testing.assert_allclose(
        r.adev[:5], [0.00707107, 0.01414214, 0.02828427, 0.05656854, 0.11313708], rtol=1e-6
    )


def test_ieee952_model_curve_identity() -> None:
    # VECTORS.md section 7: the model function behind the noise fits, with
    # its published ADEV values; and the Allan deviation of white rate noise
    # plus a rate ramp, simulated exactly (no randomness), follows it.
    q, n, b, k, rr = 1e-4, 5e-3, 1e-3, 1e-5, 1e-7
    tau = np.array([0.01, 0.1, 1, 10, 100, 1000, 10000])
    model = np.sqrt(
        3 * q**2 / tau**2
        + n**2 / tau
        + 2 * np.log(2) / np.pi * b**2
        + k**2 * tau / 3
        + rr**2 * tau**2 / 2
    )
    np.testing.assert_allclose(
        model,
        [
            5.291920e-02,
            1.591984e-02,
            5.046910e-03,
            1.715198e-03,
            8.334612e-04,
            7.103552e-04,
            1.130090e-03,
        ],
        rtol=1e-6,
    )
    # The ramp term R^2 tau^2 / 2 is reproduced exactly by the estimator.
    ramp = rr * np.arange(200_000.0) / 100.0
    r = imunoise.allan(ramp, 100.0, taus=[1.0, 10.0, 100.0], ci=None)
    np.testing.assert_allclose(r.avar, rr**2 * r.tau**2 / 2, rtol=1e-6)
