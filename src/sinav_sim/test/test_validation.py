"""The message checks every node applies at its boundary (no roscore needed)."""

from __future__ import annotations

import math

import pytest
from geometry_msgs.msg import PoseStamped, Quaternion, Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import LaserScan, Range

from sinav_sim.robot import LaserParams
from sinav_sim.validation import (InvalidMessage, check_grid, check_odometry, check_range, check_scan, check_stamp,
                                  check_twist, goal_pose, normalised_quaternion, scan_beams)


def scan(beams: int | None = None, **fields) -> LaserScan:
    """The simulator's 667-beam scan; ``beams`` ranges instead of 667, fields overridden."""
    laser = LaserParams()
    msg = LaserScan(angle_min=laser.angle_min, angle_increment=laser.angle_increment,
                    angle_max=laser.angle_min + laser.angle_increment * (laser.beams - 1),
                    range_min=laser.range_min, range_max=laser.range_max)
    msg.ranges = [1.0] * (laser.beams if beams is None else beams)
    for name, value in fields.items():
        setattr(msg, name, value)
    return msg


def test_the_simulators_scan_passes_and_its_beam_count_comes_from_the_header():
    check_scan(scan())
    assert scan_beams(scan().angle_min, scan().angle_max, scan().angle_increment) == 667


@pytest.mark.parametrize("beams", [0, 100, 666, 668, 5000])
def test_a_scan_whose_length_does_not_match_its_angles_is_invalid(beams):
    with pytest.raises(InvalidMessage) as error:
        check_scan(scan(beams))
    assert error.value.field == "len(ranges)" and error.value.value == beams
    assert "667 beams" in str(error.value)


@pytest.mark.parametrize("field, value", [("angle_increment", math.nan), ("angle_increment", 0.0),
                                          ("angle_increment", -0.01), ("angle_min", math.inf),
                                          ("range_max", math.nan), ("range_min", -1.0)])
def test_scan_angle_and_range_fields_must_be_finite_and_ordered(field, value):
    with pytest.raises(InvalidMessage) as error:
        check_scan(scan(**{field: value}))
    assert error.value.field == field


def test_ranges_may_hold_inf_and_nan_readings():
    msg = scan()
    msg.ranges[0], msg.ranges[1] = math.inf, math.nan    # REP 117: no return / invalid reading
    check_scan(msg)


def test_range_needs_finite_cone_and_limits():
    good = Range(field_of_view=0.5, min_range=0.05, max_range=1.0, range=math.inf)
    check_range(good)
    for field, value in (("field_of_view", math.nan), ("field_of_view", 0.0), ("max_range", math.inf),
                         ("range", math.nan)):
        bad = Range(field_of_view=0.5, min_range=0.05, max_range=1.0, range=0.3)
        setattr(bad, field, value)
        with pytest.raises(InvalidMessage, match=field):
            check_range(bad)


def test_odometry_must_be_finite_with_a_unit_quaternion():
    msg = Odometry()
    msg.pose.pose.orientation.w = 1.0
    check_odometry(msg)
    msg.pose.pose.position.x = math.nan
    with pytest.raises(InvalidMessage, match=r"pose\.pose\.position\.x = nan"):
        check_odometry(msg)
    msg.pose.pose.position.x = 0.0
    msg.pose.pose.orientation.w = 0.0
    with pytest.raises(InvalidMessage, match="norm 0"):
        check_odometry(msg)
    msg.pose.pose.orientation.w = 1.0
    msg.twist.twist.angular.z = math.inf
    with pytest.raises(InvalidMessage, match=r"twist\.twist\.angular\.z"):
        check_odometry(msg)


def test_quaternions_near_unit_are_normalised_others_refused():
    x, y, z, w = normalised_quaternion(Quaternion(0, 0, 0.7071, 0.7071))
    assert math.isclose(math.hypot(z, w), 1.0) and math.isclose(z, w)
    for q in (Quaternion(0, 0, 0, 0), Quaternion(0, 0, 0, 2), Quaternion(0, 0, math.nan, 1)):
        with pytest.raises(InvalidMessage):
            normalised_quaternion(q)


def test_grid_length_resolution_and_origin_are_checked():
    msg = OccupancyGrid()
    msg.info.width, msg.info.height, msg.info.resolution = 10, 10, 0.025
    msg.info.origin.orientation.w = 1.0
    msg.data = [0] * 100
    check_grid(msg)
    msg.data = [0] * 99
    with pytest.raises(InvalidMessage, match=r"len\(data\) = 99"):
        check_grid(msg)
    msg.data, msg.info.resolution = [0] * 100, math.nan
    with pytest.raises(InvalidMessage, match="info.resolution"):
        check_grid(msg)
    msg.info.resolution, msg.info.origin.position.y = 0.025, math.inf
    with pytest.raises(InvalidMessage, match=r"info\.origin\.position\.y"):
        check_grid(msg)
    msg.info.width = msg.info.height = 0
    msg.data = []
    with pytest.raises(InvalidMessage, match="empty"):
        check_grid(msg)


def test_twist_must_be_finite():
    check_twist(Twist())
    bad = Twist()
    bad.linear.x = math.nan
    with pytest.raises(InvalidMessage, match=r"linear\.x"):
        check_twist(bad)


def goal(frame="map", x=1.0, y=2.0, q=(0.0, 0.0, 0.0, 1.0)) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y = x, y
    msg.pose.orientation = Quaternion(*q)
    return msg


def test_a_goal_is_taken_with_its_quaternion_normalised():
    x, y, q = goal_pose(goal(q=(0.0, 0.0, 0.7071, 0.7071)))
    assert (x, y) == (1.0, 2.0) and math.isclose(math.hypot(q[2], q[3]), 1.0)


@pytest.mark.parametrize("msg, field", [(goal(q=(0, 0, 0, 0)), "pose.orientation"),
                                        (goal(q=(0, 0, 1, 1)), "pose.orientation"),
                                        (goal(x=math.nan), "pose.position.x"),
                                        (goal(frame=""), "header.frame_id")])
def test_an_invalid_goal_names_the_field_and_echoes_the_goal_as_received(msg, field):
    with pytest.raises(InvalidMessage) as error:
        goal_pose(msg)
    assert error.value.field == field
    assert f"goal as received: frame '{msg.header.frame_id}', position ({msg.pose.position.x:g}, 2, 0)" in str(error.value)


@pytest.mark.parametrize("stamp_s, now_s, field_text", [(20.0, 10.0, "ahead"), (1.0, 10.0, "older"),
                                                        (1e9, 30.0, "ahead")])
def test_a_stamp_too_far_from_the_clock_is_invalid(stamp_s, now_s, field_text):
    with pytest.raises(InvalidMessage, match=field_text) as error:
        check_stamp(int(stamp_s * 1e9), int(now_s * 1e9))
    assert error.value.field == "header.stamp"


@pytest.mark.parametrize("stamp_ns, now_ns", [(0, 10**10), (5 * 10**9, 0), (9_500_000_000, 10**10),
                                              (10_900_000_000, 10**10), (10**10 - 4_900_000_000, 10**10)])
def test_zero_stamps_unknown_clocks_and_stamps_within_the_limits_pass(stamp_ns, now_ns):
    check_stamp(stamp_ns, now_ns)
