import sys

from oirrt3d.cli import main

sys.exit(main())
