"""Many logs at once: one ``analyze`` task per log on Dask's distributed scheduler.

:func:`expand` turns the command line's files and globs into a sorted list
of logs; :func:`connect` gives a :class:`distributed.Client`, to a
``LocalCluster`` (one single-threaded worker process per core) or to the
user's scheduler, so both run the same code; :func:`run_batch` submits
:func:`analyze_task` once per log and collects one row per log, whatever
happens to it; :func:`write_summary` writes the fleet summary.

Each log gets its own folder under the output folder, ``<stem>-<8 hex>``
(the hex from the log's absolute path, so two ``imu.csv`` from different
folders do not collide), holding ``analysis.json`` (the document of
``imunoise analyze --json``), ``report/`` (the report of ``imunoise analyze
--out``) and ``batch.json``, written last: the content hash (SHA-256) of
the log, the options, the imunoise version and the log's summary row. A
re-run skips a log whose ``batch.json`` has the same key (hash of the three)
and redoes any other, so a killed batch resumes where it stopped and a
changed log or option is redone.

Failures never stop the batch and are never lost: a log that cannot be read
or analysed (an :class:`~imunoise.errors.ImunoiseError` or ``OSError``,
which would fail again) becomes a ``failed`` row with its message at once;
any other exception is retried ``retries`` times by Dask; a worker that dies
while analysing a log (out of memory, a crash) has the task moved to another
worker, and after ``retries`` such deaths the row is ``failed`` with that
reason.

Workers must see the logs and the output folder at the same paths as the
client (one machine, or a shared file system).

>>> from imunoise.batch import log_folder
>>> log_folder("/data/unit07/imu.csv") != log_folder("/data/unit08/imu.csv")
True
>>> log_folder("/data/unit07/imu.csv")[:4]
'imu-'
"""

from __future__ import annotations

import contextlib
import csv
import glob
import hashlib
import io
import json
import logging
import os
import threading
import uuid
import warnings
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import CancelledError
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from imunoise import __version__
from imunoise.errors import ImunoiseError, InputError, SchedulerError
from imunoise.file_analysis import AnalyzeOptions, analyze_file
from imunoise.report.files import write_json, write_text

__all__ = [
    "TERMS",
    "BatchResult",
    "SchedulerError",
    "analyze_task",
    "connect",
    "expand",
    "file_sha256",
    "log_folder",
    "run_batch",
    "summary_table",
    "write_summary",
]

#: The noise terms of the fleet summary: white noise, bias instability, random walk.
TERMS = ("N", "B", "K")

#: The file in a log's folder that marks its result complete and says for what.
MARKER = "batch.json"

# pyplot is not thread-safe: one report at a time per worker process.
_PLOT_LOCK = threading.Lock()


@dataclass(frozen=True)
class BatchResult:
    """One row per log, in the order of the files; JSON-ready rows (see :func:`analyze_task`)."""

    rows: tuple[dict[str, Any], ...]
    options: AnalyzeOptions

    @property
    def failed(self) -> int:
        """How many logs failed."""
        return sum(r["status"] != "ok" for r in self.rows)

    @property
    def reused(self) -> int:
        """How many logs were skipped because their stored result was current."""
        return sum(bool(r.get("reused")) for r in self.rows)

    def to_dict(self) -> dict[str, Any]:
        """The ``summary.json`` document."""
        return {
            "imunoise_version": __version__,
            "options": self.options.to_dict(),
            "counts": {
                "logs": len(self.rows),
                "ok": len(self.rows) - self.failed,
                "failed": self.failed,
                "reused": self.reused,
            },
            "terms": list(TERMS),
            "logs": list(self.rows),
        }


def expand(patterns: Sequence[str], *, exclude: str | os.PathLike[str] | None = None) -> list[Path]:
    """The logs named by ``patterns`` (paths or globs; ``**`` recurses), sorted, each once.

    Files a glob finds under the folder ``exclude`` (the batch's output, whose
    ``summary.csv`` a ``**/*.csv`` would find) are left out.

    Raises
    ------
    InputError
        A glob matches no file, or a path names no file.

    """
    found: dict[Path, None] = {}
    skip = Path(exclude).resolve() if exclude is not None else None
    for pat in patterns:
        if glob.has_magic(pat):
            names = sorted(glob.glob(pat, recursive=True))  # noqa: PTH207 (absolute patterns)
            hits = [Path(p) for p in names if Path(p).is_file()]
            if skip is not None:
                hits = [h for h in hits if not h.resolve().is_relative_to(skip)]
            if not hits:
                raise InputError(f"{pat}: the pattern matches no file; check the path and quoting")
        else:
            hits = [Path(pat)]
            if not hits[0].is_file():
                what = "is a folder (give a glob such as DIR/*.csv)" if hits[0].is_dir() else ""
                raise InputError(f"{pat}: {what or 'no such file'}")
        for h in hits:
            found.setdefault(h.resolve(), None)
    if not found:
        raise InputError("no log given: name the files or globs to analyse")
    return sorted(found)


def log_folder(path: str | os.PathLike[str]) -> str:
    """The name of the folder of the log at ``path``: its stem and 8 hex of its absolute path."""
    p = Path(path).absolute()
    tag = hashlib.sha256(str(p).encode()).hexdigest()[:8]
    return f"{p.stem}-{tag}"


def file_sha256(path: str | os.PathLike[str]) -> str:
    """The SHA-256 of the file's content, read in chunks (hex)."""
    with Path(path).open("rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def _key(sha256: str, options: AnalyzeOptions) -> str:
    """What a stored result must match to be current: content, options, version."""
    doc = {"sha256": sha256, "options": options.to_dict(), "imunoise_version": __version__}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def _row(path: str, folder: str, **kw: Any) -> dict[str, Any]:
    """A summary row with every field (None where unknown)."""
    row: dict[str, Any] = {
        "file": path,
        "folder": folder,
        "status": "failed",
        "error": None,
        "reused": False,
        "sha256": None,
        "format": None,
        "samples": None,
        "rate_hz": None,
        "duration_s": None,
        "warnings": [],
        "channels": {},
    }
    row.update(kw)
    return row


def _current(folder: Path, key: str) -> dict[str, Any] | None:
    """The stored row of a log whose result is complete and current, else None."""
    try:
        doc = json.loads((folder / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("key") != key:
        return None
    if not (folder / "analysis.json").is_file():
        return None
    row = doc.get("row")
    return row if isinstance(row, dict) else None


def analyze_task(path: str, out: str, options: AnalyzeOptions) -> dict[str, Any]:
    """Analyse one log into ``out/<log_folder(path)>`` and return its summary row.

    Runs on a worker. The row has ``file``, ``folder`` (relative to
    ``out``), ``status`` (``"ok"`` or ``"failed"``), ``error`` (the message,
    or None), ``reused`` (the stored result was current), ``sha256``,
    ``format``, ``samples``, ``rate_hz``, ``duration_s``, ``warnings`` (the
    reader's guesses and the analysis's notes) and ``channels``: per
    channel its ``sensor``, ``unit`` and, for each of :data:`TERMS`, the
    term's ``name``, ``value``, ``ci`` ([low, high]), ``unit`` and ``reason`` (why it
    is None), in the units of ``analysis.json`` (deg/sqrt(h), deg/h, ...).

    A log that cannot be read or analysed gives a ``failed`` row; other
    exceptions propagate (Dask retries them).
    """
    folder = log_folder(path)
    where = Path(out) / folder
    try:
        sha = file_sha256(path)
    except OSError as e:
        return _row(path, folder, error=f"cannot read it: {e}")
    key = _key(sha, options)
    stored = _current(where, key)
    if stored is not None:
        return {**stored, "reused": True}
    (where / MARKER).unlink(missing_ok=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            analysis = analyze_file(path, options)
        except (ImunoiseError, OSError) as e:
            seen = [str(w.message) for w in caught]
            return _row(path, folder, sha256=sha, error=str(e), warnings=seen)
    doc = analysis.to_dict()
    write_json(where / "analysis.json", doc)
    # Imported here: a worker loads matplotlib only once it has a result to plot.
    from imunoise.report.analysis_report import write_report  # noqa: PLC0415

    with _PLOT_LOCK:
        write_report(analysis, where / "report", options.settings())
    timing = doc["input"].get("timing", {})
    row = _row(
        path,
        folder,
        status="ok",
        sha256=sha,
        format=doc["input"].get("format"),
        samples=doc["input"].get("samples"),
        rate_hz=analysis.rate,
        duration_s=timing.get("duration_s"),
        warnings=[str(w.message) for w in caught] + list(analysis.notes),
        channels={
            name: {
                "sensor": c["sensor"],
                "unit": c["unit"],
                "terms": {
                    t: {k: c["terms"][t][k] for k in ("name", "value", "ci", "unit", "reason")}
                    for t in TERMS
                },
            }
            for name, c in doc["channels"].items()
        },
    )
    write_json(
        where / MARKER,
        {
            "key": key,
            "sha256": sha,
            "options": options.to_dict(),
            "imunoise_version": __version__,
            "row": row,
        },
    )
    return row


@contextlib.contextmanager
def connect(
    scheduler: str | None = None,
    *,
    workers: int | None = None,
    processes: bool = True,
    retries: int = 2,
    timeout: float = 5.0,
) -> Iterator[Any]:
    """A :class:`distributed.Client`: to ``scheduler``, or to a new ``LocalCluster``.

    The local cluster has ``workers`` single-threaded workers (default: one
    per core), in processes unless ``processes`` is False, and moves a task
    whose worker died to another worker up to ``retries`` times.

    Raises
    ------
    SchedulerError
        The scheduler does not answer within ``timeout`` seconds, its address
        is malformed, or the local cluster does not start.

    """
    import dask  # noqa: PLC0415 (loaded only by batches)
    from distributed import Client, LocalCluster  # noqa: PLC0415

    if scheduler is not None:
        if workers is not None:
            raise InputError(
                "--workers sets the size of the local cluster; with --scheduler the "
                "cluster's own workers run the tasks: drop one of them"
            )
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, ValueError, TypeError) as e:
            raise SchedulerError(
                f"cannot reach the Dask scheduler at {scheduler}: {e}. Check the address "
                "(tcp://HOST:8786) and that `dask scheduler` runs there and its port is open"
            ) from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise InputError(f"--workers {n}: give at least 1")
    # One task at a time per worker (saturation 1): a worker that dies takes
    # only the task it was running with it, not queued ones.
    config = {
        "distributed.scheduler.allowed-failures": retries,
        "distributed.scheduler.worker-saturation": 1.0,
    }
    with dask.config.set(config):
        try:
            cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=processes,
                dashboard_address=None,
                silence_logs=logging.CRITICAL,
            )
        except (OSError, RuntimeError) as e:
            raise SchedulerError(f"cannot start a local Dask cluster of {n} workers: {e}") from e
    try:
        client = Client(cluster, timeout=timeout)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def _failure(exc: BaseException | None, retries: int) -> str:
    """The reason a task ended without a row."""
    from distributed import KilledWorker  # noqa: PLC0415

    if isinstance(exc, KilledWorker):
        return (
            f"the worker analysing it died each time it was tried ({retries + 1} times): out "
            "of memory or a crash; see the worker logs, or analyse it alone with "
            "`imunoise analyze`"
        )
    if isinstance(exc, CancelledError) or exc is None:
        return "the task was lost (the scheduler cancelled it or the connection dropped)"
    return f"{type(exc).__name__}: {exc} (tried {retries + 1} times)"


def run_batch(
    client: Any,
    files: Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str],
    options: AnalyzeOptions,
    *,
    retries: int = 2,
    task: Callable[[str, str, AnalyzeOptions], dict[str, Any]] = analyze_task,
    on_done: Callable[[dict[str, Any], int, int], None] | None = None,
) -> BatchResult:
    """Analyse every log of ``files`` into ``out`` on ``client``'s cluster; one row per log.

    Parameters
    ----------
    client : distributed.Client
        From :func:`connect`.
    files : sequence of paths
        The logs (see :func:`expand`).
    out : path
        The output folder (the workers write each log's folder in it).
    options : AnalyzeOptions
        How to read and analyse every log.
    retries : int
        How many times an unexpected exception is retried.
    task : callable
        ``task(path, out, options) -> row`` (default :func:`analyze_task`).
    on_done : callable, optional
        Called as ``on_done(row, done, total)`` as each log completes.

    """
    from distributed import as_completed  # noqa: PLC0415

    out_dir = Path(out).absolute()
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [str(Path(f).absolute()) for f in files]
    run = uuid.uuid4().hex[:8]
    futures = {
        client.submit(
            task,
            p,
            str(out_dir),
            options,
            key=f"imunoise-analyze-{log_folder(p)}-{run}",
            retries=retries,
            pure=False,
        ): i
        for i, p in enumerate(paths)
    }
    rows: list[dict[str, Any] | None] = [None] * len(paths)
    for done, fut in enumerate(as_completed(futures), start=1):
        i = futures[fut]
        if fut.status == "finished":
            rows[i] = fut.result()
        else:
            try:
                exc = fut.exception()
            except CancelledError as e:
                exc = e
            rows[i] = _row(paths[i], log_folder(paths[i]), error=_failure(exc, retries))
        fut.release()
        if on_done is not None:
            on_done(rows[i] or {}, done, len(paths))
    return BatchResult(rows=tuple(r for r in rows if r is not None), options=options)


def _columns(rows: Sequence[dict[str, Any]]) -> list[tuple[str, str, str]]:
    """(channel, term, unit) of every value column, in order of first appearance."""
    seen: dict[tuple[str, str, str], None] = {}
    for r in rows:
        for name, c in r["channels"].items():
            for t in TERMS:
                seen.setdefault((name, t, c["terms"][t]["unit"]), None)
    return list(seen)


def summary_table(result: BatchResult) -> list[list[Any]]:
    """The rows of ``summary.csv``, header first: each term's value, low and high, unit in [].

    A term not resolved in a log (or a failed log) leaves its cells empty;
    ``summary.json`` says why.
    """
    cols = _columns(result.rows)
    head = ["file", "folder", "status", "error", "reused", "sha256", "format", "samples"]
    head += ["rate [Hz]", "duration [s]", "warnings"]
    for name, t, unit in cols:
        head += [f"{name} {t} [{unit}]", f"{name} {t} low [{unit}]", f"{name} {t} high [{unit}]"]
    table: list[list[Any]] = [head]
    for r in result.rows:
        line: list[Any] = [r[k] for k in ("file", "folder", "status", "error", "reused")]
        line += [r[k] for k in ("sha256", "format", "samples", "rate_hz", "duration_s")]
        line.append("; ".join(r["warnings"]))
        for name, t, unit in cols:
            term = r["channels"].get(name, {}).get("terms", {}).get(t)
            if term is None or term["unit"] != unit or term["value"] is None:
                line += [None, None, None]
            else:
                ci = term["ci"] or [None, None]
                line += [term["value"], ci[0], ci[1]]
        table.append(line)
    return table


def write_summary(result: BatchResult, out: str | os.PathLike[str]) -> list[Path]:
    """Write ``summary.csv``, ``summary.json`` and the spread plots into ``out``; their paths."""
    from imunoise.report.fleet_plots import plot_spread  # noqa: PLC0415 (loads matplotlib)

    out_dir = Path(out)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    for line in summary_table(result):
        writer.writerow(["" if v is None else v for v in line])
    written = [write_text(out_dir / "summary.csv", buf.getvalue())]
    written.append(write_json(out_dir / "summary.json", result.to_dict()))
    written += plot_spread(result.rows, out_dir, terms=TERMS)
    return written
