import sys

from sinav_core.cli import main

sys.exit(main())
