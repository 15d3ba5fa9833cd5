"""``python -m imunoise``: the same as the ``imunoise`` console script."""

import sys

from imunoise.cli import main

sys.exit(main())
