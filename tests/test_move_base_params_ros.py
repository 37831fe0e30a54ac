"""Navigation parameters on a real parameter server, where move_base keeps them: the costmaps' under
/move_base/local_costmap and /move_base/global_costmap (over their defaults), the planner's in
move_base's own namespace (over a profile), typed, with errors naming namespace and parameter."""

from __future__ import annotations

import pytest

from sinav_core.costmap import CostmapParams, global_costmap_params
from sinav_core.params import ParamsError
from sinav_core.planner import SUBGOAL_NAV, NavParams

pytestmark = pytest.mark.ros


def test_costmap_and_planner_parameters_come_from_move_bases_namespaces(rospy_node):
    rospy = rospy_node
    from sinav_core.ros.params import params_at

    rospy.set_param("/params_test/move_base/local_costmap", {"inflation_radius": 0.6, "width_m": 6})
    rospy.set_param("/params_test/move_base/global_costmap/update_rate", 1.0)
    rospy.set_param("/params_test/move_base/recovery_behavior_enabled", True)
    rospy.set_param("/params_test/move_base/conservative_reset_dist", 2)
    try:
        local = params_at(CostmapParams, "/params_test/move_base/local_costmap")
        assert (local.inflation_radius, local.width_m, local.resolution) == (0.6, 6.0, 0.025)
        global_ = params_at(CostmapParams, "/params_test/move_base/global_costmap", global_costmap_params(local))
        assert (global_.update_rate, global_.width_m, global_.inflation_radius) == (1.0, 10.0, 0.6)
        nav = params_at(NavParams, "/params_test/move_base", SUBGOAL_NAV)
        assert (nav.recovery_behavior_enabled, nav.conservative_reset_dist) == (True, 2.0)
        assert (nav.xy_goal_tolerance, nav.global_planning) == (0.02, False)          # the profile's
        rospy.set_param("/params_test/move_base/local_costmap/resolution", "fine")
        with pytest.raises(ParamsError, match="/params_test/move_base/local_costmap parameters, field "
                                              "'resolution': expected a finite number, got 'fine'"):
            params_at(CostmapParams, "/params_test/move_base/local_costmap")
    finally:
        rospy.delete_param("/params_test")
