"""``python -m clare ...``: the same as the ``clare`` command."""

import sys

from clare.cli import main

sys.exit(main())
