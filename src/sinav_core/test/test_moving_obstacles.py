"""Giving way to moving obstacles: the predicted outlines, the free-space evidence of motion, the
planning grid without the movers, the guard and the controller in a hand-made crossing, and a
static world where nothing is taken for moving."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sinav_core.benchmarks.nav import goal_feasible
from sinav_core.costgrid import FREE, LETHAL, CostGrid
from sinav_core.planner import MovingObstacles, NavParams, NavStatus
from sinav_core.planner.moving import _LARGEST_SPREAD, MovingObstacleGuard, without_movers
from sinav_core.stack import NavStack
from sinav_core.testing.worlds import from_behind
from sinav_core.tracking import (Detection, ScanView, Tracker, TrackerParams, moving_obstacles, predicted_shape,
                                 scan_detections)
from sinav_sim.simulator import Simulator
from sinav_sim.world import parse_world


def _movers(*rows, time=0.0) -> MovingObstacles:
    """MovingObstacles from rows (x, y, vx, vy, yaw, half_length, half_width, radius[, spread]),
    spread 0 unless given."""
    return MovingObstacles.of(time, [(*row, 0.0) if len(row) == 8 else row for row in rows])


def _scan(origin, circles=(), boxes=(), beams=667, fov=math.radians(220.0), heading=0.0) -> ScanView:
    """A noiseless scan of circles ((x, y), r) and axis-aligned boxes ((x, y), (half_x, half_y))."""
    angles = heading - fov / 2 + fov / (beams - 1) * np.arange(beams)
    c, s = np.cos(angles), np.sin(angles)
    ranges = np.full(beams, np.inf)
    for (cx, cy), r in circles:
        dx, dy = cx - origin[0], cy - origin[1]
        along = dx * c + dy * s
        across2 = dx * dx + dy * dy - along ** 2
        hit = (across2 <= r * r) & (along > 0)
        ranges = np.where(hit, np.minimum(ranges, along - np.sqrt(np.maximum(r * r - across2, 0))), ranges)
    for (cx, cy), (hx, hy) in boxes:       # slab intersection
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.sort(np.stack([(cx - hx - origin[0]) / c, (cx + hx - origin[0]) / c]), axis=0)
            ty = np.sort(np.stack([(cy - hy - origin[1]) / s, (cy + hy - origin[1]) / s]), axis=0)
        near, far = np.maximum(tx[0], ty[0]), np.minimum(tx[1], ty[1])
        ranges = np.where((near <= far) & (near > 0), np.minimum(ranges, near), ranges)
    return ScanView(origin, float(angles[0]), float(angles[1] - angles[0]), ranges, 10.0)


def _track(view: ScanView, tracker: Tracker, time: float):
    detections = scan_detections(view.origin, view.angle_min, view.angle_increment, view.ranges)
    tracker.update(time, detections, view)
    return tracker.known


def test_predicted_outlines_are_circles_and_rectangles_moved_on_in_time():
    movers = _movers((0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.25),        # a person walking along x
                     (5.0, 0.0, 0.0, 0.0, math.pi / 2, 1.0, 0.5, 0.0))  # a 2 x 1 m trolley along y
    t = np.array([0.0, 1.0])
    px, py = np.array([[2.0, 2.0]]), np.array([[0.0, 0.0]])
    assert movers.distance(0.0, t, px, py)[0] == pytest.approx([1.75, 0.75])
    # beside the trolley's long side (along y) and beyond its end
    assert movers.distance(0.0, np.zeros(1), np.array([[5.8]]), np.array([[0.0]]))[0, 0] == pytest.approx(0.3)
    assert movers.distance(0.0, np.zeros(1), np.array([[5.0]]), np.array([[1.5]]))[0, 0] == pytest.approx(0.5)
    assert movers.distance(0.0, np.zeros(1), np.array([[5.0]]), np.array([[0.0]]))[0, 0] <= 0   # inside


def test_a_prediction_grows_with_its_velocitys_uncertainty_up_to_a_cap():
    """A person whose velocity is in doubt (σ 0.3 m/s) is given room growing 0.3 m per second
    ahead, up to _LARGEST_SPREAD; one whose velocity is sure (σ 0) keeps its outline."""
    sure, doubtful = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25, 0.0), (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25, 0.3)
    t, px, py = np.array([0.0, 0.5, 3.0]), np.full((1, 3), 2.0), np.zeros((1, 3))
    assert _movers(sure).distance(0.0, t, px, py)[0] == pytest.approx([1.75] * 3)
    assert _movers(doubtful).distance(0.0, t, px, py)[0] == pytest.approx([1.75, 1.6, 1.75 - _LARGEST_SPREAD])
    # the tracker's spread: its velocity's σ, which grows when a person walking at 0.5 m/s turns back
    tracker, x, spreads = Tracker(), 1.0, []
    for i in range(34):
        x += (0.5 if i < 30 else -0.5) * 0.1
        (track,) = tracker.update(0.1 * i, [Detection((x, 0.0), 0.25, 12)]) or tracker.tracks
        spreads.append(predicted_shape(track.radius, None, track.position_covariance, track.velocity_covariance)[4])
    assert 0.03 < spreads[29] < 0.1 and spreads[33] > 1.5 * spreads[29], spreads


def test_a_scan_sees_through_free_space_but_not_behind_what_it_hits():
    view = _scan((0.0, 0.0), circles=[((2.0, 0.0), 0.25)])
    seen = view.seen_through(np.array([[1.0, 0.0], [3.0, 0.0], [0.0, 1.0], [-1.0, 0.0]]))
    # in front of the person: seen free; behind it: hidden; aside: free; behind the sensor: out of view
    assert seen.tolist() == [True, False, True, False]


@pytest.mark.parametrize("vacated", [False, True])
def test_an_approaching_person_is_moving_and_a_static_box_seen_from_a_moving_robot_is_not(vacated):
    tracker = Tracker(TrackerParams(vacated_evidence=vacated))
    for i in range(30):               # a person walks at 0.4 m/s towards a robot standing at the origin
        t = 0.1 * i
        tracks = _track(_scan((0.0, 0.0), circles=[((3.0 - 0.4 * t, 0.2), 0.25)]), tracker, t)
    assert [track.moving for track in tracks] == [True]
    assert tracks[0].evidence >= 2 and math.dist(tracks[0].position, (3.0 - 0.4 * 2.9, 0.2)) < 0.05
    tracker = Tracker(TrackerParams(vacated_evidence=vacated))
    for i in range(40):               # the robot drives past a 1 x 0.6 m box: its seen part changes
        t = 0.1 * i
        tracks = _track(_scan((-1.0 + 0.5 * t, -1.5), boxes=[((1.0, 0.5), (0.5, 0.3))], heading=0.6), tracker, t)
    assert tracks and not any(track.moving for track in tracks)
    assert all(track.evidence == 0 for track in tracks)
    assert not len(moving_obstacles(tracks, 4.0))


@pytest.mark.parametrize("vacated", [True, False])
def test_a_trolley_going_away_is_moving_only_with_the_vacated_space_evidence(vacated):
    """A trolley seen end-on moving away from a standing robot is never in space an earlier scan
    saw free (its face is always behind the last one); the space it left is seen through now
    (``vacated_evidence``)."""
    tracker = Tracker(TrackerParams(vacated_evidence=vacated))
    for i in range(30):
        t = 0.1 * i
        tracks = _track(_scan((0.0, 0.0), boxes=[((2.0 + 0.25 * t, 0.0), (0.7, 0.4))]), tracker, t)
    assert [track.moving for track in tracks] == [vacated]
    assert abs(tracks[0].velocity[0] - 0.25) < 0.05 and (tracks[0].evidence >= 2) == vacated


@pytest.mark.parametrize("speed, moving", [(0.08, True), (0.02, False)])
def test_a_slow_table_is_moving_and_a_creeping_one_is_not(speed, moving):
    """The shared-intelligence hall's tables move at 0.08-0.1 m/s, above moving_speed (0.05): they
    count as moving; a 1 x 0.6 m box creeping at 0.02 m/s does not."""
    tracker = Tracker()
    for i in range(60):               # the table comes towards a robot standing at the origin
        t = 0.1 * i
        tracks = _track(_scan((0.0, 0.0), boxes=[((2.5 - speed * t, 0.0), (0.3, 0.5))]), tracker, t)
    assert len(tracks) == 1 and tracks[0].moving is moving
    assert abs(tracks[0].velocity[0] + speed) < 0.03


def test_a_lost_track_the_scan_sees_through_is_ended():
    tracker = Tracker()
    for i in range(10):
        _track(_scan((0.0, 0.0), circles=[((2.0, 0.1 * i), 0.25)]), tracker, 0.1 * i)
    assert len(tracker.known) == 1
    _track(_scan((0.0, 0.0)), tracker, 1.0)          # the person is gone: the laser sees the space free
    assert tracker.tracks == []


def test_the_planning_grid_frees_the_movers_cells_and_nothing_else():
    costs = np.zeros((100, 100), dtype=np.uint8)
    costs[45:55, 20:30] = LETHAL      # a person at (1.25, 2.5)
    costs[45:55, 70:80] = LETHAL      # a static obstacle at (3.75, 2.5)
    grid = CostGrid(costs, 0.05, (0.0, 0.0))
    person = _movers((1.25, 2.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.25), time=0.0)
    planned = without_movers(grid, person, 0.0, reach=0.1)
    assert (planned.costs[45:55, 20:30] == FREE).all()
    assert (planned.costs[45:55, 70:80] == LETHAL).all()
    assert (without_movers(grid, MovingObstacles.none(), 0.0, 0.1).costs == grid.costs).all()


def _crossing_world(start_y: float, speed: float):
    """A 8 x 5 m room: the robot crosses it along y = 0; a person walks across its path at x = 0."""
    walls = [{"from": [-4, -2.5], "to": [4, -2.5]}, {"from": [-4, 2.5], "to": [4, 2.5]},
             {"from": [-4, -2.5], "to": [-4, 2.5]}, {"from": [4, -2.5], "to": [4, 2.5]}]
    person = {"name": "person", "shape": "cylinder", "radius": 0.25, "path": [[0.0, start_y], [0.0, -start_y]],
              "speed": speed, "mode": "pingpong"}
    return parse_world({"walls": walls, "moving": [person], "start": {"center": [-2.5, 0.0]}}, "crossing")


@pytest.mark.parametrize("start_y, speed", [(-2.0, 0.4), (2.0, 0.4), (-1.6, 0.3)])
def test_the_robot_gives_way_to_a_person_crossing_its_path(start_y, speed):
    outcomes = {}
    for give_way in (False, True):
        sim = Simulator(_crossing_world(start_y, speed), seed=0)
        sim.reset(seed=0, pose=(-2.5, 0.0, 0.0))
        stack = NavStack(sim, nav_params=NavParams(moving_obstacles=give_way))
        outcomes[give_way] = stack.navigate((2.5, 0.0, 0.0), timeout=40.0)
    assert outcomes[False].collisions, "the scene must put the person in the robot's way"
    assert outcomes[True].status is NavStatus.SUCCEEDED and not outcomes[True].collisions
    assert outcomes[True].duration < 20.0


def test_waiting_for_a_slow_trolley_to_pass_is_not_being_stuck():
    """A 1.6 m trolley passing a door at 0.1 m/s, just beyond it, holds the robot up for ~20 s:
    longer than ``progress_timeout``, but no reason for recovery behaviours (a costmap reset, a
    turn in place beside the trolley). (The door: in an open room the robot now passes in front of
    such a trolley, 0.7 m clear of it, instead of waiting.)"""
    walls = [{"from": [-4, -2.5], "to": [4, -2.5]}, {"from": [-4, 2.5], "to": [4, 2.5]},
             {"from": [-4, -2.5], "to": [-4, 2.5]}, {"from": [4, -2.5], "to": [4, 2.5]},
             {"from": [0, -2.5], "to": [0, -0.5]}, {"from": [0, 0.5], "to": [0, 2.5]}]   # a 1 m door at x = 0
    trolley = {"name": "trolley", "shape": "box", "size": [0.6, 1.6], "path": [[0.6, -1.6], [0.6, 1.6]],
               "speed": 0.1, "mode": "pingpong"}
    sim = Simulator(parse_world({"walls": walls, "moving": [trolley], "start": {"center": [-2.5, 0.0]}},
                                "slow_crossing"), seed=0)
    sim.reset(seed=0, pose=(-2.5, 0.0, 0.0))
    stack = NavStack(sim)
    outcome = stack.navigate((2.5, 0.0, 0.0), timeout=60.0)
    assert outcome.status is NavStatus.SUCCEEDED and not outcome.collisions
    assert outcome.duration > 10.0 + NavParams().progress_timeout, "the trolley must hold the robot up"
    assert stack.navigator.recovery_log == []


def test_an_escapes_end_is_ranked_by_how_long_the_robot_could_stand_there():
    """A trolley comes at 0.25 m/s along y = 0: an end point on its line is reached sooner the
    nearer it is; one 1.5 m aside is never reached. Without the spread: a doubtful velocity
    does not shrink the time (the clear check over the first horizon has the spread)."""
    guard = MovingObstacleGuard(NavParams())
    trolley = _movers((4.0, 0.0, -0.25, 0.0, 0.0, 0.7, 0.4, 0.0, 0.3))
    ends_x, ends_y = np.array([1.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.5])
    standing = guard._standing_time(0.0, ends_x, ends_y, trolley)
    horizon = NavParams().moving_obstacle_horizon
    # the trolley's front (x = 4 - 0.7) reaches the robot's rim and clearance at 1 + 0.27 + 0.15
    expected = (4.0 - 0.7 - (1.0 + 0.27 + 0.15)) / 0.25 - horizon
    assert standing[0] == pytest.approx(expected, abs=0.3)      # (sampled every 0.3 s)
    assert standing[1] > standing[0] + 3.0 or standing[1] == math.inf
    assert standing[2] == math.inf


def test_a_robot_steps_out_of_an_oncoming_trolleys_way():
    """A 1.4 x 0.8 m trolley comes down a corridor at 0.25 m/s along the robot's line. Reversing
    (at most 0.2 m/s) only puts the contact off until the wall; the robot must step aside, let it
    pass and go on to its goal behind it."""
    walls = [{"from": [-4, -2.5], "to": [4, -2.5]}, {"from": [-4, 2.5], "to": [4, 2.5]},
             {"from": [-4, -2.5], "to": [-4, 2.5]}, {"from": [4, -2.5], "to": [4, 2.5]}]
    trolley = {"name": "trolley", "shape": "box", "size": [1.4, 0.8], "path": [[2.0, 0.0], [-3.3, 0.0]],
               "speed": 0.25, "mode": "pingpong"}
    sim = Simulator(parse_world({"walls": walls, "moving": [trolley], "start": {"center": [-1.5, 0.0]}},
                                "oncoming"), seed=0)
    sim.reset(seed=0, pose=(-1.5, 0.0, 0.0))
    outcome = NavStack(sim).navigate((2.5, 0.0, 0.0), timeout=60.0)
    assert outcome.status is NavStatus.SUCCEEDED and not outcome.collisions, outcome.reason
    assert np.abs(outcome.trajectory[:, 2]).max() > 1.0, "the robot stood aside of the trolley's 0.8 m"


@pytest.mark.parametrize("x0, speed, v0", [(1.0, 0.35, 0.3), (0.9, 0.35, 0.0), (1.2, 0.45, 0.0)])
def test_a_person_walking_at_the_robot_faster_than_it_reverses_is_not_touched(x0, speed, v0):
    """A person comes at the robot, 10 cm off its line, faster than it can reverse (0.2 m/s) and
    too close for any command to keep the clearance: the guard, asked again every period, takes
    the command whose contact with the person's outline itself comes latest (here: none), not
    the one that keeps the clearance longest (reversing, which the person then walks into)."""
    p = NavParams()
    guard = MovingObstacleGuard(p)
    grid = CostGrid(np.full((200, 200), FREE, dtype=np.uint8), 0.05, (-5.0, -5.0))
    x = y = yaw = w = 0.0
    v, closest = v0, math.inf
    for k in range(40):
        t = k * p.sim_step
        person = (x0 - speed * t, 0.1)
        closest = min(closest, math.dist((x, y), person) - 0.25 - p.robot_radius)
        v, w = guard.filter(t, (x, y, yaw), (v, w), (0.0, 0.0), grid,
                            _movers((*person, -speed, 0.0, 0.0, 0.0, 0.0, 0.25), time=t))
        yaw += w * p.sim_step
        x, y = x + v * p.sim_step * math.cos(yaw), y + v * p.sim_step * math.sin(yaw)
    assert closest > 0.0


def test_nothing_in_a_static_world_is_given_way_to():
    sim = Simulator("static_3", seed=0)
    stack = NavStack(sim)
    for trial in range(2):
        sim.reset(seed=trial)
        stack.reset_perception()
        stack.navigator.set_goal(*stack.goal_in_odom((sim.pose.x + 1.5, sim.pose.y + 1.0, 0.0)), now=sim.time)
        while stack.navigator.status is NavStatus.ACTIVE and sim.time < 30.0:
            stack.step()
            assert stack.navigator.movers is None or not len(stack.navigator.movers), sim.time
            assert not stack.navigator.guard.evading


def test_a_goal_a_slow_table_covers_all_the_time_is_not_feasible():
    sim = Simulator("dynamic_2", seed=0)
    sim.reset(seed=0)
    assert not goal_feasible(sim, (-1.6, 0.1), 60.0)     # on the round table's short path
    assert goal_feasible(sim, (3.0, 3.0), 60.0)          # a free corner
    assert goal_feasible(Simulator("static_1", seed=0), (0.0, 0.0), 60.0)


@pytest.mark.parametrize("sonars", [True, False])
def test_a_person_walking_up_from_behind_is_tracked_from_the_sonars(sonars, tmp_path):
    sim = Simulator(str(from_behind(tmp_path)), seed=0)
    sim.reset(seed=0, pose=(0.0, 0.0, 0.0))
    stack = NavStack(sim, track=True)
    stack.tracker = Tracker(TrackerParams(sonars=sonars))
    (person,) = sim.world.moving
    tracked = []
    while sim.time < 7.5:          # the person is within 1.3 m from t = 5.7 s to its turn at t = 7.5 s
        tick = stack.step()
        x, y = person.position(sim.time)
        if tick.scan is not None and math.hypot(x, y) <= 1.3:
            near = [t for t in stack.tracker.confirmed if math.dist(t.position, (x, y)) < 0.3]
            tracked.append(near[0] if near else None)
    assert len(tracked) >= 15
    if not sonars:                 # outside the laser's 220 degrees it is never seen
        assert not any(tracked)
        return
    assert all(tracked[5:]), "from the sonars' first echoes on, the person is tracked"
    last = tracked[-1]
    assert last.moving and math.dist(last.velocity, (0.3, 0.0)) < 0.12, last
    # and the navigator is told: a moving obstacle there is given way to
    assert len(stack.movers) == 1 and stack.movers.vx[0] > 0.15


@pytest.mark.parametrize("short_lag", [0.3, 0.8])
def test_a_person_coming_into_a_turning_robots_view_is_moving_by_the_shorter_lag(short_lag):
    """The robot turns towards a person walking up to it: the scans of 0.8 s before looked elsewhere,
    those of 0.3 s before saw through where the person now is."""
    tracker = Tracker(TrackerParams(short_evidence_lag=short_lag))
    for i in range(27):
        t = 0.1 * i
        person = ((-2.0 + 0.4 * t, 0.0), 0.25)
        view = _scan((0.0, 0.0), [person], beams=71, fov=0.7, heading=math.pi + 0.5 * (t - 2.6))
        known = _track(view, tracker, t)
    (track,) = known
    assert math.dist(track.position, (-2.0 + 0.4 * 2.6, 0.0)) < 0.1
    assert track.moving == (short_lag == 0.3)
