"""``python -m hmc run|master`` (see :mod:`hmc.cli`)."""

import sys

from .cli import main

sys.exit(main())
