"""``python -m platoonopt`` runs the command line."""

import sys

from platoonopt.cli import main

sys.exit(main())
