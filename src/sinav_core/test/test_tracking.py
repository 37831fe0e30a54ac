"""The obstacle tracker on synthetic detections (constant velocity, crossing tracks, a missed
detection, a new and a vanished object, time going back, sonar echoes), the scan detections on synthetic scans,
and the tracks of the simulator's moving obstacles against their ground truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sinav_core.benchmarks.tracking import bench_tracking
from sinav_core.tracking import (Detection, DetectionParams, SonarReading, Tracker, TrackerParams, scan_detections,
                                 sonar_detections)


def _detection(x: float, y: float) -> Detection:
    return Detection((x, y), 0.25, 12)


def test_constant_velocity_is_estimated_and_confirmed_after_three_hits():
    rng = np.random.default_rng(0)
    tracker = Tracker()
    for i in range(40):
        t = 0.1 * i
        noisy = _detection(1.0 + 0.3 * t + rng.normal(0, 0.03), -0.2 * t + rng.normal(0, 0.03))
        confirmed = tracker.update(t, [noisy])
        assert (len(confirmed) == 1) == (i >= TrackerParams().confirm_hits - 1)
    track = confirmed[0]
    assert math.dist(track.velocity, (0.3, -0.2)) < 0.08
    assert math.dist(track.position, (1.0 + 0.3 * 3.9, -0.2 * 3.9)) < 0.05
    assert track.moving
    assert track.predict_position(1.0) == pytest.approx((track.position[0] + track.velocity[0],
                                                         track.position[1] + track.velocity[1]))


def test_crossing_tracks_keep_their_identities():
    tracker = Tracker()
    ids_before = ids_after = None
    for i in range(50):
        t = 0.1 * i        # two objects on an X, crossing at t = 2.5 s
        a, b = (-1.0 + 0.4 * t, -1.0 + 0.4 * t), (-1.0 + 0.4 * t, 1.0 - 0.4 * t)
        confirmed = tracker.update(t, [_detection(*a), _detection(*b)])
        by_side = {("up" if tr.velocity[1] > 0 else "down"): tr.id for tr in confirmed}
        if i == 20:
            ids_before = by_side
        ids_after = by_side
    assert ids_before == ids_after and len(ids_after) == 2


def test_a_missed_detection_coasts_and_a_vanished_object_is_deleted():
    params = TrackerParams()
    tracker = Tracker(params)
    for i in range(10):
        tracker.update(0.1 * i, [_detection(0.2 * 0.1 * i, 0.0)])
    (track,) = tracker.confirmed
    for i in range(10, 13):                    # three scans without it: it coasts on its velocity
        assert tracker.update(0.1 * i, []) == [track]
    confirmed = tracker.update(1.3, [_detection(0.2 * 1.3, 0.0)])
    assert [t.id for t in confirmed] == [track.id] and track.misses == 0
    for i in range(14, 14 + params.max_misses + 1):
        tracker.update(0.1 * i, [])
    assert tracker.confirmed == [] and tracker.tracks == [track]     # lost: kept, not reported
    tracker.update(1.3 + params.lost_time + 0.05, [])
    assert tracker.tracks == []


def test_an_object_back_from_an_occlusion_keeps_its_track_and_velocity():
    params = TrackerParams()
    tracker = Tracker(params)
    for i in range(20):                        # 0.4 m/s along x
        tracker.update(0.1 * i, [_detection(0.4 * 0.1 * i, 0.0)])
    (track,) = tracker.confirmed
    for i in range(20, 35):                    # 1.5 s behind an occluder: 0.6 m travelled unseen
        tracker.update(0.1 * i, [])
    assert tracker.confirmed == []
    # Back 0.1 m off the constant-velocity prediction: within the lost track's grown covariance.
    confirmed = tracker.update(3.5, [_detection(0.4 * 3.5 + 0.1, 0.0)])
    assert [t.id for t in confirmed] == [track.id]
    assert math.dist(track.velocity, (0.4, 0.0)) < 0.1


def test_a_lost_track_is_taken_up_again_by_a_sonar_echo_off_its_cones_axis():
    """A person the laser lost walks on behind the robot, where only a sonar hears them, 0.4 m to
    the side of the cone's axis: the echo places them only across the cone, and so is within the
    lost track's covariance. (Gated by the laser's 4 cm instead, it started a new track, not
    moving, and the robot stopped giving way to the person walking into it.)"""
    tracker = Tracker()
    for i in range(20):                        # 0.3 m/s along -x, 1.3 m from the sensor at the origin
        tracker.update(0.1 * i, [_detection(-0.7 - 0.03 * i, 1.3)])
    (track,) = tracker.confirmed
    for i in range(20, 27):                    # out of the laser's view, not yet in a sonar's
        tracker.update(0.1 * i, [])
    assert tracker.confirmed == [] and tracker.known == [track]
    person = np.array([-0.7 - 0.03 * 27, 1.3])
    axis = math.atan2(person[1], person[0]) - 0.4 / float(np.hypot(*person))      # 0.4 m to the side
    echo = sonar_detections([SonarReading((0.0, 0.0), axis, float(np.hypot(*person)) - 0.25, 0.5, 2.0)])
    assert math.dist(echo[0].position, person) > 0.3
    tracker.update(2.7, echo)
    assert [t.id for t in tracker.tracks] == [track.id] and track.misses == 0
    assert math.dist(track.velocity, (-0.3, 0.0)) < 0.1


def test_a_lost_track_does_not_take_an_object_far_from_its_prediction():
    tracker = Tracker()
    for i in range(20):
        tracker.update(0.1 * i, [_detection(0.4 * 0.1 * i, 0.0)])
    (track,) = tracker.confirmed
    for i in range(20, 30):
        tracker.update(0.1 * i, [])
    tracker.update(3.0, [_detection(0.4 * 3.0, 1.5)])      # 1.5 m to the side of the prediction
    assert track.misses > 0 and len(tracker.tracks) == 2


def test_a_lost_track_takes_up_no_detection_beyond_reacquire_distance():
    """Unseen for 1.8 s, a track's covariance may span metres (here under a process noise of
    1 m/s^2): another person's detection 1.2 m off its prediction must start a track of its own,
    not pull the lost one (and its velocity) over to it."""
    for reach, tracks in ((1.0, 2), (2.0, 1)):
        tracker = Tracker(TrackerParams(reacquire_distance=reach, acceleration_std=1.0))
        for i in range(20):
            tracker.update(0.1 * i, [_detection(0.4 * 0.1 * i, 0.0)])
        for i in range(20, 38):
            tracker.update(0.1 * i, [])
        tracker.update(3.8, [_detection(0.4 * 3.8 + 1.2, 0.0)])
        assert len(tracker.tracks) == tracks, reach


def test_a_new_object_gets_a_new_track_and_clutter_dies():
    tracker = Tracker()
    for i in range(10):
        detections = [_detection(0.0, 0.0)] + ([_detection(2.0, 2.0)] if i >= 5 else [])
        if i == 3:
            detections.append(_detection(-2.0, 1.0))      # clutter: seen once
        confirmed = tracker.update(0.1 * i, detections)
    assert sorted(round(t.position[0]) for t in confirmed) == [0, 2]
    assert len({t.id for t in confirmed}) == 2
    assert all(not t.moving for t in confirmed)        # standing objects are static
    assert not any(round(t.position[0]) == -2 for t in tracker.tracks)


def test_time_going_back_is_an_error_until_reset():
    tracker = Tracker()
    tracker.update(1.0, [_detection(0.0, 0.0)])
    with pytest.raises(ValueError, match="time went back"):
        tracker.update(0.5, [_detection(0.0, 0.0)])
    tracker.reset()
    assert tracker.update(0.5, [_detection(0.0, 0.0)]) == []


def _scan_of_circles(circles, origin=(0.0, 0.0), beams=667, fov=math.radians(220.0), noise=0.0, seed=0):
    angles = -fov / 2 + fov / (beams - 1) * np.arange(beams)
    ranges = np.full(beams, np.inf)
    for (cx, cy), r in circles:
        dx, dy = cx - origin[0], cy - origin[1]
        along = dx * np.cos(angles) + dy * np.sin(angles)
        across2 = dx * dx + dy * dy - along ** 2
        hit = (across2 <= r * r) & (along > 0)
        ranges = np.where(hit, np.minimum(ranges, along - np.sqrt(np.maximum(r * r - across2, 0))), ranges)
    ranges = ranges + np.random.default_rng(seed).normal(0, noise, beams) * np.isfinite(ranges)
    return origin, float(angles[0]), float(angles[1] - angles[0]), ranges


def test_a_circle_is_detected_at_its_centre_not_its_near_side():
    origin, angle_min, increment, ranges = _scan_of_circles([((2.0, 0.5), 0.25), ((1.0, -1.5), 0.3)], noise=0.01)
    detections = scan_detections(origin, angle_min, increment, ranges)
    assert len(detections) == 2
    nearest = min(detections, key=lambda d: math.dist(d.position, (2.0, 0.5)))
    assert math.dist(nearest.position, (2.0, 0.5)) < 0.04 and nearest.yaw is None
    assert nearest.radius == pytest.approx(0.25, abs=0.05)


def test_a_large_circles_centre_is_not_pulled_towards_the_sensor():
    """An algebraic (Kasa) fit's radius comes out short on a part of the near arc (here cut by
    the edge of the field of view), and the centre as much too near the sensor: a 0.5 m table's
    by 6 cm. The geometric fit's does not."""
    radii, ranges_off = [], []
    for seed in range(20):
        origin, angle_min, increment, ranges = _scan_of_circles([((1.2, 0.35), 0.5)], beams=122,
                                                                fov=math.radians(40.0), noise=0.01, seed=seed)
        (detection,) = scan_detections(origin, angle_min, increment, ranges)
        radii.append(detection.radius)
        ranges_off.append(math.hypot(*detection.position) - math.hypot(1.2, 0.35))
    assert abs(np.mean(radii) - 0.5) < 0.015 and abs(np.mean(ranges_off)) < 0.015


def test_a_circles_covariance_comes_from_its_fit():
    """A short arc (a person far off) places the centre less surely than a long one, above all
    along the range, where the radius's uncertainty goes."""
    covariances = {}
    for distance in (1.0, 4.0):
        origin, angle_min, increment, ranges = _scan_of_circles([((distance, 0.0), 0.25)], noise=0.01)
        (detection,) = scan_detections(origin, angle_min, increment, ranges)
        covariances[distance] = detection.covariance
    near, far = covariances[1.0], covariances[4.0]
    assert np.all(np.linalg.eigvalsh(near) > 0) and np.trace(far) > 2 * np.trace(near)
    assert far[0, 0] > far[1, 1]                      # along the range (x) more than across
    assert math.sqrt(np.trace(near)) < 0.02


def test_a_wall_is_not_an_object_and_a_box_face_is_a_rectangle():
    params = DetectionParams()
    beams = 400
    angles = np.linspace(-1.2, 1.2, beams)
    wall = 2.0 / np.cos(angles)                    # the line x = 2 m, 5 m long in view
    assert scan_detections((0.0, 0.0), float(angles[0]), float(angles[1] - angles[0]), wall, params) == []
    face = np.where(np.abs(2.0 * np.tan(angles)) <= 0.4, wall, np.inf)   # a 0.8 m face at x = 2 m
    (box,) = scan_detections((0.0, 0.0), float(angles[0]), float(angles[1] - angles[0]), face, params)
    assert box.yaw is not None and min(abs(box.yaw), abs(box.yaw - math.pi / 2)) < math.radians(4)
    assert max(box.extent) == pytest.approx(0.8, abs=0.05)


def test_bad_scans_raise_typed_errors_or_give_nothing():
    assert scan_detections((0.0, 0.0), 0.0, 0.01, np.array([])) == []
    assert scan_detections((0.0, 0.0), 0.0, 0.01, np.full(50, np.nan)) == []
    with pytest.raises(ValueError, match="not finite"):
        scan_detections((math.nan, 0.0), 0.0, 0.01, np.ones(10))


def test_the_simulators_moving_people_are_tracked_with_their_velocities():
    result = bench_tracking(("dynamic_1",), duration=20.0)
    (world,) = result["worlds"]
    assert world["matched_pairs"] > 300, world
    assert world["position_rmse_converged_m"] < 0.15, world
    assert world["velocity_rmse_converged_mps"] < 0.25, world
    # away from the paths' instant turns the velocity is better; the turns cost even the truth known late
    assert world["velocity_rmse_steady_mps"] < world["velocity_rmse_mps"], world
    assert 0 < world["velocity_rmse_truth_late_mps"] < world["velocity_rmse_mps"], world
    assert result["tracker_update_ms_median_10_tracks"] < 5.0


def test_a_box_seen_by_one_face_or_in_part_keeps_its_centre():
    tracker = Tracker()
    box = dict(radius=0.7, points=40, sensor=(0.0, 0.0), yaw=0.0)
    for i in range(5):               # seen whole (two faces): 0.8 m along x, 1.4 m along y, centre (3, 0)
        tracker.update(0.1 * i, [Detection((3.0, 0.0), extent=(0.8, 1.4), **box)])
    (track,) = tracker.tracks
    # only its near face (x = 2.6): the far side is hidden, the centre lies half the depth behind
    one_face = Detection((2.6, 0.0), extent=(0.0, 1.4), open_ends=((False, True), (False, False)), **box)
    # the near face's upper 0.6 m hidden behind a nearer object: the rest lies on that side
    in_part = Detection((2.6, -0.3), extent=(0.0, 0.8), open_ends=((False, True), (False, True)), **box)
    for i, detection in enumerate([one_face] * 5 + [in_part] * 5, start=5):
        tracker.update(0.1 * i, [detection])
        assert math.dist(track.position, (3.0, 0.0)) < 0.03


def test_a_long_box_seen_by_its_end_face_keeps_its_track():
    """A trolley 1.4 m long, seen whole, then only by its end face: the face's own centre lies
    0.7 m from the track, beyond the 0.6 m gate, but the centre the track places behind it is
    the track's (a new, tentative track took the face, and the old one coasted on a velocity from
    before the trolley turned back)."""
    tracker = Tracker()
    box = dict(radius=0.7, points=40, sensor=(0.0, 0.0), yaw=0.0)
    for i in range(5):               # seen whole: 1.4 m along x, 0.8 m along y, centre (2, 0)
        tracker.update(0.1 * i, [Detection((2.0, 0.0), extent=(1.4, 0.8), **box)])
    (track,) = tracker.tracks
    end_face = Detection((1.3, 0.0), extent=(0.0, 0.8), open_ends=((False, True), (False, False)), **box)
    for i in range(5, 10):
        tracker.update(0.1 * i, [end_face])
        assert tracker.tracks == [track]
        assert math.dist(track.position, (2.0, 0.0)) < 0.03


def test_a_box_centre_counts_as_less_certain_than_a_circle():
    """A trolley pushed at 0.5 m/s whose fitted rectangle's centre jumps 0.1 m as corners come and
    go (seen whole, its centre is still the fit of a few points per face): box_measurement_std
    keeps its velocity steady where the circle's 4 cm would follow every jump."""
    rng = np.random.default_rng(3)
    jitter = rng.choice([-0.1, 0.0, 0.1], size=(60, 2))
    errors = {}
    for box_std in (0.04, TrackerParams().box_measurement_std):
        tracker, squared = Tracker(TrackerParams(box_measurement_std=box_std)), []
        for i in range(60):
            t = 0.1 * i
            centre = (2.0 + 0.5 * t + jitter[i, 0], 1.0 + jitter[i, 1])
            confirmed = tracker.update(t, [Detection(centre, 0.6, 40, yaw=0.0, extent=(1.2, 0.6))])
            if i >= 20:
                squared.append(math.dist(confirmed[0].velocity, (0.5, 0.0)) ** 2)
        errors[box_std] = math.sqrt(float(np.mean(squared)))
    assert errors[TrackerParams().box_measurement_std] < 0.1 < errors[0.04], errors


def test_a_track_is_reported_once_its_velocity_is_known():
    """Five detections give a fitted circle's velocity to a few cm/s, but not a box's, whose
    centre jumps as corners come and go: the person is reported after confirm_hits, the trolley
    once its velocity's σ is within confirm_velocity_std (both off by default: docs/design.md)."""
    params = TrackerParams(circle_fit_covariance=True, confirm_velocity_std=0.2)
    rng = np.random.default_rng(3)
    person, trolley = Tracker(params), Tracker(params)
    first = {}
    for i in range(30):
        t = 0.1 * i
        circle = Detection((1.0 + 0.5 * t, 0.0), 0.25, 30, covariance=np.eye(2) * 0.01 ** 2)
        jump = rng.choice([-0.1, 0.0, 0.1], size=2)
        box = Detection((2.0 + 0.5 * t + jump[0], 1.0 + jump[1]), 0.6, 40, yaw=0.0, extent=(1.2, 0.6))
        for tracker, detection in ((person, circle), (trolley, box)):
            if tracker.update(t, [detection]) and tracker not in first:
                first[tracker] = i + 1
    assert first[person] == params.confirm_hits
    assert params.confirm_hits < first[trolley] <= 20
    (track,) = trolley.confirmed
    assert math.sqrt(np.trace(track.velocity_covariance) / 2) <= params.confirm_velocity_std


def test_a_box_seen_by_one_face_only_is_taken_box_depth_deep():
    box = dict(radius=0.7, points=40, sensor=(0.0, 0.0), yaw=0.0)
    face = Detection((2.6, 0.0), extent=(0.0, 1.4), open_ends=((False, True), (False, False)), **box)
    for depth in (0.5, 0.0):
        tracker = Tracker(TrackerParams(box_depth=depth))
        for i in range(5):
            tracker.update(0.1 * i, [face])
        (track,) = tracker.tracks
        assert track.position == pytest.approx((2.6 + depth / 2, 0.0), abs=0.01)
        assert track.box[1] == pytest.approx((max(depth, 0.0), 1.4))
    # once a scan has shown the depth (0.8 m), that counts
    tracker.update(0.5, [Detection((3.0, 0.0), extent=(0.8, 1.4), **box)])
    tracker.update(0.6, [face])
    assert tracker.tracks[0].position == pytest.approx((3.0, 0.0), abs=0.03)


def test_a_box_coming_into_view_gets_no_speed_from_its_growing_shape():
    """A standing 2 m cart whose near face comes into view 0.2 m a scan from behind an occluder
    (its hidden end open): each scan's centre is 0.1 m further on, which is the shape, not motion."""
    box = dict(points=40, sensor=(0.0, 0.0), yaw=0.0)
    tracker = Tracker()
    for i in range(10):
        seen = 0.2 * (i + 1)          # of the 2 m face along y, from y = -1 upwards; the rest hidden
        tracker.update(0.1 * i, [Detection((2.0, -1.0 + seen / 2), radius=seen / 2, extent=(0.0, seen),
                                           open_ends=((False, True), (False, True)), **box)])
    (track,) = tracker.tracks
    assert math.hypot(*track.velocity) < 0.1, track.velocity
    assert not track.moving
    assert track.position == pytest.approx((2.25, 0.0), abs=0.03)


def test_a_box_coming_out_from_behind_another_keeps_its_speed():
    """A trolley driving north at 0.2 m/s out from behind a cart: its north face (x 1.2-2.0) seen
    whole, its west face from its north corner down to where the cart hides it, so that face
    grows at the trolley's own speed. The growth is shape, the corner's motion is motion: the
    track moves at the trolley's speed (it had 0.03 m/s, all of its motion taken for shape)."""
    box = dict(points=60, sensor=(0.0, 0.0), yaw=0.0)
    tracker = Tracker()
    hidden_below = -1.25            # the cart's face: the trolley's west face is hidden south of it
    for i in range(30):
        t = 0.1 * i
        north = -0.6 + 0.2 * t      # the trolley's north face, moving north
        tracker.update(t, [Detection((1.6, (north + hidden_below) / 2), radius=0.4, extent=(0.8, north - hidden_below),
                                     open_ends=((False, False), (True, False)), **box)])
    (track,) = tracker.tracks
    assert track.velocity == pytest.approx((0.0, 0.2), abs=0.03)


def test_a_box_faces_hidden_ends_are_found():
    angles = np.linspace(-1.2, 1.2, 400)
    scan = (0.0, 0.0), float(angles[0]), float(angles[1] - angles[0])
    face = np.where(np.abs(2.0 * np.tan(angles)) <= 0.4, 2.0 / np.cos(angles), np.inf)   # 0.8 m face at x = 2 m
    (whole,) = scan_detections(*scan, face)
    occluded = np.where(2.0 * np.tan(angles) > 0.1, np.minimum(face, 1.0), face)   # a nearer object at y > 0.1 m
    (part,) = [d for d in scan_detections(*scan, occluded) if d.position[0] > 1.5]
    for detection, face_ends_hidden in ((whole, 0), (part, 1)):
        # the face's axis is the detection's longer extent (its yaw may come near 0 or near pi/2)
        face_axis = int(detection.extent[1] > detection.extent[0])
        assert sum(detection.open_ends[1 - face_axis]) == 1          # the far side is hidden
        assert sum(detection.open_ends[face_axis]) == face_ends_hidden


def _scan_of_boxes(boxes, beams=667, fov=math.radians(220.0)):
    """A scan from the origin of axis-aligned boxes ((xmin, ymin), (xmax, ymax)), by the slab method."""
    angles = -fov / 2 + fov / (beams - 1) * np.arange(beams)
    dx, dy = np.cos(angles), np.sin(angles)
    ranges = np.full(beams, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for (x0, y0), (x1, y1) in boxes:
            tx = np.sort(np.stack([x0 / dx, x1 / dx]), axis=0)
            ty = np.sort(np.stack([y0 / dy, y1 / dy]), axis=0)
            near, far = np.maximum(tx[0], ty[0]), np.minimum(tx[1], ty[1])
            ranges = np.where((near <= far) & (near > 0), np.minimum(ranges, near), ranges)
    return (0.0, 0.0), float(angles[0]), float(angles[1] - angles[0]), ranges


def test_two_boxes_meeting_in_a_corner_that_points_away_are_two_objects():
    """A cart's long face and a trolley's side, meeting in a notch: no single convex object shows
    that outline. (As one segment they were fitted as one standing box between the two.) A box
    seen on two faces, its corner towards the sensor, stays one."""
    cart, trolley = ((-0.5, 1.5), (1.5, 2.2)), ((1.5, 0.6), (2.3, 2.2))
    detections = scan_detections(*_scan_of_boxes([cart, trolley]))
    assert len(detections) == 2
    for (x0, y0), (x1, y1) in (cart, trolley):
        near = min(detections, key=lambda d: math.dist(d.position, ((x0 + x1) / 2, (y0 + y1) / 2)))
        seen = near.outline
        assert np.all((seen[:, 0] >= x0 - 0.02) & (seen[:, 0] <= x1 + 0.02) & (seen[:, 1] >= y0 - 0.02)
                      & (seen[:, 1] <= y1 + 0.02))
        assert any(any(ends) for ends in near.open_ends)     # either may hide more of the other
    (one,) = scan_detections(*_scan_of_boxes([((1.0, 0.5), (1.8, 1.9))]))
    assert max(one.extent) == pytest.approx(1.4, abs=0.05) and min(one.extent) == pytest.approx(0.8, abs=0.05)


def test_a_sonar_echo_is_an_object_beyond_it_on_the_cones_axis():
    readings = [SonarReading((0.0, 0.0), math.pi, 0.5, 0.5, 1.0),        # an echo 0.5 m behind
                SonarReading((0.0, 0.0), 0.0, math.inf, 0.5, 1.0),       # nothing within range
                SonarReading((0.0, 0.0), 0.0, 1.0, 0.5, 1.0)]            # at range_max: nothing
    (echo,) = sonar_detections(readings, DetectionParams(sonar_radius=0.2))
    assert echo.position == pytest.approx((-0.7, 0.0)) and echo.cone == 0.25
    # its outline: the arc at the echo's range across the cone, where the surface that echoed lies
    assert np.hypot(*echo.outline.T) == pytest.approx(np.full(7, 0.5))
    assert np.degrees(np.ptp(np.arctan2(echo.outline[:, 1], -echo.outline[:, 0]))) == pytest.approx(np.degrees(0.5))
    # the cone as a view: nearer than the echo anywhere in the cone it saw through; beyond it, or
    # outside the cone, not
    view = readings[0].view()
    points = np.array([[-0.3, 0.0], [-0.3, 0.07], [-0.7, 0.0], [-0.3, 0.1]])
    assert view.seen_through(points).tolist() == [True, True, False, False]
    assert readings[1].view().seen_through(np.array([[0.9, 0.0], [0.97, 0.0]])).tolist() == [True, False]
    # REP 117's -inf (too close to measure): neither an object nor free space
    too_close = SonarReading((0.0, 0.0), math.pi, -math.inf, 0.5, 1.0)
    assert sonar_detections([too_close]) == [] and not too_close.view().seen_through(np.array([[-0.3, 0.0]]))[0]
    with pytest.raises(ValueError, match="sonar reading not usable"):
        sonar_detections([SonarReading((0.0, math.nan), 0.0, 0.5, 0.5, 1.0)])


def test_echoes_of_an_object_the_laser_sees_or_another_sonar_hears_make_no_second_track():
    tracker = Tracker()
    person = (-0.8, 0.0)
    for i in range(10):
        t = 0.1 * i
        centre_sonar = sonar_detections([SonarReading((-0.25, 0.0), math.pi, 0.3, 0.5, 1.0)])
        side_sonar = sonar_detections([SonarReading((-0.22, 0.12), math.radians(150), 0.4, 0.5, 1.0)])
        laser = [_detection(*person)] if i % 2 else []
        tracker.update(t, laser + side_sonar + centre_sonar)
    (track,) = tracker.confirmed
    assert math.dist(track.position, person) < 0.15


def test_an_echo_places_the_object_by_its_tracks_radius_and_is_uncertain_across_the_cone():
    tracker = Tracker()
    for i in range(6):           # a person of radius 0.4 seen by the laser, standing 1 m behind the sensor
        tracker.update(0.1 * i, [Detection((-1.0, 0.0), 0.4, 12)])
    (track,) = tracker.confirmed
    echo = sonar_detections([SonarReading((0.0, 0.0), math.pi, 0.6, 0.5, 1.0)])
    centre, covariance = tracker._measured_centre(track, echo[0])
    assert centre.ravel() == pytest.approx([-1.0, 0.0], abs=0.02)
    along, across = covariance[0, 0], covariance[1, 1]     # the cone's axis is -x
    assert across > 1.5 * along and covariance[0, 1] == pytest.approx(0.0, abs=1e-12)
    radius = track.radius
    tracker.update(0.6, echo)
    assert track.misses == 0 and track.radius == radius          # an echo says nothing of the size


def test_a_standing_person_a_turning_robots_sonar_sweeps_across_keeps_a_standing_track():
    """The echo fixes the distance, not the bearing: as the cone's axis sweeps 0.4 rad across a
    person standing 1 m behind the sensor (the robot turning), the track stays where the person is."""
    person, radius = np.array([-1.0, 0.0]), 0.25
    tracker = Tracker()
    for i in range(15):
        heading = math.pi - 0.2 + 0.4 * i / 14         # the cone (0.5 rad wide) keeps the person in it
        echo = sonar_detections([SonarReading((0.0, 0.0), heading, float(np.hypot(*person)) - radius, 0.5, 1.5)])
        tracker.update(0.1 * i, echo)
    (track,) = tracker.confirmed
    # (born on the first cone's axis, 0.2 m to the side; the cone's edge then pulls it in)
    assert math.hypot(*track.velocity) < 0.15, track.velocity
    assert math.dist(track.position, person) < 0.15


def test_echoes_do_not_make_a_track_sure_of_a_bearing_no_sensor_saw():
    """The same echo scan after scan fixes the distance again and again, never the bearing: the
    track stays as unsure across the cone as its first echo left it."""
    echo = sonar_detections([SonarReading((0.0, 0.0), math.pi, 0.75, 0.5, 1.5)])
    tracker = Tracker()
    tracker.update(0.0, echo)
    (track,) = tracker.tracks
    first_across = math.sqrt(track.position_covariance[1, 1])      # the cone's axis is -x
    for i in range(1, 10):
        tracker.update(0.1 * i, echo)
    assert math.sqrt(track.position_covariance[1, 1]) >= first_across
    assert math.sqrt(track.position_covariance[0, 0]) < 0.1       # the distance is known


def test_an_echo_off_a_long_box_tracks_face_neither_moves_it_nor_makes_a_track():
    tracker = Tracker()
    box = dict(radius=0.7, points=40, sensor=(0.0, 0.0), yaw=0.0, extent=(1.4, 0.8))
    for i in range(6):              # a trolley 1.4 x 0.8 m centred 1.2 m behind the sensor
        tracker.update(0.1 * i, [Detection((-1.2, 0.0), **box)])
    (track,) = tracker.tracks
    before = track.position
    face_echo = sonar_detections([SonarReading((0.0, 0.0), math.radians(170), 0.75, 0.5, 1.0)])
    for i in range(6, 12):
        tracker.update(0.1 * i, face_echo)
    assert tracker.tracks == [track] and track.position == pytest.approx(before, abs=1e-6)
