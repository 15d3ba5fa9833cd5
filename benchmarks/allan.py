"""Overlapping ADEV: imunoise against allantools on the same data and taus.

Prints, for each tool, the best wall time of several runs and the extra peak
memory over the input, then the ratios. Figures are for this machine; the
ratio is what to compare. Not a test: no timing is asserted anywhere.

    python benchmarks/allan.py                 # N = 1e7, octave taus, 3 runs
    python benchmarks/allan.py --n 1000000 --runs 5

Memory is measured in a fresh subprocess per tool: the peak resident set
(VmHWM) after the call minus the resident set once the input exists, as a
multiple of the input's size (8 bytes a sample).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np

CHILD = r"""
import json, sys, time
import numpy as np
n, tool, ci = int(sys.argv[1]), sys.argv[2], sys.argv[3] == "ci"
y = np.random.default_rng(0).standard_normal(n) + 1000.0
def rss(field):
    for line in open("/proc/self/status"):
        if line.startswith(field):
            return int(line.split()[1]) * 1024
if tool == "allantools":
    import allantools
    base = rss("VmRSS:")
    allantools.oadev(y, rate=100.0, data_type="freq", taus="octave")
else:
    import imunoise
    base = rss("VmRSS:")
    imunoise.allan(y, 100.0, taus="octave", ci=0.683 if ci else None)
print(json.dumps({"extra": (rss("VmHWM:") - base) / y.nbytes}))
"""


def best_time(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def memory(n: int, tool: str, ci: bool) -> float:
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(n), tool, "ci" if ci else "noci"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return float(json.loads(out)["extra"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000_000)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()

    import allantools

    import imunoise

    y = np.random.default_rng(0).standard_normal(args.n) + 1000.0
    rate = 100.0
    t_ref, d_ref, _, n_ref = allantools.oadev(y, rate=rate, data_type="freq", taus="octave")
    r = imunoise.allan(y, rate, taus="octave", ci=None)
    agree = float(np.max(np.abs(r.adev / d_ref - 1)))
    assert np.array_equal(r.n, n_ref)
    assert np.allclose(r.tau, t_ref)

    t_at = best_time(
        lambda: allantools.oadev(y, rate=rate, data_type="freq", taus="octave"), args.runs
    )
    t_im = best_time(lambda: imunoise.allan(y, rate, taus="octave", ci=None), args.runs)
    t_ci = best_time(lambda: imunoise.allan(y, rate, taus="octave"), args.runs)
    m_at = memory(args.n, "allantools", ci=False)
    m_im = memory(args.n, "imunoise", ci=False)
    m_ci = memory(args.n, "imunoise", ci=True)

    print(
        f"overlapping ADEV, N = {args.n:.3g} samples, {len(r)} octave taus, "
        f"best of {args.runs}; max relative difference {agree:.1e}"
    )
    print(f"{'':28} {'time [s]':>10} {'extra peak memory':>20}")
    print(f"{'allantools.oadev':28} {t_at:10.3f} {m_at:17.2f} x input")
    print(f"{'imunoise.allan, ci=None':28} {t_im:10.3f} {m_im:17.2f} x input")
    print(f"{'imunoise.allan, with CIs':28} {t_ci:10.3f} {m_ci:17.2f} x input")
    print(
        f"speed-up: {t_at / t_im:.1f}x without intervals, {t_at / t_ci:.1f}x with "
        f"intervals (noise identification, EDF, chi-squared at every tau)"
    )


if __name__ == "__main__":
    main()
