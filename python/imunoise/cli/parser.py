"""The argument parser: one sub-command per module under ``imunoise.cli``.

``imunoise --help`` lists the commands from :data:`COMMANDS` alone; a
command's module (``imunoise.cli.<name>_cmd``, with its ``add_parser`` and
``run``), and the libraries it needs (matplotlib, scipy.stats, statsmodels,
dask), are imported only when that command is asked for. ``imunoise
analyze`` does not wait for the plotting stack of ``compare``.
"""

from __future__ import annotations

import argparse
import importlib

from imunoise import __version__

__all__ = ["COMMANDS", "build_parser", "summary"]

#: Each command's one-line help; its module is ``imunoise.cli.<name>_cmd``.
COMMANDS: dict[str, str] = {
    "analyze": "noise terms (ARW, bias instability, RRW, ...) of a static log, with intervals",
    "allan": "Allan deviation of a log (or of the built-in simulated gyro)",
    "batch": "analyse many logs on a Dask cluster; per-log results and a fleet summary",
    "compare": (
        "N and B of raw vs Kalman/particle/baseline outputs, with DC gains "
        "(the study's Table I, made fair)"
    ),
    "demo": "analyse the built-in gyro and reproduce the study (report in ./imunoise-demo)",
    "denoise": "filter each gyro/accel channel (Kalman, adaptive Kalman, particle) and write it",
    "info": "what an IMU log holds: channels, units, samples, rate, timing",
    "model": "preprocess, test and fit time-series models (AR/ARMA, state space) per channel",
    "paper": "the study's experiments: Table I beside ours, KF vs PF over Monte Carlo runs",
    "simulate": "write a synthetic static IMU log with known noise",
}


def summary(name: str) -> str:
    """The one-line help of command ``name`` (for its ``add_parser``)."""
    return COMMANDS[name]


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``imunoise`` parser, with ``command``'s arguments registered.

    Every command is listed; only ``command`` (``None``: none) gets its
    module imported and its arguments, which is all one run parses.
    """
    parser = argparse.ArgumentParser(
        prog="imunoise",
        description="Characterise and reduce MEMS gyro and accelerometer random errors.",
    )
    parser.add_argument("--version", action="version", version=f"imunoise {__version__}")
    sub = parser.add_subparsers(title="commands", metavar="COMMAND")
    for name, text in COMMANDS.items():
        if name == command:
            importlib.import_module(f"imunoise.cli.{name}_cmd").add_parser(sub)
        else:
            sub.add_parser(name, help=text)
    return parser
