"""End to end: imunoise's analysis of a 6-channel log against a peer pipeline.

The log: 2.78 h at 100 Hz (1e6 samples a channel), three gyro and three
accelerometer axes simulated with known terms, written as CSV in /tmp. The
peer pipeline does what people do today: pandas.read_csv, then allantools
oadev per channel at log-spaced taus, then the IEEE 952 slope reading (N at
1 s from the -1/2 line, B as the minimum over 0.664). imunoise does more
(intervals at every tau, the constrained ML fit with bootstrap intervals,
the static check). Both are timed in this process, in turn (peer, ours,
peer, ours, ...: a slow spell of the machine weighs on both), each run
from a warm page cache (the file read once, untimed, before it), best of
several runs, and the figures and the ratio printed, with the spread of
the run-by-run ratios and each side's split (reading, analysis).
``--cli`` also times both as a fresh process each, start-up and imports
included: ``imunoise analyze FILE --json OUT`` (byte-compiled
first, as pip compiles a wheel) against this script running the peer
pipeline. Not a test.

    python benchmarks/analyze.py [--runs 3] [--cli]
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np


def signals() -> tuple[np.ndarray, np.ndarray]:
    """The log's gyro and accelerometer channels, (1e6, 3) each, SI."""
    import imunoise

    n_s, fs = 10_000.0, 100.0
    g = imunoise.simulate(
        n_s,
        fs,
        arw=math.radians(0.3) / 60,
        bias_instability=math.radians(5) / 3600,
        channels=3,
        seed=1,
    )
    a = imunoise.simulate(n_s, fs, arw=0.05 / 60, bias_instability=5e-4, channels=3, seed=2)
    return g, a


def make_log(path: Path) -> None:
    g, a = signals()
    t = np.arange(g.shape[0]) / 100.0
    data = np.column_stack([t, g, a])
    header = "t,gx,gy,gz,ax,ay,az\ns,rad/s,rad/s,rad/s,m/s^2,m/s^2,m/s^2"
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.9g")


NAMES = ("gx", "gy", "gz", "ax", "ay", "az")


def peer_read(path: Path) -> object:
    import pandas as pd

    return pd.read_csv(path, skiprows=[1])


def peer_analyze(df: object) -> dict[str, tuple[float, float]]:
    import allantools

    out = {}
    for name in NAMES:
        y = df[name].to_numpy()  # type: ignore[index]
        tau, adev, _, _ = allantools.oadev(y, rate=100.0, data_type="freq", taus="log10")
        slope = np.gradient(np.log10(adev), np.log10(tau))
        i = int(np.argmin(np.abs(slope + 0.5)))
        n = 10 ** (np.log10(adev[i]) + 0.5 * np.log10(tau[i]))
        out[name] = (float(n), float(adev.min() / 0.6643))
    return out


def peer(path: Path) -> dict[str, tuple[float, float]]:
    return peer_analyze(peer_read(path))


def ours_read(path: Path) -> object:
    import imunoise

    return imunoise.read(path)


def ours_analyze(rec: object) -> dict[str, tuple[float, float]]:
    from imunoise.analysis import analyze

    a = analyze(
        rec.values,  # type: ignore[attr-defined]
        rec.rate,  # type: ignore[attr-defined]
        names=list(rec.names),  # type: ignore[attr-defined]
        sensors=[c.kind for c in rec.channels],  # type: ignore[attr-defined]
    )
    return {
        k: (c.model.terms["N"].value_si or math.nan, c.model.terms["B"].value_si or math.nan)
        for k, c in a.channels.items()
    }


def ours_allan(rec: object) -> object:
    """The six Allan deviations with intervals alone (part of ``analyze``)."""
    from imunoise.allan import allan

    return allan(rec.values, rec.rate)  # type: ignore[attr-defined]


def ours_terms(per: object, rec: object) -> object:
    """The six identifications alone (part of ``analyze``), from ``ours_allan``'s results."""
    from imunoise.analysis import identified

    chans = rec.channels  # type: ignore[attr-defined]
    means = np.zeros(len(chans))
    kinds, units = [c.kind for c in chans], [c.unit for c in chans]
    names = list(rec.names)  # type: ignore[attr-defined]
    return identified(per, means, names, kinds, units, method="fit", ci=0.683, seed=0)  # type: ignore[arg-type]


def ours(path: Path) -> dict[str, tuple[float, float]]:
    return ours_analyze(ours_read(path))


def process(cmd: list[str], runs: int) -> float:
    """Best wall time of ``cmd`` as a fresh process, s."""
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return min(times)


def warm(arg: object) -> None:
    """Read the log once, untimed, when ``arg`` is its path: each timed run
    starts from the page cache. (This machine pages out memory left idle
    for about a second, DAMON's proactive reclaim; a file last read before
    the other side's 1.5 s run came back from disk in part.)"""
    if isinstance(arg, Path):
        with arg.open("rb") as f:
            while f.read(1 << 24):
                pass


def best(fn, arg, runs: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(runs):
        warm(arg)
        t0 = time.perf_counter()
        out = fn(arg)
        times.append(time.perf_counter() - t0)
    return min(times), out


def in_turn(fa, fb, arg, runs: int) -> tuple[list[float], object, list[float], object]:
    """Times of ``fa(arg)`` and ``fb(arg)`` run in turn (a, b, a, b, ...).

    A slow spell of the machine then weighs on both sides alike; the lists
    are in run order, so ``tb[i] / ta[i]`` is the ratio of one pair.
    """
    ta, tb, oa, ob = [], [], None, None
    for _ in range(runs):
        warm(arg)
        t0 = time.perf_counter()
        oa = fa(arg)
        ta.append(time.perf_counter() - t0)
        warm(arg)
        t0 = time.perf_counter()
        ob = fb(arg)
        tb.append(time.perf_counter() - t0)
    return ta, oa, tb, ob


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--cli", action="store_true", help="also time both as fresh processes")
    ap.add_argument("--peer-file", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    if args.peer_file:  # the peer as its own process (for --cli)
        peer(args.peer_file)
        return
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "imu.csv"
        make_log(path)
        mb = path.stat().st_size / 1e6
        ours(path)  # warm: the file in the page cache, the imports done
        peer_times, r_peer, ours_times, r_ours = in_turn(peer, ours, path, args.runs)
        t_peer, t_ours = min(peer_times), min(ours_times)
        pairs = sorted(p / o for p, o in zip(peer_times, ours_times, strict=True))
        # The splits: each step alone, best of the runs.
        tp_read, df = best(peer_read, path, args.runs)
        tp_an, _ = best(peer_analyze, df, args.runs)
        to_read, rec = best(ours_read, path, args.runs)
        to_an, _ = best(ours_analyze, rec, args.runs)
        to_allan, per = best(ours_allan, rec, args.runs)
        to_terms, _ = best(lambda p: ours_terms(p, rec), per, args.runs)
        if args.cli:
            # Byte-compiled, as a wheel is by pip and as the peer's libraries
            # are: an editable install under PYTHONDONTWRITEBYTECODE would
            # compile every imunoise module from source at each start.
            import compileall

            import imunoise

            compileall.compile_dir(Path(imunoise.__file__).parent, quiet=1)
            out = Path(d) / "a.json"
            c_ours = process(
                [sys.executable, "-m", "imunoise", "analyze", str(path), "--json", str(out)],
                args.runs,
            )
            c_peer = process([sys.executable, __file__, "--peer-file", str(path)], args.runs)
    print(f"6-channel log, 1e6 samples a channel at 100 Hz ({mb:.0f} MB CSV), best of {args.runs}")
    print(f"{'pandas + allantools.oadev + slopes':38} {t_peer:8.3f} s")
    print(f"{'  pandas.read_csv':38} {tp_read:8.3f} s")
    print(f"{'  allantools.oadev + slopes, 6 axes':38} {tp_an:8.3f} s")
    print(f"{'imunoise read + analyze (fit, CIs)':38} {t_ours:8.3f} s")
    print(f"{'  imunoise.read':38} {to_read:8.3f} s")
    print(f"{'  analyze (checks, ADEV, fit)':38} {to_an:8.3f} s")
    print(f"{'    of it: ADEV with intervals, 6 axes':38} {to_allan:8.3f} s")
    print(f"{'    of it: noise terms, 6 axes':38} {to_terms:8.3f} s")
    print(
        f"speed-up: {t_peer / t_ours:.1f}x (best against best; run by run, in turn: "
        f"{pairs[0]:.1f}x to {pairs[-1]:.1f}x, median {pairs[len(pairs) // 2]:.1f}x)"
    )
    if args.cli:
        print("as fresh processes (interpreter start-up and imports included):")
        print(f"{'  python peer script':38} {c_peer:8.3f} s")
        print(f"{'  imunoise analyze FILE --json OUT':38} {c_ours:8.3f} s")
        print(f"  speed-up: {c_peer / c_ours:.1f}x")
    print("gx: N [rad/sqrt(s)], B [rad/s]  truth 8.727e-05, 2.424e-05")
    print(f"  peer     {r_peer['gx'][0]:.4e}, {r_peer['gx'][1]:.4e}")  # type: ignore[index]
    print(f"  imunoise {r_ours['gx'][0]:.4e}, {r_ours['gx'][1]:.4e}")  # type: ignore[index]


if __name__ == "__main__":
    main()
