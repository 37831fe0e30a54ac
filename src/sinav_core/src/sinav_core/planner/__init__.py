"""Navigation: global planner (Dijkstra navigation function), a DWA-style local controller with
base_local_planner-style critics, and the move_base-like navigator that runs them."""

from sinav_core.planner.global_planner import GridGraph, Plan
from sinav_core.planner.moving import MovingObstacles
from sinav_core.planner.navigator import NavStatus, Navigator
from sinav_core.planner.params import LOCAL_NAV, NAV_PROFILES, SUBGOAL_NAV, NavParams

__all__ = ["LOCAL_NAV", "NAV_PROFILES", "SUBGOAL_NAV", "GridGraph", "MovingObstacles", "NavParams", "NavStatus", "Navigator", "Plan"]
