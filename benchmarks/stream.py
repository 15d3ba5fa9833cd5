"""Streaming Allan deviation of a long .npy log: memory and throughput.

Writes a 1.5e8-sample single-channel float64 log (1.2 GB) to /tmp, then in
separate processes: the in-memory path (np.load + imunoise.allan) and the
streaming path (imunoise.allan_stream over npy_source, two passes of plain
reads). Overlapping ADEV at octave taus with intervals, both limited to the
taus the streaming window allows (m <= 2^25 with max_memory = 560 MB).
Prints time, throughput and extra peak memory (VmHWM minus the resident
set before the work) of each, and the ratios. Not a test.

    python benchmarks/stream.py [--n 150000000]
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
path, mode = sys.argv[1], sys.argv[2]
import imunoise
from imunoise.stream import npy_source
def rss(field):
    for line in open("/proc/self/status"):
        if line.startswith(field):
            return int(line.split()[1]) * 1024
taus = [2.0 ** k / 100.0 for k in range(26)]
base = rss("VmRSS:")
t0 = time.perf_counter()
if mode == "memory":
    y = np.load(path)
    r = imunoise.allan(y, 100.0, taus=taus)
else:
    r = imunoise.allan_stream(npy_source(path), 100.0, taus=taus, max_memory=560e6)
dt = time.perf_counter() - t0
print(json.dumps({"time": dt, "extra": rss("VmHWM:") - base, "adev": list(r.adev),
                  "tau": list(r.tau)}))
"""


def run(path: Path, mode: str) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(path), mode], capture_output=True, text=True, check=True
    ).stdout
    return json.loads(out)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=150_000_000)
    args = ap.parse_args()
    import imunoise

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "long.npy"
        out = np.lib.format.open_memmap(path, mode="w+", dtype=np.float64, shape=(args.n,))
        step = 10_000_000
        for i in range(0, args.n, step):
            k = min(step, args.n - i)
            out[i : i + k] = imunoise.simulate(k / 100.0, 100.0, arw=1e-3, bias=0.5, seed=i)
        out.flush()
        del out
        mem = run(path, "memory")
        st = run(path, "stream")
    agree = max(abs(a / b - 1) for a, b in zip(st["adev"], mem["adev"], strict=True))
    gb = args.n * 8 / 1e9
    print(
        f"{args.n:.3g} samples ({gb:.2f} GB), {len(st['tau'])} octave taus up to "
        f"{st['tau'][-1]:g} s; max relative difference {agree:.1e}"
    )
    for name, r in (("in memory (np.load + allan)", mem), ("streaming (allan_stream)", st)):
        print(
            f"{name:30} {r['time']:7.2f} s  {args.n / r['time'] / 1e6:7.1f} Msamples/s  "
            f"extra peak memory {r['extra'] / 1e6:7.0f} MB"
        )
    print(
        f"streaming throughput / in-memory: {mem['time'] / st['time']:.2f}; "
        f"memory {st['extra'] / mem['extra']:.2f} of in-memory"
    )


if __name__ == "__main__":
    main()
