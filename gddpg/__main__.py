import sys

from gddpg.cli import main

sys.exit(main())
