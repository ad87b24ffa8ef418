"""``python -m macmarl.reproduction``: the same command as ``macmarl-reproduce``."""

import sys

from macmarl.reproduction.cli import main

sys.exit(main())
