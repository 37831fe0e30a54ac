"""Tracking quality and speed against the simulator's ground truth: the robot drives through
random reachable goals in a dynamic world (planner alone), every laser scan goes through the
detection and the tracker in the odom frame (with the sonars' echoes of the same tick, unless
``sonars`` is off), and the confirmed tracks are matched (Hungarian, 0.5 m
gate) to the moving obstacles' true centres and velocities.

Reported per world: position and velocity RMSE over matched (track, obstacle) pairs (all confirmed
tracks, and those at least 1 s old: a velocity from a few 4 cm-noisy positions 0.1 s apart is
still settling), the velocity RMSE away from manoeuvres (at least 1 s after the obstacle's true
velocity last changed: a back-and-forth path turns round at once, which no estimator that sees only
the positions so far can follow at once) and the RMSE that the true velocity known
``_FLOOR_LAG`` late would score on the same matches (what the instant turns alone cost), how many
scans matched each obstacle while it was within the laser's range, the share of those matches whose
track was called moving (every obstacle here moves), the share of scans with an
obstacle behind the robot within the sonars' reach (outside the laser's field of view) that
matched a track, identity switches (an obstacle's matched track id changing), and the update time
(detections + tracker) per scan; plus
the tracker's update time with 10 synthetic tracks.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.optimize import linear_sum_assignment

from sinav_core.planner import NavParams
from sinav_core.stack import NavStack, laser_observation, sonar_readings, tracker_input
from sinav_core.tracking import Detection, Tracker, TrackerParams
from sinav_sim.reachability import sample_reachable_goal
from sinav_sim.se2 import relative
from sinav_sim.simulator import Simulator

__all__ = ["bench_tracking", "synthetic_update_ms"]

_MATCH_GATE = 0.5      # [m] a track farther from every obstacle is not that obstacle's
_CONVERGED = 1.0       # [s] a track this old has had ten scans to settle its velocity
_MANOEUVRE = 1.0       # [s] a match this soon after its obstacle's velocity changed is in a manoeuvre
_FLOOR_LAG = 0.3       # [s] three scans: a turn 0.07 m off the straight line in 4 cm noise takes that to show
_CHANGED = 0.05        # [m/s] a true velocity that moved this much between scans changed
#: [m] an obstacle centre this near and outside the laser's field of view is behind the robot, in the
#: sonars' reach (their 1 m range from the base's rim, plus a person's radius)
_BEHIND_REACH = 1.5


def _rmse(squared: list[float]) -> float | None:
    return round(math.sqrt(float(np.mean(squared))), 4) if squared else None


def _truth(sim: Simulator, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Moving obstacles' centres and velocities at ``t`` (default: now), in the odom frame."""
    h, t, origin = 1e-3, sim.time if t is None else max(t, 0.0), sim.odom_origin
    centres, velocities = [], []
    for obstacle in sim.world.moving:
        x, y, _ = relative(origin, (*obstacle.position(t), 0.0))
        ahead, behind = obstacle.position(t + h), obstacle.position(max(t - h, 0.0))
        vx, vy = (ahead[0] - behind[0]) / (t + h - max(t - h, 0.0)), (ahead[1] - behind[1]) / (t + h - max(t - h, 0.0))
        centres.append((x, y))
        velocities.append(relative((0.0, 0.0, origin[2]), (vx, vy, 0.0))[:2])      # turned into odom
    return np.array(centres), np.array(velocities)


#: The planner that drives the robot: the default navigation as it was when the tracker's figures
#: in docs/ were measured (the controller's slow approach, before go-to-point), so that they still
#: compare after the navigation changes; not giving way (its own tracker is measured).
_DRIVE = NavParams(moving_obstacles=False, direct_range=0.0, approach_gain=1.2, direct_min_vel=0.05)


def _world_run(world: str, seed: int, duration: float, sonar: bool) -> dict:
    sim = Simulator(world, seed=seed)
    start = sim.reset(seed=seed)
    stack = NavStack(sim, nav_params=_DRIVE)   # its own tracker is measured
    tracker = Tracker(TrackerParams(sonars=sonar))
    laser = sim.config.laser
    position_errors, velocity_errors, times, converged_position, converged_velocity = [], [], [], [], []
    steady_velocity, lagged_velocity = [], []
    changed, previous = np.zeros(len(sim.world.moving)), None      # when each true velocity last changed
    last_id: dict[int, int] = {}
    switches, matched, matched_moving, in_range, behind_scans, behind_matched = 0, 0, 0, 0, 0, 0
    goal = None
    while sim.time < duration:
        if goal is None or not stack.navigator.status.name == "ACTIVE":
            goal = sample_reachable_goal(sim.world, sim.pose, sim.rng, min_distance=0.5)
            stack.navigator.set_goal(*stack.goal_in_odom((goal.x, goal.y, 0.0)), now=sim.time)
        tick = stack.step()
        if tick.scan is None:
            continue
        odom = sim.odom_pose
        begin = time.perf_counter()
        sonars = sonar_readings(tick.sonar, odom, sim.config.sonar) if tick.sonar is not None and sonar else []
        tracks = tracker.update(sim.time, *tracker_input(laser_observation(tick.scan, odom, laser.mount_x), sonars))
        times.append(time.perf_counter() - begin)
        centres, velocities = _truth(sim)
        late_velocities = _truth(sim, sim.time - _FLOOR_LAG)[1]
        if previous is not None:
            changed[np.hypot(*(velocities - previous).T) > _CHANGED] = sim.time
        previous = velocities
        offset = centres - np.array(odom[:2])
        near = np.hypot(*offset.T) <= 4.0
        in_range += int(near.sum())
        bearing = np.abs(np.arctan2(np.sin(np.arctan2(offset[:, 1], offset[:, 0]) - odom[2]),
                                    np.cos(np.arctan2(offset[:, 1], offset[:, 0]) - odom[2])))
        behind = (np.hypot(*offset.T) <= _BEHIND_REACH) & (bearing > laser.fov / 2)
        behind_scans += int(behind.sum())
        if not tracks:
            continue
        estimated = np.array([t.position for t in tracks])
        distance = np.hypot(*(estimated[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
        rows, cols = linear_sum_assignment(np.where(distance <= _MATCH_GATE, distance, 1e6))
        for row, col in zip(rows, cols):
            if distance[row, col] > _MATCH_GATE:
                continue
            track = tracks[row]
            matched += 1
            matched_moving += int(track.moving)
            behind_matched += int(behind[col])
            if sim.time - track.born >= _CONVERGED:
                converged_position.append(distance[row, col] ** 2)
                converged_velocity.append(float(np.sum((np.array(track.velocity) - velocities[col]) ** 2)))
            position_errors.append(distance[row, col] ** 2)
            velocity_errors.append(float(np.sum((np.array(track.velocity) - velocities[col]) ** 2)))
            if sim.time - changed[col] >= _MANOEUVRE:
                steady_velocity.append(velocity_errors[-1])
            lagged_velocity.append(float(np.sum((late_velocities[col] - velocities[col]) ** 2)))
            if col in last_id and last_id[col] != track.id:
                switches += 1
            last_id[col] = track.id
    del start
    return {"world": world, "sonars": sonar, "scans": len(times), "matched_pairs": matched,
            "obstacle_scans_within_4m": in_range, "matched_moving": round(matched_moving / matched, 4) if matched else None,
            "behind_scans": behind_scans, "behind_tracked": round(behind_matched / behind_scans, 4) if behind_scans else None,
            "position_rmse_m": _rmse(position_errors), "velocity_rmse_mps": _rmse(velocity_errors),
            "position_rmse_converged_m": _rmse(converged_position),
            "velocity_rmse_converged_mps": _rmse(converged_velocity),
            "velocity_rmse_steady_mps": _rmse(steady_velocity),
            "velocity_rmse_truth_late_mps": _rmse(lagged_velocity),
            "identity_switches": switches,
            "update_ms_median": round(1000 * float(np.median(times)), 3),
            "update_ms_p95": round(1000 * float(np.percentile(times, 95)), 3)}


def synthetic_update_ms(tracks: int = 10, scans: int = 300) -> float:
    """The tracker's median update time with ``tracks`` objects on straight lines (no detection step)."""
    tracker, times = Tracker(), []
    for i in range(scans):
        t = 0.1 * i
        detections = [Detection((j + 0.3 * t, 0.5 * j - 0.2 * t), 0.2, 10) for j in range(tracks)]
        begin = time.perf_counter()
        tracker.update(t, detections)
        times.append(time.perf_counter() - begin)
    return round(1000 * float(np.median(times[10:])), 3)


def bench_tracking(worlds: tuple[str, ...] = ("dynamic_1", "dynamic_2"), duration: float = 60.0,
                   seed: int = 0, sonars: bool = True) -> dict:
    return {"duration_s": duration, "seed": seed, "truth_late_s": _FLOOR_LAG, "worlds": [_world_run(w, seed, duration, sonars) for w in worlds],
            "tracker_update_ms_median_10_tracks": synthetic_update_ms()}
