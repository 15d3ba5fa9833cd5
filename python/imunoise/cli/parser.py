"""The argument parser: one sub-command per module under ``imunoise.cli``."""

from __future__ import annotations

import argparse

from imunoise import __version__
from imunoise.cli import (
    allan_cmd,
    analyze_cmd,
    batch_cmd,
    compare_cmd,
    demo_cmd,
    denoise_cmd,
    info_cmd,
    model_cmd,
    paper_cmd,
    simulate_cmd,
)

__all__ = ["build_parser"]

COMMANDS = (
    analyze_cmd,
    allan_cmd,
    batch_cmd,
    compare_cmd,
    demo_cmd,
    denoise_cmd,
    info_cmd,
    model_cmd,
    paper_cmd,
    simulate_cmd,
)


def build_parser() -> argparse.ArgumentParser:
    """The ``imunoise`` parser with every command registered."""
    parser = argparse.ArgumentParser(
        prog="imunoise",
        description="Characterise and reduce MEMS gyro and accelerometer random errors.",
    )
    parser.add_argument("--version", action="version", version=f"imunoise {__version__}")
    sub = parser.add_subparsers(title="commands", metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(sub)
    return parser
