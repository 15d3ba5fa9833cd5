"""Argument types for output paths, checked when the command line is read.

A folder given to ``--out`` that is an existing file (or a file path that
is an existing folder) is refused before any work is done, with a message
that says what to give instead, rather than after the analysis by the
system's ``File exists``.

>>> out_dir("results").name
'results'
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["out_dir", "out_file"]


def out_dir(text: str) -> Path:
    """``--out DIR``: a folder that exists or can be made (not an existing file)."""
    p = Path(text)
    if p.exists() and not p.is_dir():
        raise argparse.ArgumentTypeError(f"{p} is a file, not a folder; give a folder path")
    for parent in p.parents:
        if parent.exists() and not parent.is_dir():
            raise argparse.ArgumentTypeError(
                f"{parent} is a file, so {p} cannot be a folder; give another path"
            )
    return p


def out_file(text: str) -> Path:
    """``--out FILE``: a file path (not an existing folder), in a folder that can be made."""
    p = Path(text)
    if p.is_dir():
        raise argparse.ArgumentTypeError(f"{p} is a folder; give a file path in it")
    out_dir(str(p.parent))
    return p
