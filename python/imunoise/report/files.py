"""Writing output files atomically: a reader never sees half a file."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from imunoise.errors import InvalidParameterError

__all__ = ["write_json", "write_text"]


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder.

    The file appears whole or not at all: the data go to a temporary file
    beside the target, are flushed to disk, and the temporary file is renamed
    over the target (atomic on POSIX and Windows).
    """
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise InvalidParameterError(
            f"cannot write {target}: a part of {target.parent} is a file, not a folder; "
            "give another output path"
        ) from None
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        Path(tmp).replace(target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as indented JSON (NaN is refused: use None), atomically."""
    return write_text(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")
