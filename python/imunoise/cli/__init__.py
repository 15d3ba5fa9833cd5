"""The ``imunoise`` command line.

Each command lives in its own module with an ``add_parser`` that registers
it and a ``run`` that does the work through the public API. Errors that are
the user's to fix (:class:`~imunoise.errors.ImunoiseError`, a missing file)
are printed as one ``error:`` line without a traceback, and the exit status
is 2; success is 0.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from imunoise.cli.parser import build_parser
from imunoise.errors import ImunoiseError

if TYPE_CHECKING:
    from collections.abc import Sequence

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "run"):
        parser.print_help()
        return 2
    try:
        status: int = args.run(args)
    except (ImunoiseError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
