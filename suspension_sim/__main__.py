"""``python -m suspension_sim``: the ``suspension-sim`` command."""
from ._entry import program

program()
