"""``python -m sinav_core.cli``: the ``sinav`` command."""

import sys

from sinav_core.cli import main

sys.exit(main())
