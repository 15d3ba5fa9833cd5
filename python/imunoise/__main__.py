"""``python -m imunoise``: the same as the ``imunoise`` console script."""

import sys

from imunoise.cli import main

# Guarded: the worker processes of ``imunoise batch``'s local cluster are
# spawned and import the main module again.
if __name__ == "__main__":
    sys.exit(main())
