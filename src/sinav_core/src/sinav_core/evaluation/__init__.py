"""Evaluation (thesis §5.3; docs/design.md): trial records, the GA/SA/APL/MD/AT metrics and the
weighted summary of Table 5.8."""

from sinav_core.evaluation.metrics import (DYNAMIC_WEIGHT, STATIC_WEIGHT, TrialRecord, WorldMetrics, paired,
                                           sign_test, weighted_summary, wilson_interval, world_metrics)

__all__ = ["DYNAMIC_WEIGHT", "STATIC_WEIGHT", "TrialRecord", "WorldMetrics", "paired", "sign_test", "weighted_summary",
           "wilson_interval", "world_metrics"]
