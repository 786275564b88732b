"""``python -m emberline``: the same as the ``emberline`` command."""

import sys

from emberline.cli import main

sys.exit(main())
