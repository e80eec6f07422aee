"""``python -m gddpg COMMAND ...``: the command line of :mod:`gddpg.cli`.

Imports of gddpg: cli.
"""

import sys

from gddpg.cli import main

sys.exit(main())
