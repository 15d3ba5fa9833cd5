"""The bootstrap's chi-squared quantiles: scipy's chi2.ppf against the core's.

``imunoise.identify(result, "fit")`` draws its bootstrap curves from one
uniform per octave group and repetition, mapped through each tau's
chi-squared quantile: a (200, 54) array a channel on the default tau grid.
The channels are those of ``benchmarks/analyze.py`` (three gyro and three
accelerometer axes, 1e6 samples each at 100 Hz, mean removed, 68.3 %
intervals), and the uniforms, groups and degrees of freedom are exactly
the ones identify uses (seed 0, 200 repetitions). Timed in this process,
best of several runs, on the same inputs:

* quantiles: ``scipy.stats.chi2.ppf(u[:, group], edf)`` against the core
  one element at a time (``_core.chi2_ppf``: one thread, the same job as
  scipy's ufunc) and as the bootstrap computes them
  (``_core.noise_quantiles``: each tau walks its group's sorted uniforms,
  the taus on the rayon pool);
* ``identify`` on one channel, before (scipy's quantiles, then the core's
  parallel refits: the code identify had) and after
  (``_core.noise_bootstrap``: draws and refits in one core call), with the
  parts after: the BIC selection, the quantiles, the refits.

Not a test; the figures are for this machine and its load (printed), the
ratios are what to compare.

    python benchmarks/chi2.py [--runs 20]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE), str(HERE.parent / "tests")]


def inputs() -> tuple[Any, np.ndarray, np.ndarray, np.ndarray]:
    """The first channel's AllanResult and identify's edf, groups and uniforms."""
    import imunoise
    from analyze import signals
    from imunoise.noise import MODEL_ERROR

    g, a = signals()
    v = np.column_stack([g, a])
    r = imunoise.allan(v - v.mean(axis=0), 100.0, taus="log", ci=0.683)[0]
    tau = np.asarray(r.tau, dtype=np.float64)
    raw = np.maximum(np.asarray(r.edf, dtype=np.float64), 1.0)
    edf = 1.0 / (1.0 / raw + MODEL_ERROR**2 / 2.0)  # as identify's _fit
    group = np.floor(np.log2(tau / tau[0]) + 1e-9).astype(np.int64)
    u = np.random.default_rng(0).random((200, int(group.max()) + 1))
    return r, edf, group, u


def quantiles(edf: np.ndarray, group: np.ndarray, u: np.ndarray, runs: int) -> np.ndarray:
    """Time and print scipy's quantiles and the core's; the core's walk."""
    from imunoise import _core
    from read import best

    uu = u[:, group]
    flat_u = np.ascontiguousarray(uu.ravel())
    flat_df = np.ascontiguousarray(np.broadcast_to(edf, uu.shape).ravel())
    t_scipy, want = best(lambda: stats.chi2.ppf(uu, edf), runs)
    t_one, one = best(lambda: _core.chi2_ppf(flat_u, flat_df), runs)
    t_walk, walk = best(lambda: _core.noise_quantiles(u, group, edf), runs)
    assert isinstance(want, np.ndarray)
    assert isinstance(one, np.ndarray)
    assert isinstance(walk, np.ndarray)
    d_one = float(np.max(np.abs(one.reshape(uu.shape) / want - 1.0)))
    d_walk = float(np.max(np.abs(walk / want - 1.0)))
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(
        f"chi-squared quantiles, {uu.shape[0]} x {uu.shape[1]} (edf {edf.min():.1f} .. "
        f"{edf.max():.0f}), best of {runs}; load average {load}"
    )
    print(f"{'scipy.stats.chi2.ppf':44} {t_scipy * 1e3:8.3f} ms")
    print(
        f"{'core chi2_ppf, element by element, 1 thread':44} {t_one * 1e3:8.3f} ms  "
        f"{t_scipy / t_one:5.1f}x  (largest difference {d_one:.1e})"
    )
    print(
        f"{'core noise_quantiles (walk, rayon pool)':44} {t_walk * 1e3:8.3f} ms  "
        f"{t_scipy / t_walk:5.1f}x  (largest difference {d_walk:.1e})"
    )
    return walk


def identify(
    r: Any, edf: np.ndarray, group: np.ndarray, u: np.ndarray, *, q: np.ndarray, runs: int
) -> None:
    """Time and print identify before and after, and the parts after."""
    import imunoise
    from imunoise import _core
    from imunoise.noise import _basis
    from read import best

    fast = _core.noise_bootstrap

    def before(  # noqa: PLR0917 (the signature of _core.noise_bootstrap)
        f: Any, model: Any, edf: Any, group: Any, u: Any, iterations: int = 40
    ) -> Any:
        draws = model * stats.chi2.ppf(u[:, group], edf) / edf
        return _core.noise_refit(f, draws, edf, model, iterations)

    t_after, out_after = best(lambda: imunoise.identify(r).to_dict(), runs)
    _core.noise_bootstrap = before  # type: ignore[assignment]
    try:
        t_before, out_before = best(lambda: imunoise.identify(r).to_dict(), runs)
    finally:
        _core.noise_bootstrap = fast
    worst = 0.0
    for sym, t in out_before["terms"].items():  # type: ignore[index]
        if t["value"] is not None:
            for key in ("value", "ci"):
                mine = np.asarray(out_after["terms"][sym][key], dtype=float)  # type: ignore[index]
                worst = max(worst, float(np.max(np.abs(mine / np.asarray(t[key]) - 1.0))))
    tau = np.asarray(r.tau, dtype=np.float64)
    f = _basis(tau)
    avar = np.asarray(r.avar, dtype=np.float64)
    infl = max(len(tau) / max(math.log2(tau[-1] / tau[0]), 1.0), 1.0)
    t_sel, sel = best(lambda: _core.noise_select(f, avar, edf, infl), runs)
    c, used, _ = sel  # type: ignore[misc]
    model = f @ c
    fu = np.ascontiguousarray(f[:, used])
    draws = model * q / edf
    t_refit, _ = best(lambda: _core.noise_refit(fu, draws, edf, model), runs)
    t_boot, _ = best(lambda: _core.noise_bootstrap(fu, model, edf, group, u), runs)
    print(f"identify(fit, bootstrap 200) on one channel ({len(tau)} taus)")
    print(f"{'before: scipy quantiles + core refits':44} {t_before * 1e3:8.3f} ms")
    print(
        f"{'after: core noise_bootstrap':44} {t_after * 1e3:8.3f} ms  "
        f"{t_before / t_after:5.1f}x  (largest difference of a term or bound {worst:.1e})"
    )
    print(f"{'  of which noise_select':44} {t_sel * 1e3:8.3f} ms")
    print(
        f"{'  of which noise_bootstrap':44} {t_boot * 1e3:8.3f} ms "
        f"(the refits alone {t_refit * 1e3:.3f} ms)"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=20)
    args = ap.parse_args()
    r, edf, group, u = inputs()
    q = quantiles(edf, group, u, args.runs)
    identify(r, edf, group, u, q=q, runs=args.runs)


if __name__ == "__main__":
    main()
