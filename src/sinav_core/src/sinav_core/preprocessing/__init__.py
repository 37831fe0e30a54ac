"""Pre-processing (thesis §4.2.2; docs/design.md): costmap grid -> occupied cells -> clusters ->
closest point per cluster -> RL state."""

from sinav_core.preprocessing.clusters import Cluster, ClusterParams, PreprocessingError, find_clusters
from sinav_core.preprocessing.state import (L_MAX, N_CLUSTERS, StateParams, build_sector_state, build_state,
                                            check_state_size, rl_state, sector_ranges)

__all__ = ["Cluster", "ClusterParams", "L_MAX", "N_CLUSTERS", "PreprocessingError", "StateParams",
           "build_sector_state", "build_state", "check_state_size", "find_clusters", "rl_state", "sector_ranges"]
