"""imunoise.allan_stream: bounded memory, and the in-memory result to 1e-12."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import imunoise
from imunoise import InvalidParameterError, NonFiniteError
from imunoise.stream import STREAM_KINDS, npy_source


def _source(y: np.ndarray, rows: int):
    return lambda: (y[i : i + rows] for i in range(0, y.shape[0], rows))


@pytest.fixture(scope="module")
def log() -> np.ndarray:
    # Three channels with a large offset: white + flicker + random walk.
    g = imunoise.simulate(
        2000.0, 100.0, arw=1e-3, bias_instability=1e-4, rrw=1e-5, channels=3, seed=8
    )
    return g + np.array([300.0, -2.0, 0.0])


@pytest.mark.parametrize("kind", STREAM_KINDS)
@pytest.mark.parametrize("rows", [999, 16384, 65536])
def test_equals_in_memory(log: np.ndarray, kind: str, rows: int) -> None:
    got = imunoise.allan_stream(_source(log, rows), 100.0, kind=kind, taus="octave")
    want = imunoise.allan(log, 100.0, kind=kind, taus="octave")
    assert isinstance(got, tuple)
    assert isinstance(want, tuple)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g.tau, w.tau)
        np.testing.assert_array_equal(g.n, w.n)
        np.testing.assert_allclose(g.avar, w.avar, rtol=1e-12)
        np.testing.assert_array_equal(g.alpha, w.alpha)
        np.testing.assert_allclose(g.ci_high, w.ci_high, rtol=1e-12)


def test_npy_source_and_one_channel(tmp_path: Path, log: np.ndarray) -> None:
    f = tmp_path / "log.npy"
    np.save(f, log)
    before = f.read_bytes()
    got = imunoise.allan_stream(npy_source(f, columns=[1], rows=5000), 100.0)
    want = imunoise.allan(np.ascontiguousarray(log[:, 1]), 100.0)
    assert isinstance(got, imunoise.AllanResult)
    np.testing.assert_allclose(got.adev, want.adev, rtol=1e-12)
    assert f.read_bytes() == before


def test_memory_budget_drops_long_taus(log: np.ndarray) -> None:
    with pytest.warns(UserWarning, match="dropped"):
        r = imunoise.allan_stream(
            _source(log[:, :1], 4096), 100.0, taus="octave", max_memory=8 * 20_001
        )
    assert r.m.max() <= 10_000


def test_bad_input(log: np.ndarray) -> None:
    y = log[:, 0].copy()
    y[123_456] = np.nan
    with pytest.raises(NonFiniteError, match="channel 0: sample 123456 is NaN"):
        imunoise.allan_stream(_source(y[:, None], 10_000), 100.0)
    with pytest.raises(InvalidParameterError, match="unknown"):
        imunoise.allan_stream(_source(log, 10_000), 100.0, kind="totally")
    flip = [0]

    def changing():
        flip[0] += 1
        return iter([log[: 100_000 if flip[0] == 1 else 90_000, :1]])

    with pytest.raises(InvalidParameterError, match="same log"):
        imunoise.allan_stream(changing, 100.0)


def test_modified_time_and_total_at_all_taus_and_their_window(log: np.ndarray) -> None:
    # Every tau (the sliding window refreshed every 4 m terms, at many m),
    # and the window: 3 m + 1 phase values, so m = 1000 fits in 8 x 3001 B.
    y = np.ascontiguousarray(log[:6000, 0])
    for kind in ("modified", "time", "total"):
        got = imunoise.allan_stream(_source(y, 777), 100.0, kind=kind, taus="all", ci=None)
        want = imunoise.allan(y, 100.0, kind=kind, taus="all", ci=None)
        assert isinstance(got, imunoise.AllanResult)
        np.testing.assert_array_equal(got.m, want.m)
        np.testing.assert_allclose(got.avar, want.avar, rtol=1e-12, atol=0)
    with pytest.warns(UserWarning, match="dropped: their window of 3 x tau"):
        r = imunoise.allan_stream(
            _source(y, 500), 100.0, kind="modified", taus="all", max_memory=8 * 3001, ci=None
        )
    assert r.m.max() == 1000
    with pytest.warns(UserWarning, match="dropped: their window of 4 x tau"):
        r = imunoise.allan_stream(
            _source(y, 500), 100.0, kind="total", taus="all", max_memory=8 * 4001, ci=None
        )
    assert r.m.max() == 1000
