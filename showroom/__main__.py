"""``python -m showroom``: the command line (:mod:`showroom.app.cli`), as the ``showroom`` script."""

import sys

from showroom.app.cli import main

sys.exit(main())
