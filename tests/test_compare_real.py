"""``imunoise compare`` on a real static gyro: a slice of the ADIS16405 recording 1.

The log is ``../shared/data/real/adis16405_calgary/adis_16405_imu1.rda``
(University of Calgary via SMAC-Group/imudata, CC BY-NC-SA 4.0; 100 Hz,
gyro in deg/s; see ../shared/data/real/README.md). The ADIS16405
datasheet's rate noise density is 0.05 deg/s/sqrt(Hz), 3 deg/sqrt(h)
(typical), and the recordings measure 2.2-2.7 deg/sqrt(h) over all five.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

import numpy as np
import pytest

from conftest import SHARED, need
from imunoise.cli import main
from imunoise.compare import lowfreq_dc_gain

if TYPE_CHECKING:
    from pathlib import Path

LOG = SHARED / "real" / "adis16405_calgary" / "adis_16405_imu1.rda"


@pytest.fixture(scope="module")
def gz(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    import imunoise

    rec = imunoise.read(need(LOG), gyro_units="deg/s", accel_units="g")
    # The first 120,000 samples (20 min) of gyro Z: minutes of a static log, a second to run.
    x = rec["gz"][:120_000]
    d: Path = tmp_path_factory.mktemp("real")
    np.save(d / "gz.npy", x)
    js = d / "c.json"
    argv = ["compare", str(d / "gz.npy"), "--rate", "100", "--gyro-units", "rad/s"]
    assert main([*argv, "--filters", "kf,pf,iir", "--particles", "200", "--json", str(js)]) == 0
    doc = json.loads(js.read_text())
    (ch,) = doc["channels"].values()
    ch["_x"] = x
    return ch


def test_raw_arw_is_in_the_datasheet_band(gz: dict[str, Any]) -> None:
    n = gz["table"]["raw"]["N"]
    assert gz["units"]["N"] == "deg/sqrt(h)"
    # Datasheet typical 3 deg/sqrt(h); this part runs a little quieter, like every
    # recording of the set (2.2-2.7 on the full logs).
    assert 2.0 < n < 3.0
    lo, hi = gz["table"]["raw"]["N_ci"]
    assert lo < n < hi


def test_the_study_model_on_the_real_gyro(gz: dict[str, Any]) -> None:
    # The AR(1) of a real ADIS gyro is near the study's 0.174 (0.168-0.204 on recording 1).
    a = gz["model"]["A"][0][0]
    assert 0.1 < a < 0.3
    # Its Kalman filter's closed-form DC gain is near the study's 0.55, and the particle
    # filter's, measured by the block-mean regression on this log, agrees within 2 %.
    g = gz["dc_gain"]["kf"]
    assert 0.5 < g < 0.65
    assert gz["dc_gain"]["pf"] == pytest.approx(g, rel=0.02)


def test_dc_gain_normalisation_identity_on_the_real_gyro(gz: dict[str, Any]) -> None:
    t, nrm, g = gz["table"], gz["normalised"], gz["dc_gain"]
    for k in ("kf", "iir"):
        # Allan deviation is linear in the signal's scale, so dividing the output by g
        # divides N by g: the normalised N is N / g (to the fit's tolerance, 1e-6) ...
        assert nrm[k]["N"] == pytest.approx(t[k]["N"] / g[k], rel=1e-6)
    # ... and for the study's KF it is the raw N again: the KF's "reduction" of N on a
    # real gyro is its DC gain (within the raw N's interval widened by 1 %).
    lo, hi = t["raw"]["N_ci"]
    assert 0.99 * lo < nrm["kf"]["N"] < 1.01 * hi
    assert t["kf"]["N"] < 0.7 * t["raw"]["N"]


def test_measured_dc_gain_of_the_kalman_filter_on_the_real_gyro(gz: dict[str, Any]) -> None:
    import imunoise

    x = gz["_x"] - np.mean(gz["_x"])
    m = imunoise.StateSpace(gz["model"]["A"], gz["model"]["H"], gz["model"]["Q"], gz["model"]["R"])
    y = imunoise.KalmanFilter(m).filter(x).x[:, 0]
    assert lowfreq_dc_gain(x, y) == pytest.approx(gz["dc_gain"]["kf"], rel=0.01)
