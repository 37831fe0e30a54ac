"""sinav_sim: a minimal ODE-based simulator of a TIAGo-class differential-drive base."""

__version__ = "0.1.0"
