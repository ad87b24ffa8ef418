"""Run the paper's experiments resumably and report them beside the paper's numbers.

The command line of :mod:`macmarl.reproduction`: its docstring (``--help``) has the results
layout, resume points, the checks a sweep makes before it starts, and examples.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))  # the checkout's code, installed or not

from macmarl.reproduction import main

if __name__ == "__main__":
    sys.exit(main())
