"""``python -m snakeplan.cli``: the same as the ``snakeplan`` command."""

import sys

from . import main

sys.exit(main())
