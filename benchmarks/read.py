"""Reading a large CSV log: imunoise.read against numpy.loadtxt and pandas.read_csv.

The file: N rows (default 1e7) of 7 columns, ``t,gx,gy,gz,ax,ay,az`` (time in
s at 100 Hz, gyro in rad/s, accelerometer in m/s^2, printed with 9
significant digits), written once to /tmp (never into the repository) and
reused while its size and header match. Each reader turns it into float64
arrays; imunoise.read also finds the layout, converts units (declared here,
so nothing is guessed) and builds the timing report. Best wall time of
several runs, then the ratios, and a check that the three agree. Figures are
for this machine; the ratio is what to compare. Not a test: no timing is
asserted anywhere.

    pip install '.[bench]'
    python benchmarks/read.py                  # N = 1e7, best of 3
    python benchmarks/read.py --n 1000000 --runs 5
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

HEADER = "t,gx,gy,gz,ax,ay,az"


def make_csv(path: Path, n: int) -> None:
    stamp = path.with_suffix(".n")
    if path.exists() and stamp.exists() and stamp.read_text() == str(n):
        return
    rng = np.random.default_rng(0)
    chunk = 1_000_000
    tmp = path.with_suffix(".tmp")
    with tmp.open("w") as f:
        f.write(HEADER + "\n")
        for start in range(0, n, chunk):
            m = min(chunk, n - start)
            block = np.empty((m, 7))
            block[:, 0] = (start + np.arange(m)) / 100.0
            block[:, 1:4] = rng.standard_normal((m, 3)) * 0.01
            block[:, 4:7] = rng.standard_normal((m, 3)) * 0.05 + [0.0, 0.0, 9.81]
            np.savetxt(f, block, fmt="%.9g", delimiter=",")
    tmp.replace(path)
    path.with_suffix(".n").write_text(str(n))


def best(fn, runs: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=float, default=1e7, help="rows (default 1e7)")
    ap.add_argument("--runs", type=int, default=3, help="runs per reader, best kept")
    ap.add_argument(
        "--file", type=Path, default=Path(tempfile.gettempdir()) / "imunoise_bench_read.csv"
    )
    args = ap.parse_args()
    n = int(args.n)
    t0 = time.perf_counter()
    make_csv(args.file, n)
    size = args.file.stat().st_size
    print(
        f"file {args.file}: {n} rows x 7 columns, {size / 1e6:.0f} MB "
        f"(ready in {time.perf_counter() - t0:.1f} s)"
    )

    import pandas as pd

    import imunoise

    # Each reader's own call is timed, to its own result (a Recording, a
    # DataFrame, an array); turning those into one (n, 7) array for the
    # agreement check is done after, untimed.
    def ours() -> object:
        return imunoise.read(args.file, gyro_units="rad/s", accel_units="m/s^2", time_unit="s")

    def loadtxt() -> object:
        return np.loadtxt(args.file, delimiter=",", skiprows=1)

    def pandas() -> object:
        return pd.read_csv(args.file)

    def as_array(out: object) -> np.ndarray:
        if isinstance(out, imunoise.Recording):
            return np.column_stack([out.time, out.values])
        if isinstance(out, pd.DataFrame):
            return out.to_numpy(dtype=np.float64)
        return np.asarray(out)

    rows = []
    results = {}
    for name, fn in (
        ("imunoise.read", ours),
        ("pandas.read_csv (C engine)", pandas),
        ("numpy.loadtxt", loadtxt),
    ):
        secs, out = best(fn, args.runs)
        results[name] = as_array(out)
        del out
        rows.append((name, secs))
        print(f"  {name:<28} {secs:8.3f} s   {size / 1e6 / secs:7.1f} MB/s")
    ref = results["numpy.loadtxt"]
    for name, arr in results.items():
        assert arr.shape == ref.shape, (name, arr.shape)
        err = float(np.max(np.abs(arr - ref)))
        print(f"  {name:<28} max |difference| from numpy.loadtxt: {err:.3g}")
    ours_s = rows[0][1]
    print(f"imunoise.read vs numpy.loadtxt: {rows[2][1] / ours_s:.1f}x faster")
    print(f"imunoise.read vs pandas.read_csv: {rows[1][1] / ours_s:.2f}x faster")


if __name__ == "__main__":
    main()
