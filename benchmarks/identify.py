"""imunoise.identify on 6 channels: the Rust fit against the scipy reference.

The channels are those of ``benchmarks/analyze.py`` (three gyro and three
accelerometer axes, 1e6 samples each at 100 Hz); their Allan deviations
are computed once, as ``imunoise analyze`` does (mean removed, the default
tau grid, 68.3 % intervals). Then ``identify`` (the default: BIC over the
31 subsets, 200 bootstrap refits) runs on the same six AllanResults two
ways, in this process, best of several runs:

* the scipy reference: the subset fits and the bootstrap refits of
  ``tests/test_noise_fit.py`` (iteratively reweighted
  ``scipy.optimize.nnls`` in a Python loop, the implementation identify had
  before), put in place of the core's functions;
* imunoise: the Rust core (``imunoise_core::noise_fit``), subsets and
  refits in parallel.

The reference also draws the bootstrap curves with scipy's
``chi2.ppf`` (``tests/test_noise_fit.py`` ``ref_bootstrap``), imunoise
with the core's quantile (``_core.noise_bootstrap``; see
``benchmarks/chi2.py`` for that part alone). Not a test; the figures are
for this machine, the ratio is what to compare.

    python benchmarks/identify.py [--runs 5]
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE), str(HERE.parent / "tests")]


def main() -> None:
    import imunoise
    from analyze import signals
    from imunoise import _core
    from read import best  # best of several runs, as read.py times them
    from test_noise_fit import problem, ref_bootstrap, ref_refit, ref_select

    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    g, a = signals()
    v = np.column_stack([g, a])
    results = imunoise.allan(v - v.mean(axis=0), 100.0, taus="log", ci=0.683)
    sensors = ["gyro"] * 3 + ["accel"] * 3

    def run() -> list[dict[str, object]]:
        pairs = zip(results, sensors, strict=True)
        return [imunoise.identify(r, sensor=s).to_dict() for r, s in pairs]

    t_rust, out_rust = best(run, args.runs)
    fast = (_core.noise_select, _core.noise_bootstrap)
    _core.noise_select, _core.noise_bootstrap = ref_select, ref_bootstrap  # type: ignore[assignment]
    try:
        t_ref, out_ref = best(run, args.runs)
    finally:
        _core.noise_select, _core.noise_bootstrap = fast
    # The fits alone (what the core took over): selection and 200 refits
    # per channel on the same curves and draws, without the quantile draws.
    probs = [problem(r) for r in results]
    rng = np.random.default_rng(0)
    draws = []
    for f, avar, edf, infl in probs:
        c = _core.noise_select(f, avar, edf, infl)[0]
        draws.append((f @ c) * rng.chisquare(edf, size=(200, len(edf))) / edf)

    def fits(select: Callable[..., Any], refit: Callable[..., Any]) -> Callable[[], None]:
        def go() -> None:
            for (f, avar, edf, infl), d in zip(probs, draws, strict=True):
                c, used, _ = select(f, avar, edf, infl)
                refit(np.ascontiguousarray(f[:, used]), d, edf, f @ c)

        return go

    f_ref, _ = best(fits(ref_select, ref_refit), args.runs)
    f_rust, _ = best(fits(_core.noise_select, _core.noise_refit), args.runs)
    worst = 0.0
    for dr, dp in zip(out_rust, out_ref, strict=True):  # type: ignore[call-overload]
        for sym, t in dp["terms"].items():
            if t["value"] is not None:
                worst = max(worst, abs(dr["terms"][sym]["value"] / t["value"] - 1.0))
    n_tau = len(results[0])
    print(
        f"identify on 6 channels ({n_tau} taus each, BIC over 31 subsets, "
        f"200 bootstrap refits), best of {args.runs}"
    )
    print(f"{'scipy reference (nnls in a Python loop)':42} {t_ref:8.3f} s")
    print(f"{'imunoise (Rust noise_fit)':42} {t_rust:8.3f} s")
    print(f"speed-up: {t_ref / t_rust:.1f}x")
    print("of which the fits (31 subsets + 200 refits a channel, no quantile draws):")
    print(f"{'  scipy reference':42} {f_ref:8.3f} s")
    print(f"{'  imunoise':42} {f_rust:8.3f} s")
    print(f"  speed-up: {f_ref / f_rust:.1f}x")
    print(f"largest relative difference of a term between the two: {worst:.1e}")


if __name__ == "__main__":
    main()
