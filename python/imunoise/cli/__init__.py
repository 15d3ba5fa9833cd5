"""The ``imunoise`` command line.

Each command lives in its own module with an ``add_parser`` that registers
it and a ``run`` that does the work through the public API; only the
module of the command asked for is imported (:mod:`imunoise.cli.parser`). Errors that are
the user's to fix (:class:`~imunoise.errors.ImunoiseError`, a missing file)
are printed as one ``error:`` line without a traceback, and the exit status
is 2; success is 0.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from imunoise.cli.parser import COMMANDS, build_parser
from imunoise.errors import ImunoiseError

if TYPE_CHECKING:
    from collections.abc import Sequence

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    # The sub-command is the first word (the only options before it are
    # --help and --version); only its module is loaded.
    parser = build_parser(argv[0] if argv and argv[0] in COMMANDS else None)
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
