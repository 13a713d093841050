"""``python -m sim.cli``: the same as the ``heeltoe`` console script."""

import sys

from sim.cli.main import main

sys.exit(main())
