"""``python -m sinav_core.cli``: run the command, then leave without the interpreter's teardown.

When main() returns, every command has written, flushed and closed what it makes (files, bags,
checkpoints, Ray, process pools). Processes that had simulated with pyode crashed (SIGSEGV) now
and then in the teardown under load, after all their work was done (docs/design.md "Simulator"):
os._exit skips it, once stdout, stderr and logging are flushed. An error still exits normally."""

import logging
import os
import sys

from sinav_core.cli import main

code = main()
logging.shutdown()
sys.stdout.flush()
sys.stderr.flush()
os._exit(code if isinstance(code, int) else 0)
