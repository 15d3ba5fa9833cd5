"""Streaming Allan deviation of long logs: memory and throughput, per format.

For each format asked for, writes a log to a temporary folder, then runs,
each in a fresh process (so that peak memory is the run's own) and best of
``--repeat`` runs, the in-memory path and the streaming path on the same
file, and prints time, throughput, extra peak memory (VmHWM minus the
resident set before the work) and the ratios. Overlapping ADEV at octave
taus with intervals. Not a test.

* ``npy``: a 1.5e8-sample single-channel float64 log (1.2 GB). In memory:
  ``np.load`` + ``imunoise.allan``; streamed: ``imunoise.allan_stream``
  over ``npy_source`` (two passes of plain reads). Both limited to the taus
  the streaming window allows (m <= 2^25 with max_memory = 560 MB).
* ``parquet``: a 3-gyro log with a timestamp column, ``--parquet-n`` rows
  (default 3e7, 960 MB as float64), row groups of 1 M rows. In memory:
  ``imunoise.read`` + ``imunoise.allan``; streamed: ``allan_stream`` over
  ``chunk_source`` (row group batches; the timestamps checked in pass 1).
* ``csv``: the 1e7-row, 7-column CSV of ``benchmarks/read.py`` (``t`` and
  six axes, 0.9 GB; ``--csv-n`` rows). Read alone: ``imunoise.read`` against
  one streamed pass over ``chunk_source`` (the core's parser, a block of
  text at a time); then the whole analysis: ``read`` + ``allan`` of the six
  axes against ``allan_stream`` (two passes over the text).
* ``bag``: a ROS 1 bag of ``--bag-n`` Imu messages (default 1e6, 2.8 h at
  100 Hz). In memory: ``imunoise.read`` + ``allan`` of the six axes;
  streamed: ``allan_stream`` over ``chunk_source`` (rosbags, message by
  message: the two passes deserialise every message twice).

    python benchmarks/stream.py [--formats npy,parquet,csv,bag] [--repeat 3]
        [--n 150000000] [--parquet-n 30000000] [--csv-n 10000000] [--bag-n 1000000]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

CHILD = r"""
import json, sys, time, warnings
import numpy as np
warnings.simplefilter("ignore")
path, fmt, mode = sys.argv[1], sys.argv[2], sys.argv[3]
import imunoise
from imunoise.io.chunks import chunk_source
from imunoise.stream import npy_source
def rss(field):
    for line in open("/proc/self/status"):
        if line.startswith(field):
            return int(line.split()[1]) * 1024
base = rss("VmRSS:")
t0 = time.perf_counter()
if fmt == "npy":
    taus = [2.0 ** k / 100.0 for k in range(26)]
    if mode == "memory":
        r = imunoise.allan(np.load(path), 100.0, taus=taus)
    else:
        r = imunoise.allan_stream(npy_source(path), 100.0, taus=taus, max_memory=560e6)
    rows = r.n[0] + 1
elif mode in ("read", "pass"):
    units = {"gyro_units": "rad/s", "accel_units": "m/s^2", "time_unit": "s"}
    if mode == "read":
        rows = len(imunoise.read(path, **units))
    else:
        rows = sum(v.shape[0] for _, v in chunk_source(path, rows=1 << 18, **units).timed())
    r = None
else:
    units = {"parquet": {"gyro_units": "rad/s"},
             "csv": {"gyro_units": "rad/s", "accel_units": "m/s^2", "time_unit": "s"}}
    if mode == "memory":
        rec = imunoise.read(path, **units.get(fmt, {}))
        rec.require_uniform("Allan analysis")
        r = imunoise.allan(rec.values, rec.rate, taus="octave")[0]
        rows = len(rec)
    else:
        src = chunk_source(path, rows=1 << 18, **units.get(fmt, {}))
        r = imunoise.allan_stream(src, taus="octave")[0]
        rows = r.n[0] + 1
dt = time.perf_counter() - t0
print(json.dumps({"time": dt, "extra": rss("VmHWM:") - base, "rows": int(rows),
                  "adev": [] if r is None else list(r.adev),
                  "tau": [] if r is None else list(r.tau)}))
"""


def run(path: Path, fmt: str, mode: str, repeat: int) -> dict:
    """The best of ``repeat`` runs (fastest; its peak memory with it)."""
    best = None
    for _ in range(repeat):
        out = subprocess.run(
            [sys.executable, "-c", CHILD, str(path), fmt, mode],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        r = json.loads(out)
        if best is None or r["time"] < best["time"]:
            best = r
    assert best is not None
    return best


def write_npy(path: Path, n: int) -> None:
    import imunoise

    out = np.lib.format.open_memmap(path, mode="w+", dtype=np.float64, shape=(n,))
    step = 10_000_000
    for i in range(0, n, step):
        k = min(step, n - i)
        out[i : i + k] = imunoise.simulate(k / 100.0, 100.0, arw=1e-3, bias=0.5, seed=i)
    out.flush()
    del out


def write_parquet(path: Path, n: int) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    import imunoise

    step = 1_000_000
    schema = pa.schema(
        [("time", pa.timestamp("ns"))] + [(f"gyro_{a}", pa.float64()) for a in "xyz"]
    )
    with pq.ParquetWriter(path, schema) as w:
        for i in range(0, n, step):
            k = min(step, n - i)
            g = imunoise.simulate(k / 100.0, 100.0, arw=1e-3, channels=3, seed=i)
            t = pa.array((np.arange(i, i + k) * 10_000_000).astype(np.int64), pa.timestamp("ns"))
            w.write_table(
                pa.table([t, *(g[:, j] for j in range(3))], schema=schema), row_group_size=step
            )


def write_bag(path: Path, n: int) -> None:
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    import imunoise

    ts = get_typestore(Stores.ROS1_NOETIC)
    T = ts.types
    Imu, Header, Time = (
        T[k] for k in ("sensor_msgs/msg/Imu", "std_msgs/msg/Header", "builtin_interfaces/msg/Time")
    )
    V3, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    g = imunoise.simulate(n / 100.0, 100.0, arw=1e-3, channels=6, seed=1)
    cov = np.zeros(9)
    t0 = 1_600_000_000 * 10**9
    with Writer(path) as w:
        c = w.add_connection("/imu", Imu.__msgtype__, typestore=ts)
        for k in range(n):
            ns = t0 + k * 10_000_000
            m = Imu(
                Header(k, Time(ns // 10**9, ns % 10**9), "imu"),
                Q(0.0, 0.0, 0.0, 1.0),
                cov,
                V3(*g[k, :3]),
                cov,
                V3(g[k, 3], g[k, 4], 9.81 + g[k, 5]),
                cov,
            )
            w.write(c, ns, ts.serialize_ros1(m, Imu.__msgtype__))


def write_csv(path: Path, n: int) -> None:
    sys.path.insert(0, str(Path(__file__).parent))
    from read import make_csv  # the same file as benchmarks/read.py's

    make_csv(path, n)


WRITERS = {"npy": write_npy, "parquet": write_parquet, "csv": write_csv, "bag": write_bag}
NAMES = {"npy": "long.npy", "parquet": "long.parquet", "csv": "long.csv", "bag": "long.bag"}


def report(label: str, rows: int, mem: dict, st: dict, names: tuple[str, str]) -> None:
    for name, r in zip(names, (mem, st), strict=True):
        print(
            f"  {name:10} {r['time']:8.2f} s  {rows / r['time'] / 1e6:8.2f} Mrows/s  "
            f"extra peak memory {r['extra'] / 1e6:7.0f} MB"
        )
    print(
        f"  {label}: streaming throughput / in-memory: {mem['time'] / st['time']:.2f}; "
        f"memory {st['extra'] / mem['extra']:.2f} of in-memory"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--formats", default="npy,parquet,csv,bag")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--n", type=int, default=150_000_000)
    ap.add_argument("--parquet-n", type=int, default=30_000_000)
    ap.add_argument("--csv-n", type=int, default=10_000_000)
    ap.add_argument("--bag-n", type=int, default=1_000_000)
    args = ap.parse_args()
    sizes = {"npy": args.n, "parquet": args.parquet_n, "csv": args.csv_n, "bag": args.bag_n}
    for fmt in args.formats.split(","):
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / NAMES[fmt]
            WRITERS[fmt](path, sizes[fmt])
            if fmt == "csv":
                read = run(path, fmt, "read", args.repeat)
                one = run(path, fmt, "pass", args.repeat)
                print(f"[csv] {read['rows']:.3g} rows ({path.stat().st_size / 1e9:.2f} GB of text)")
                report("read", read["rows"], read, one, ("read()", "one pass"))
            mem = run(path, fmt, "memory", args.repeat)
            st = run(path, fmt, "stream", args.repeat)
            disk = path.stat().st_size
        rows = mem["rows"]
        agree = max(abs(a / b - 1) for a, b in zip(st["adev"], mem["adev"], strict=True))
        print(
            f"[{fmt}] {rows:.3g} rows ({disk / 1e9:.2f} GB on disk), {len(st['tau'])} octave "
            f"taus up to {st['tau'][-1]:g} s; max relative difference {agree:.1e}; "
            f"best of {args.repeat}"
        )
        report("analysis", rows, mem, st, ("in memory", "streaming"))


if __name__ == "__main__":
    main()
