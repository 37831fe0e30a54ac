"""Laser and sonars from the world geometry, moving obstacles included."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sinav_sim.geometry import Fan
from sinav_sim.robot import LaserParams, SimConfig, SonarParams
from sinav_sim.simulator import Simulator
from sinav_sim.world import parse_world

ROOM = {
    "name": "sensor_room",
    "walls": [
        {"name": "east", "from": [3, -3], "to": [3, 3]},
        {"name": "west", "from": [-3, -3], "to": [-3, 3]},
        {"name": "north", "from": [-3, 3], "to": [3, 3]},
        {"name": "south", "from": [-3, -3], "to": [3, -3]},
    ],
    "cylinders": [{"name": "pole", "center": [0, 2], "radius": 0.3}],
    "boxes": [{"name": "crate", "center": [-1.5, 0], "size": [0.4, 0.4], "yaw": 0.7853981633974483}],
    "start": {"center": [0, 0], "yaw": [0, 0]},
}
EXACT = SimConfig(laser=LaserParams(noise_std=0.0), sonar=SonarParams(noise_std=0.0))


def sim_at(pose, document=ROOM, config=EXACT) -> Simulator:
    sim = Simulator(parse_world(document, "test"), config, seed=0)
    sim.teleport(pose)
    return sim


def beam_for(scan, bearing: float) -> int:
    return round((bearing - scan.angle_min) / scan.angle_increment)


def test_scan_layout():
    scan = sim_at((0, 0, 0)).laser_scan()
    assert scan.ranges.shape == (667,)
    assert scan.angle_min == pytest.approx(-math.radians(110))
    assert scan.angle_min + 666 * scan.angle_increment == pytest.approx(math.radians(110))
    assert (scan.range_min, scan.range_max) == (0.05, 10.0)


def test_known_geometry_gives_expected_ranges():
    scan = sim_at((0, 0, 0)).laser_scan()
    laser_x = LaserParams.mount_x
    assert scan.ranges[beam_for(scan, 0.0)] == pytest.approx(2.95 - laser_x, abs=1e-6)   # east wall face
    # The beam towards the pole's centre from the laser at (laser_x, 0): distance to centre minus radius.
    bearing = math.atan2(2.0, -laser_x)
    expected = math.hypot(laser_x, 2.0) - 0.3
    assert scan.ranges[beam_for(scan, bearing)] == pytest.approx(expected, abs=0.01)
    # Oblique wall hit: beam at 45 deg hits the east wall at x = 2.95.
    b = beam_for(scan, math.pi / 4)
    angle = scan.angle_min + b * scan.angle_increment
    assert scan.ranges[b] == pytest.approx((2.95 - laser_x) / math.cos(angle), abs=1e-6)


def test_rotated_box_corner_facing_robot():
    # Facing west, the crate rotated 45 deg shows its corner at x = -1.5 + 0.2*sqrt(2).
    scan = sim_at((0, 0, math.pi)).laser_scan()
    corner_x = -1.5 + 0.2 * math.sqrt(2)
    assert scan.ranges[beam_for(scan, 0.0)] == pytest.approx(abs(corner_x - (-LaserParams.mount_x)), abs=0.01)


def test_noise_is_gaussian_with_configured_std():
    sim = sim_at((0, 0, 0), config=SimConfig(laser=LaserParams(noise_std=0.02)))
    b = beam_for(sim.laser_scan(), 0.0)
    samples = np.array([sim.laser_scan().ranges[b] for _ in range(400)])
    assert samples.mean() == pytest.approx(2.748, abs=0.005)
    assert samples.std() == pytest.approx(0.02, rel=0.2)


def test_out_of_range_is_inf():
    sim = sim_at((0, 0, 0), config=SimConfig(laser=LaserParams(noise_std=0.0, range_max=2.0)))
    assert np.isinf(sim.laser_scan().ranges[beam_for(sim.laser_scan(), 0.0)])


def test_moving_obstacle_appears_where_it_is():
    mover = {"name": "cart", "shape": "cylinder", "radius": 0.25, "path": [[1.5, -1.0], [1.5, 1.0]],
             "speed": 0.5, "mode": "pingpong"}
    sim = sim_at((0, 0, 0), {**ROOM, "moving": [mover]})
    sim.advance(2.0)   # the cart is now at (1.5, 0.0), right in front of the robot
    assert sim.pose.x == pytest.approx(0.0, abs=1e-6)
    scan = sim.laser_scan()
    ranges, owners = sim.scene.cast_owners((LaserParams.mount_x, 0.0), scan.angle_min, scan.angle_increment, 667, 10.0)
    b = beam_for(scan, 0.0)
    assert sim.scene.names[owners[b]] == "cart"
    assert scan.ranges[b] == pytest.approx(1.5 - 0.25 - LaserParams.mount_x, abs=1e-3)
    sim.advance(2.0)   # gone again: back at (1.5, -1.0)... via the far end and back
    assert sim.laser_scan().ranges[b] == pytest.approx(2.748, abs=1e-3)


def test_rear_sonars_see_close_obstacles_only():
    near_wall = sim_at((-2.4, 0.0, 0.0))     # back 0.55 m from the west wall face
    ranges = near_wall.sonar_scan().ranges
    assert ranges[1] == pytest.approx(0.55 - 0.25, abs=0.01)
    assert np.all(ranges < 1.0)
    assert np.all(np.isinf(sim_at((0.0, 0.0, math.pi)).sonar_scan().ranges))


def brute_force_cast(scene, origin, angle_min, increment, count, max_range) -> np.ndarray:
    """Every ray against every edge and circle: the reference the culled cast must match."""
    rays = scene.rays
    theta = angle_min + np.arange(count) * increment
    d = np.stack([np.cos(theta), np.sin(theta)], axis=1)[:, :, None]
    p = rays.start - np.array(origin)[:, None]
    e = rays.edge
    denom = d[:, 0] * e[1] - d[:, 1] * e[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (p[0] * e[1] - p[1] * e[0]) / denom
        u = (p[0] * d[:, 1] - p[1] * d[:, 0]) / denom
    t = np.where((u >= 0) & (u <= 1) & (t >= 0), t, np.inf)
    c = rays.circles[:2] - np.array(origin)[:, None]
    b = c[0] * d[:, 0] + c[1] * d[:, 1]
    disc = b * b - (c[0] ** 2 + c[1] ** 2 - rays.circles[2] ** 2)
    with np.errstate(invalid="ignore"):
        tc = np.where(disc >= 0, b - np.sqrt(disc), np.inf)
    tc[(tc < 0) | (disc < 0)] = np.inf
    best = np.concatenate([t, tc], axis=1).min(axis=1)
    return np.where(best <= max_range, best, np.inf)


@pytest.mark.parametrize("world", ["office", "dynamic_1", "dynamic_2"])
def test_cast_matches_brute_force_and_fans_match_single_casts(world):
    sim = Simulator(world, EXACT, seed=0)
    rng = np.random.default_rng(5)
    casts = 0
    while casts < 40:
        sim.scene.set_time(float(rng.uniform(0, 60)))
        origin = tuple(rng.uniform(-5, 5, 2))
        if sim.scene.clearance(np.array([origin]))[0][0] < 0.2:
            continue   # inside an obstacle only the front faces count: not the brute force's answer
        casts += 1
        laser = (origin, float(rng.uniform(-4, 4)), math.radians(220) / 666, 667, 10.0)
        sonar = ((origin[0] + 0.1, origin[1]), float(rng.uniform(-4, 4)), 0.5 / 6, 20, 1.25)
        single = [sim.scene.cast(*fan) for fan in (laser, sonar)]
        both = sim.scene.cast_fans([Fan(*laser), Fan(*sonar)])
        for alone, together, fan in zip(single, both, (laser, sonar)):
            assert np.array_equal(alone, together)
            reference = brute_force_cast(sim.scene, *fan)
            assert np.array_equal(np.isinf(alone), np.isinf(reference))
            assert np.allclose(alone[np.isfinite(alone)], reference[np.isfinite(reference)], atol=1e-9)


def _drive_dynamic_2(every_geom_every_tick: bool):
    sim = Simulator("dynamic_2", seed=4)
    if every_geom_every_tick:
        sim._robot_speed_bound = math.inf   # every geom is due every tick
    poses = []
    for i in range(3000):
        sim.set_command(0.5, 0.8 * math.sin(i / 60))
        sim.step()
        poses.append(sim.pose)
    return poses, sim.collisions


def test_far_moving_obstacles_keep_stale_geoms_without_changing_the_run():
    """A moving obstacle's ODE geom is only moved when it could reach the robot; the run equals one
    that moves every geom every tick."""
    (lazy_poses, lazy_hits), (eager_poses, eager_hits) = _drive_dynamic_2(False), _drive_dynamic_2(True)
    assert lazy_poses == eager_poses
    assert lazy_hits == eager_hits and len(lazy_hits) > 0
