"""``python -m mesc``: the ``mesc`` command."""

import sys

from .cli import main

sys.exit(main())
