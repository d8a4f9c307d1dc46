"""``python -m psmc_cosim.cli``: the ``psmc`` command."""
import sys

from . import main

sys.exit(main())
