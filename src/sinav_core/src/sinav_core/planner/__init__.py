"""Navigation: global planner (Dijkstra navigation function) and a DWA-style local controller."""

from sinav_core.planner.global_planner import GridGraph, Plan
from sinav_core.planner.navigator import NavParams, NavStatus, Navigator

__all__ = ["GridGraph", "NavParams", "NavStatus", "Navigator", "Plan"]
