"""``python -m chromaseg.cli``."""

import sys

from . import main

sys.exit(main())
