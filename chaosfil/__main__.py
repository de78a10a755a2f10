"""``python -m chaosfil`` runs the command line."""

import sys

from chaosfil.cli import main

sys.exit(main())
