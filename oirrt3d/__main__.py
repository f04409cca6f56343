"""``python -m oirrt3d``: the command line."""

import sys

from oirrt3d.cli import main

sys.exit(main())
