"""``python -m server.cli`` is the ``showlab`` command."""

import sys

from server.cli import main

sys.exit(main())
