"""``python -m codec``: the frame inspector (`codec.inspector`)."""

import sys

from codec.inspector import main

sys.exit(main())
