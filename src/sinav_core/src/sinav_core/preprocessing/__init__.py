"""Pre-processing (DESIGN.md §6, thesis §4.2.2): costmap -> occupied cells -> clusters -> closest
point per cluster -> RL state."""

from sinav_core.preprocessing.clusters import Cluster, ClusterParams, find_clusters
from sinav_core.preprocessing.grid import PreprocessingError, ProbabilityGrid
from sinav_core.preprocessing.state import L_MAX, N_CLUSTERS, build_state

__all__ = ["Cluster", "ClusterParams", "L_MAX", "N_CLUSTERS", "PreprocessingError", "ProbabilityGrid",
           "build_state", "find_clusters"]
