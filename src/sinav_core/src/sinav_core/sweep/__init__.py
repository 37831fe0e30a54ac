"""Sweeps on Ray: the agent configs x seeds trained and evaluated as Ray trials (docs/sweeps.md)."""

from sinav_core.sweep.report import RLP_RULE, choose_rlp, write_results
from sinav_core.sweep.runner import run_sweep
from sinav_core.sweep.trial import SweepError, SweepSettings, SweepTrial, run_trial

__all__ = ["RLP_RULE", "SweepError", "SweepSettings", "SweepTrial", "choose_rlp", "run_sweep", "run_trial",
           "write_results"]
