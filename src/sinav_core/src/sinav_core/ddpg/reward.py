"""The artificial-potential-field reward (thesis eqs. 4.14-4.18).

    U_att = alpha * ||p_g - p_r||
    U_rep = beta * sum_i ( 1 / (k + l_i) - 1 / (k + l_max) )     over the clusters of the state
    beta  = delta                                  if ||p_g - p_r|| > d_infl
            delta / exp(4 (d_infl - ||p_g - p_r||))  otherwise,        d_infl = 0.75 l_max
    sh_t  = -U_att - U_rep
    r_t   = sh_t - sh_{t-1}   (+ the terminal reward on the last step)

Repulsion fades near the goal, so that a goal close to an obstacle stays attractive.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from sinav_core.preprocessing.state import L_MAX

__all__ = ["shaping"]


def shaping(goal_distance: float, cluster_distances: Sequence[float], attraction: float, repulsion: float,
            k: float = 0.8, l_max: float = L_MAX) -> float:
    """sh_t = -U_att - U_rep for the robot's distance to the goal and to each cluster (clipped to l_max)."""
    d_infl = 0.75 * l_max
    beta = repulsion if goal_distance > d_infl else repulsion / math.exp(4.0 * (d_infl - goal_distance))
    u_rep = beta * sum(1.0 / (k + min(l, l_max)) - 1.0 / (k + l_max) for l in cluster_distances)
    return -attraction * goal_distance - u_rep
