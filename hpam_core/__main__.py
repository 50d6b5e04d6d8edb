"""``python -m hpam_core``: the ``hpam`` command line."""

import sys

from .cli import main

sys.exit(main())
