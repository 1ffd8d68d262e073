"""suspension_sim: LMI-designed active suspensions, checked in MuJoCo physics."""
__version__ = "0.9.0"
