"""imunoise.identify: noise terms recovered from simulations with known truth.

Units are checked against the conversions of VECTORS.md section 7 and its
worked example; the fit is compared with the IEEE 952 slope method over
Monte Carlo seeds (the figures are in the closing note and the README).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import imunoise
from imunoise import InvalidParameterError, TooShortError

DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def runs() -> list[imunoise.AllanResult]:
    # 4 h at 100 Hz; N = 1e-4 rad/sqrt(s), B = 2e-5 rad/s, K = 2e-6 rad/s/sqrt(s).
    return [
        imunoise.allan(
            imunoise.simulate(14400.0, 100.0, arw=1e-4, bias_instability=2e-5, rrw=2e-6, seed=seed),
            100.0,
        )
        for seed in range(12)
    ]


TRUTH = {"N": 1e-4, "B": 2e-5, "K": 2e-6}


def test_fit_recovers_each_term_inside_its_interval(runs: list[imunoise.AllanResult]) -> None:
    covered = dict.fromkeys(TRUTH, 0)
    for r in runs:
        m = imunoise.identify(r, ci=0.95, bootstrap=200)
        for k, v in TRUTH.items():
            t = m.terms[k]
            if t.ci_si is None:  # left out by BIC: a miss
                assert t.reason
                continue
            covered[k] += t.ci_si[0] <= v <= t.ci_si[1]
    # Measured coverage of the nominal 95 % intervals over 30 seeds:
    # N 100 %, B 87 %, K 60 % (K is biased low where B and K overlap).
    # Over 12 seeds require 10, 7 and 4 hits: bounds that those coverages
    # pass with probability 0.9 or more, and a coverage of 50 % (N), 30 %
    # (B) or 10 % (K) with at most 0.02.
    assert covered["N"] >= 10, covered
    assert covered["B"] >= 7, covered
    assert covered["K"] >= 4, covered


def test_fit_beats_the_slope_method(runs: list[imunoise.AllanResult]) -> None:
    err: dict[str, dict[str, list[float]]] = {"fit": {}, "slopes": {}}
    for r in runs:
        for method, table in err.items():
            m = imunoise.identify(r, method, bootstrap=50)
            for k, v in TRUTH.items():
                table.setdefault(k, []).append((m.terms[k].value_si or 0.0) / v - 1.0)
    rmse = {
        meth: {k: math.sqrt(np.mean(np.square(e))) for k, e in d.items()} for meth, d in err.items()
    }
    # Measured over 30 seeds: RMSE of B 10 % against 48 % (the slope
    # method reads B at the minimum, still lifted by the white noise), of
    # K 20 % against 29 %, of N 0.3 % for both.
    assert rmse["fit"]["B"] < 0.5 * rmse["slopes"]["B"]
    assert rmse["fit"]["B"] < 0.2
    assert rmse["fit"]["N"] < 0.015
    assert rmse["fit"]["K"] < 0.45


def test_absent_terms_come_back_null_with_a_reason() -> None:
    y = imunoise.simulate(3600.0, 100.0, arw=1e-4, seed=9)
    m = imunoise.identify(imunoise.allan(y, 100.0))
    assert m.terms["N"].value_si == pytest.approx(1e-4, rel=0.02)
    for k in ("Q", "R"):
        assert m.terms[k].value is None
        assert m.terms[k].reason


def test_units_of_a_gyro_follow_vectors_section_7() -> None:
    # Worked example: 100 Hz, per-sample white std 0.05 deg/s gives
    # N = 0.005 deg/sqrt(s) = 0.3 deg/sqrt(h) = 8.7266e-5 rad/s/sqrt(Hz).
    y = np.deg2rad(0.05) * np.random.default_rng(0).standard_normal(360_000)
    m = imunoise.identify(imunoise.allan(y, 100.0))
    n = m.terms["N"]
    assert n.unit == "deg/sqrt(h)"
    assert n.value == pytest.approx(0.3, rel=0.01)
    assert m.continuous["noise_density"].value == pytest.approx(8.7266e-5, rel=0.01)
    assert m.continuous["noise_density"].unit == "rad/s/sqrt(Hz)"
    assert m.continuous["noise_density"].form == "continuous"
    # Discrete: sigma_d = N sqrt(fs) is the per-sample std we put in.
    d = m.discrete["white_noise_std"]
    assert d.value == pytest.approx(np.deg2rad(0.05), rel=0.01)
    assert "discrete" in d.form


def test_unit_factors() -> None:
    # B [deg/h] = 3600 B [deg/s]; K [deg/h/sqrt(h)] = 216000 K [deg/s/sqrt(s)].
    y = imunoise.simulate(14400.0, 100.0, arw=1e-4, bias_instability=2e-5, rrw=2e-6, seed=1)
    m = imunoise.identify(imunoise.allan(y, 100.0))
    b, k = m.terms["B"], m.terms["K"]
    assert b.value is not None
    assert b.value_si is not None
    assert b.value == pytest.approx(b.value_si / DEG * 3600.0, rel=1e-12)
    assert k.value is not None
    assert k.value_si is not None
    assert k.value == pytest.approx(k.value_si / DEG * 216000.0, rel=1e-12)
    assert m.continuous["random_walk"].unit == "rad/s^2/sqrt(Hz)"
    assert m.discrete["bias_random_walk_std"].value == pytest.approx(k.value_si / 10.0)


def test_accelerometer_units() -> None:
    y = imunoise.simulate(7200.0, 100.0, arw=2e-3, bias_instability=5e-4, seed=2)  # m/s^2
    m = imunoise.identify(imunoise.allan(y, 100.0), sensor="accel")
    n, b = m.terms["N"], m.terms["B"]
    assert n.unit == "m/s/sqrt(h)"
    assert n.value == pytest.approx(2e-3 * 60, rel=0.03)
    assert b.unit == "mg"
    assert b.value is not None
    assert b.value_si is not None
    assert b.value == pytest.approx(b.value_si / 9.80665 * 1000, rel=1e-12)
    assert m.continuous["noise_density"].unit == "m/s^2/sqrt(Hz)"
    assert m.continuous["random_walk"].unit == "m/s^3/sqrt(Hz)"


def test_slope_method_reads_the_ieee_points() -> None:
    # Pure white noise: the -1/2 line read at tau = 1 s is N.
    y = 1e-3 * np.random.default_rng(5).standard_normal(200_000)
    m = imunoise.identify(imunoise.allan(y, 100.0), "slopes")
    assert m.terms["N"].value_si == pytest.approx(1e-3 / 10.0, rel=0.03)
    assert m.method == "slopes"


def test_to_dict_is_json_ready() -> None:
    import json

    y = imunoise.simulate(3600.0, 100.0, arw=1e-4, seed=3)
    d = imunoise.identify(imunoise.allan(y, 100.0)).to_dict()
    text = json.dumps(d, allow_nan=False)
    assert '"N"' in text
    assert d["terms"]["Q"]["value"] is None


def test_bad_input() -> None:
    y = imunoise.simulate(100.0, 100.0, arw=1e-4, seed=3)
    with pytest.raises(InvalidParameterError, match="unknown method"):
        imunoise.identify(imunoise.allan(y, 100.0), "guess")
    with pytest.raises(InvalidParameterError, match="sensor"):
        imunoise.identify(imunoise.allan(y, 100.0), sensor="magnetometer")
    with pytest.raises(InvalidParameterError, match="overlapping"):
        imunoise.identify(imunoise.allan(y, 100.0, kind="modified"))
    with pytest.raises(TooShortError):
        imunoise.identify(imunoise.allan(y, 100.0, taus=[0.01, 0.1]))
