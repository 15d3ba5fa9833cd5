"""Shared fixtures: where the third-party reference data live.

The data are read from ``../shared/data`` beside the repository (never
copied in); tests that need them skip, saying so, where they are absent.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

# Property tests draw their examples deterministically: CI runs the same
# examples every time, so a run cannot fail by the luck of the draw.
settings.register_profile("imunoise", derandomize=True, deadline=None)
settings.load_profile("imunoise")

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
ALLAN_REF = SHARED / "allan_reference"


def need(path: Path) -> Path:
    """``path``, or skip the test with the reason."""
    if not path.exists():
        pytest.skip(f"reference data absent: {path} (the shared data folder beside the repo)")
    return path


def stable32(path: Path) -> np.ndarray:
    """Rows (AF, tau, n, alpha, min, sigma, max) of a Stable32 result file."""
    rows = [
        [float(v) for v in line.split()]
        for line in need(path).read_text().splitlines()
        if line.strip() and not line.lstrip().startswith("#")
    ]
    return np.array(rows)


def column(path: Path) -> np.ndarray:
    """A one-column numeric file with '#' comments."""
    return np.loadtxt(need(path), comments="#")


@pytest.fixture
def phase_dat() -> np.ndarray:
    return column(ALLAN_REF / "allantools" / "phasedat" / "PHASE.DAT")
