"""Stubs of the compiled module ``imunoise._core`` (crates/imunoise-py)."""

from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

__version__: str

def allan(
    data: npt.NDArray[np.float64],
    factors: list[int],
    kind: str,
    input: str,  # noqa: A002
    rate: float,
    alpha: int | None = None,
    edf: bool = True,
) -> list[
    tuple[
        npt.NDArray[np.uint64],
        npt.NDArray[np.float64],
        npt.NDArray[np.uint64],
        npt.NDArray[np.float64],
        npt.NDArray[np.int64],
        npt.NDArray[np.float64],
    ]
]: ...
def tau_factors(grid: str, n_phase: int, per_decade: int = 10) -> list[int]: ...
def edf_greenhall(
    alpha: int, d: int, m: int, n_phase: int, overlapping: bool, modified: bool
) -> float | None: ...
def allan_kinds() -> list[str]: ...
def column_summary(
    data: npt.NDArray[np.float64], window: int
) -> tuple[
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
    npt.NDArray[np.int64],
    npt.NDArray[np.float64],
]: ...
def parse_text(
    data: npt.NDArray[np.uint8],
    columns: int,
    delimiter: int | None = None,
    first_line: int = 1,
    whole: bool = True,
) -> tuple[npt.NDArray[np.float64], int, int, int, bool]: ...
def step_summary(
    t: npt.NDArray[np.float64],
) -> tuple[int, int | None, float, float, int, int | None, float]: ...
def all_finite(values: npt.NDArray[np.float64]) -> bool: ...
def simulate(
    rate: float,
    samples: int,
    seed: int,
    channels: int = 1,
    bias: float = 0.0,
    white: float = 0.0,
    flicker: float = 0.0,
    flicker_band: tuple[float, float] | None = None,
    random_walk: float = 0.0,
    quantization: float = 0.0,
    ramp: float = 0.0,
    ar: list[float] = ...,
    ar_sigma: float = 0.0,
    gauss_markov: tuple[float, float] | None = None,
) -> npt.NDArray[np.float64]: ...

class AllanStream:
    def __init__(self) -> None: ...
    def scan(self, chunk: npt.NDArray[np.float64]) -> None: ...
    def samples(self) -> int: ...
    def start(self, kind: str, factors: list[int], max_window: int) -> None: ...
    def sweep(self, chunk: npt.NDArray[np.float64]) -> None: ...
    def finish(
        self, rate: float, alpha: int | None = None, edf: bool = True
    ) -> list[tuple[Any, ...]]: ...

# Filters (crates/imunoise-py/src/filters.rs). Arrays come back flat; the
# model is (A, H, Q, R, x0, P0); z is (n, channels, p).
_F: TypeAlias = npt.NDArray[np.float64]
_B: TypeAlias = npt.NDArray[np.bool_]

def kalman_filter(
    z: _F,
    a: _F,
    h: _F,
    q: _F,
    r: _F,
    x0: _F,
    p0: _F,
    skip_missing: bool = False,
    steady_state: bool = False,
    smooth: bool = False,
) -> list[tuple[_F, _F, _F, _F, float, _B]]: ...
def kalman_gain(a: _F, h: _F, q: _F, r: _F, x0: _F, p0: _F) -> list[float] | None: ...
def adaptive_filter(
    z: _F,
    a: _F,
    h: _F,
    q: _F,
    r: _F,
    x0: _F,
    p0: _F,
    method: str,
    forgetting: float,
    window: int,
    estimate_r: bool,
    estimate_q: bool,
    skip_missing: bool = False,
) -> list[tuple[_F, _F, _F, _F, float, _B, _F, _F]]: ...
def particle_filter(
    z: _F,
    a: _F,
    h: _F,
    q: _F,
    r: _F,
    x0: _F,
    p0: _F,
    particles: int,
    resampler: str,
    ess_threshold: float,
    proposal: str,
    likelihood: str,
    df: float,
    seed: int,
    runs: int = 1,
    skip_missing: bool = False,
) -> list[tuple[_F, _F, _F, _F, _F, _B, float, _B]]: ...
def resample_indices(weights: _F, m: int, method: str, seed: int) -> npt.NDArray[np.uint64]: ...
def resamplers() -> list[str]: ...

# Noise-term fit (crates/imunoise-py/src/noise.rs): f is (points, terms),
# avar, edf and start (points,), draws (draws, points).
def noise_wnnls(f: _F, avar: _F, edf: _F, start: _F | None = None, iterations: int = 40) -> _F: ...
def noise_select(f: _F, avar: _F, edf: _F, infl: float) -> tuple[_F, _B, float]: ...
def noise_refit(f: _F, draws: _F, edf: _F, start: _F, iterations: int = 40) -> _F: ...
def noise_bootstrap(
    f: _F, model: _F, edf: _F, group: npt.NDArray[np.int64], u: _F, iterations: int = 40
) -> _F: ...
def noise_quantiles(u: _F, group: npt.NDArray[np.int64], edf: _F) -> _F: ...
def chi2_ppf(u: _F, df: _F) -> _F: ...
