"""Reading analyze.py's log: imunoise.read against pandas.read_csv, and where read()'s time goes.

The file is the one benchmarks/analyze.py analyses: 1e6 rows of
``t,gx,gy,gz,ax,ay,az`` (100 Hz, SI, ``np.savetxt(fmt="%.9g")``, a units
row under the header), about 96 MB, written once to /tmp and reused. Both
readers are timed in this process, best of several runs, and the ratio
printed; ``--split`` adds the parts of read(): the core's parse of the text
(``_core.parse_text``, on all cores) and the Recording built from the parsed
block (``_common.build``: units, time column, rate and timing report).
Figures are for this machine; the ratio is what to compare. Not a test.

    python benchmarks/read_small.py [--runs 7] [--split]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7, help="runs per reader, best kept")
    ap.add_argument("--split", action="store_true", help="time the parts of read() too")
    ap.add_argument("--file", type=Path, default=Path(tempfile.gettempdir()) / "read_imu.csv")
    args = ap.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import analyze
    from read import best as best_of

    def best(fn: Callable[[], object], runs: int) -> float:
        return best_of(fn, runs)[0]

    if not args.file.exists():
        analyze.make_log(args.file)
    mb = args.file.stat().st_size / 1e6

    import pandas as pd

    import imunoise
    from imunoise import _core
    from imunoise.io import _common, text

    path = args.file
    rec = imunoise.read(path)
    # Untimed, the check: pandas with strtod's rounding ("round_trip").
    df = pd.read_csv(path, skiprows=[1], float_precision="round_trip")
    ours = np.column_stack([rec.time, rec.values])
    same = ours.tobytes() == df.to_numpy(np.float64).tobytes()
    t_ours = best(lambda: imunoise.read(path), args.runs)
    t_pandas = best(lambda: pd.read_csv(path, skiprows=[1]), args.runs)
    load = os.getloadavg()[0]
    print(f"{path}: {len(rec)} rows x 7 columns, {mb:.0f} MB; best of {args.runs}, load {load:.2f}")
    print(f"  {'imunoise.read':<26} {1e3 * t_ours:8.1f} ms   {mb / t_ours:7.0f} MB/s")
    print(f"  {'pandas.read_csv':<26} {1e3 * t_pandas:8.1f} ms   {mb / t_pandas:7.0f} MB/s")
    print(
        f"  imunoise.read vs pandas.read_csv: {t_pandas / t_ours:.2f}x faster; "
        f"bit for bit as strtod: {same}"
    )
    if args.split:
        layout = text.sniff(path)
        data = np.memmap(path, dtype=np.uint8, mode="r")[layout["offset"] :]
        k = layout["ncols"]
        t_parse = best(
            lambda: _core.parse_text(data, k, ord(","), first_line=layout["skip"] + 1),
            args.runs,
        )
        tables = iter([text.read_table(path) for _ in range(args.runs)])
        t_build = best(lambda: _common.build(next(tables)), args.runs)
        print(f"  {'  of it: _core.parse_text':<26} {1e3 * t_parse:8.1f} ms")
        print(f"  {'         _common.build':<26} {1e3 * t_build:8.1f} ms")


if __name__ == "__main__":
    main()
