"""``python -m closeranks``: the ``closeranks`` command."""

import sys

from .cli import main

sys.exit(main())
