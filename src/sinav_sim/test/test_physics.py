"""Simulator dynamics, contacts, odometry and determinism on real ODE physics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sinav_sim.robot import OdometryNoise, RobotParams, SimConfig
from sinav_sim.simulator import Simulator, SimulatorError
from sinav_sim.world import parse_world

BOX_ROOM = {
    "name": "box_room",
    "walls": [
        {"name": "east", "from": [3, -3], "to": [3, 3]},
        {"name": "west", "from": [-3, -3], "to": [-3, 3]},
        {"name": "north", "from": [-3, 3], "to": [3, 3]},
        {"name": "south", "from": [-3, -3], "to": [3, -3]},
    ],
    "start": {"center": [0, 0], "yaw": [0, 0]},
}


def room(**extra) -> dict:
    return {**BOX_ROOM, **extra}


def simulator(document: dict | None = None, **config) -> Simulator:
    return Simulator(parse_world(document or room(), "test"), SimConfig(**config), seed=3)


def drive(sim: Simulator, linear: float, angular: float, seconds: float) -> list:
    ticks = []
    for _ in range(round(seconds / sim.config.dt)):
        sim.set_command(linear, angular)
        ticks.append(sim.step())
    return ticks


def test_accelerates_within_limit_and_reaches_speed():
    sim = simulator(sensors=False)
    speeds = []
    for _ in range(80):
        sim.set_command(1.0, 0.0)
        speeds.append((sim.step().time, sim.velocity[0]))
    limit = sim.config.robot.accel_max
    assert all(v <= limit * t + 0.03 for t, v in speeds), "faster than the acceleration limit allows"
    assert speeds[24][1] == pytest.approx(0.5, abs=0.05)      # t = 0.5 s
    assert speeds[-1][1] == pytest.approx(1.0, abs=0.01)


def test_speed_is_clipped_to_limits():
    sim = simulator(sensors=False)
    drive(sim, 5.0, 9.0, 1.5)
    assert sim.velocity[0] <= sim.config.robot.v_max + 1e-6
    assert abs(sim.velocity[1]) <= sim.config.robot.w_max + 1e-6
    sim.reset(pose=(0, 0, 0))
    drive(sim, -3.0, 0.0, 1.0)
    assert sim.velocity[0] == pytest.approx(sim.config.robot.v_min, abs=0.01)


def test_turns_at_commanded_rate():
    sim = simulator(sensors=False)
    drive(sim, 0.0, 1.0, 1.0)  # 0.48 s of ramp, then 1 rad/s
    yaw0 = sim.pose.yaw
    drive(sim, 0.0, 1.0, 1.0)
    assert sim.velocity[1] == pytest.approx(1.0, abs=0.01)
    assert math.remainder(sim.pose.yaw - yaw0, 2 * math.pi) == pytest.approx(1.0, abs=0.03)
    assert math.hypot(sim.pose.x, sim.pose.y) < 1e-3, "turning in place must not translate"


def test_stops_when_commands_stop():
    sim = simulator(sensors=False)
    drive(sim, 0.5, 0.0, 1.0)
    command_time = sim.time - sim.config.dt
    speeds = []
    while sim.time < command_time + 1.5:
        sim.step()
        speeds.append((sim.time - command_time, sim.velocity[0]))
    assert all(v == pytest.approx(0.5, abs=0.01) for t, v in speeds if t <= 0.24)
    assert all(v < 0.49 for t, v in speeds if t > 0.3)
    assert speeds[-1][1] == pytest.approx(0.0, abs=1e-3)


def test_a_command_reaches_the_motors_after_the_command_latency():
    sim = simulator(sensors=False, command_latency=0.1)
    sim.set_command(0.5, 0.0)
    moving_from = None
    for _ in range(20):
        given = sim.time
        sim.step()
        if moving_from is None and sim.velocity[0] > 0:
            moving_from = given
    assert moving_from == pytest.approx(0.1, abs=1e-9)        # the tick that starts at 0.1 s
    # a reset or a teleport drops the commands still on their way
    sim.set_command(1.0, 1.0)
    sim.teleport((0.0, 0.0, 0.0))
    for _ in range(10):
        sim.step()
    assert sim.velocity == (0.0, 0.0)
    with pytest.raises(ValueError, match="command_latency"):
        simulator(command_latency=-0.1)


def test_wall_collision_reported_at_place_and_time():
    sim = simulator(sensors=False)
    collisions = [c for tick in drive(sim, 1.0, 0.0, 5.0) for c in tick.collisions]
    assert len(collisions) == 1
    hit = collisions[0]
    assert hit.obstacle == "east"
    assert hit.point[0] == pytest.approx(2.95, abs=0.03)     # wall face (3 - thickness/2)
    assert hit.pose.x == pytest.approx(2.95 - RobotParams.radius, abs=0.03)
    # 1 s ramp covers 0.5 m at the acceleration limit, then 1 m/s for the remaining 2.18 m.
    assert hit.time == pytest.approx(3.18, abs=0.06)
    assert sim.pose.x < 2.70, "the wall must stop the robot"


def test_collision_can_end_the_run():
    sim = simulator(sensors=False, collision_ends_run=True)
    drive(sim, 1.0, 0.0, 5.0)
    assert sim.halted
    drive(sim, -0.2, 0.0, 1.0)
    assert sim.velocity[0] == pytest.approx(0.0, abs=1e-3), "a halted robot ignores commands"
    sim.reset(pose=(0, 0, 0))
    assert not sim.halted


def test_free_space_driving_never_collides():
    sim = simulator(sensors=False)
    ticks = drive(sim, 0.6, 0.6, 40.0)    # circles of radius 1 m around (0, 1), 0.68 m from the north wall
    assert not [c for t in ticks for c in t.collisions]
    assert not sim.collisions


def test_moving_obstacle_hits_standing_robot():
    mover = {"name": "cart", "shape": "box", "size": [0.5, 0.5], "path": [[-2, 0], [2, 0]], "speed": 0.5,
             "mode": "pingpong"}
    sim = simulator(room(moving=[mover]), sensors=False)
    events = [c for tick in (sim.step() for _ in range(300)) for c in tick.collisions]
    assert events and events[0].obstacle == "cart"
    # The cart's front (x + 0.25) reaches the footprint (-0.27) when its centre is at -0.52: t = 2.96 s.
    assert events[0].time == pytest.approx(2.96, abs=0.06)


def test_teleport_into_obstacle_is_refused():
    sim = simulator(room(cylinders=[{"name": "pole", "center": [1, 1], "radius": 0.2}]))
    with pytest.raises(SimulatorError, match="pole"):
        sim.teleport((1.1, 1.0, 0.0))


def test_odometry_follows_ground_truth_without_noise_and_drifts_with_it():
    exact = simulator(sensors=False)
    noisy = simulator(sensors=False, odometry=OdometryNoise(linear_std=0.05, angular_std=0.05, yaw_drift=0.02))
    for sim in (exact, noisy):
        drive(sim, 0.5, 0.3, 8.0)
    x, y, yaw = exact.pose
    assert exact.odom_pose.x == pytest.approx(x, abs=1e-3) and exact.odom_pose.y == pytest.approx(y, abs=1e-3)
    assert exact.odom_pose.yaw == pytest.approx(yaw, abs=1e-3)
    assert abs(noisy.odom_pose.yaw - noisy.pose.yaw) > 0.05


def test_same_seed_same_run_bit_for_bit():
    def run(seed: int):
        sim = Simulator("dynamic_1", seed=seed)
        commands = np.random.default_rng(99).uniform([-0.2, -1.5], [1.0, 1.5], size=(400, 2))
        poses, scans = [], []
        for v, w in commands:
            sim.set_command(float(v), float(w))
            tick = sim.step()
            poses.append(sim.pose)
            if tick.scan is not None:
                scans.append(tick.scan.ranges)
        return poses, np.array(scans), sim.collisions

    first, second, other = run(5), run(5), run(6)
    assert first[0] == second[0]
    assert np.array_equal(first[1], second[1])
    assert first[2] == second[2]
    assert other[0] != first[0]


def test_sensor_rates():
    sim = Simulator("static_1", seed=0)
    ticks = [sim.step() for _ in range(100)]          # 2 s
    assert sum(t.scan is not None for t in ticks) == 20
    assert sum(t.sonar is not None for t in ticks) == 20
    quiet = Simulator("static_1", SimConfig(sensors=False), seed=0)
    assert all(t.scan is None and t.sonar is None for t in (quiet.step() for _ in range(100)))



def test_contacts_do_not_depend_on_other_simulations_in_the_process():
    """ODE shuffles its constraints with a process-wide generator; each simulator keeps its own, so
    a run pushing against a wall is the same alone, after another run, and interleaved with one."""
    def pushing(sim: Simulator):
        sim.set_command(0.5, 0.0)
        return sim.step()

    def run(other: Simulator | None = None):
        sim = Simulator("dynamic_2", seed=4)
        poses = []
        for _ in range(600):
            pushing(sim)
            if other is not None:
                pushing(other)
            poses.append(sim.pose)
        return poses, sim.collisions

    alone = run()
    assert alone[1], "the run must make contact for this test to mean anything"
    assert run() == alone
    assert run(other=Simulator("office", seed=1)) == alone
