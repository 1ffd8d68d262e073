"""``python -m suspension_sim``: the ``suspension-sim`` command."""
import sys

from .cli import main

sys.exit(main())
