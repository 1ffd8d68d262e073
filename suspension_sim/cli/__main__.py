"""``python -m suspension_sim.cli``: the ``suspension-sim`` command."""
from .._entry import program

program()
