"""Multi-object tracking of obstacle detections: one constant-velocity Kalman filter per track
(``filterpy.kalman.KalmanFilter``, state x, vx, y, vy), association by the Hungarian method
(``scipy.optimize.linear_sum_assignment``) on the predicted positions within a gate, tracks born
tentative, confirmed after ``confirm_hits`` detections (and, with ``confirm_velocity_std``, a known
velocity), reported while unseen for up to
``max_misses`` scans, then lost (kept ``lost_time`` to take up its object again after an occlusion,
within its grown predicted covariance) and deleted, and a moving / static decision with
hysteresis. The model is costmap_converter's CostmapToDynamicObstacles (Kalman-tracked blobs
with velocities) and the constant-velocity prediction teb_local_planner makes of them (:meth:`Track.predict_position`).

The process noise is white acceleration of ``acceleration_std``; a detection far outside the
predicted covariance (normalised innovation squared above the 99 % chi-square bound for 2 degrees
of freedom: the object turned or stopped, e.g. a person at the end of a corridor) raises it ten
times for the next step, so the filter follows a manoeuvre within a few scans instead of seconds.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from scipy.optimize import linear_sum_assignment

from sinav_core.params import param
from sinav_core.planner.moving import MovingObstacles
from sinav_core.tracking.detection import ONE_FACE, Detection, ScanView, SensorView

__all__ = ["Track", "TrackReport", "Tracker", "TrackerParams", "Tracks", "moving_obstacles", "predicted_shape",
           "reported_movers"]

#: chi-square 99 % bound with 2 degrees of freedom
_MANOEUVRE_NIS = 9.21
#: rectangle detections within this of a track's orientation are the same box seen again [rad]
_SAME_ORIENTATION = math.radians(12.0)
#: extents a track remembers are capped here (a box merged with a wall for a scan must not grow forever) [m]
_LARGEST_SIDE = 2.5
#: a box track's sides count as at least twice this (a person merged with a nearby object, or seen
#: edge-on, can come out as a thin rectangle) [m]
_SMALLEST_HALF_SIDE = 0.2
#: the most a predicted obstacle is grown by its position's uncertainty [m]
_LARGEST_PADDING = 0.25


#: points of an outline the tracker keeps for the vacated-space evidence (at most)
_OUTLINE_POINTS = 24
#: [m] across-bearing σ of an echo whose cone holds its track's predicted position: no information
_NO_BEARING_STD = 1.0
#: an echo places its object by its track's radius up to this (a box track's is half its length) [m]
_LARGEST_ECHO_RADIUS = 0.45


class _BoxFit(NamedTuple):
    box: tuple[float, tuple[float, float]]      # the track's box after this detection: yaw, extents
    seen: tuple[float, float]                   # the largest extents seen
    centre: np.ndarray                          # (2, 1)
    covariance: np.ndarray                      # (2, 2)
    axes: np.ndarray                            # columns: the detection's axes
    grown: np.ndarray | None                    # per axis, how much longer the box is than before (None: new box)
    sides: np.ndarray                           # per axis: +1 / -1 the upper / lower end hidden, else 0


def _is_box(track: Track) -> bool:
    """Whether a track is a box's: its detections mostly rectangles (a person's track may have a
    box from a scan that fitted one)."""
    return track.box is not None and track.rectangular >= 0.5


def _to_box(point: tuple[float, float], track: Track) -> float:
    """The distance from ``point`` to a box track's rectangle (its largest extents seen); 0 inside."""
    yaw, (length, width) = track.box
    dx, dy = point[0] - track.position[0], point[1] - track.position[1]
    c, s = math.cos(yaw), math.sin(yaw)
    return math.hypot(max(abs(c * dx + s * dy) - length / 2, 0.0), max(abs(c * dy - s * dx) - width / 2, 0.0))


@functools.lru_cache(maxsize=64)
def _motion_model(dt: float, acceleration_var: float) -> tuple[np.ndarray, np.ndarray]:
    """(F, Q) of the constant-velocity model over ``dt`` (scans come at a fixed rate: cached)."""
    transition = np.array([[1.0, dt, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, dt], [0.0, 0.0, 0.0, 1.0]])
    noise = Q_discrete_white_noise(dim=2, dt=dt, var=acceleration_var, block_size=2)
    transition.flags.writeable = noise.flags.writeable = False
    return transition, noise


@dataclass(frozen=True)
class TrackerParams:
    gate: float = param(0.6, "largest distance between a track's predicted position and its detection [m]")
    measurement_std: float = param(0.04, "standard deviation of a detection's position [m] ...")
    circle_fit_covariance: bool = param(False, "... or, for a fitted circle, its fit's covariance (a short arc "
                                               "places the centre less surely) ...")
    circle_std: float = param(0.01, "... plus this: a person is no perfect cylinder [m]")
    box_measurement_std: float = param(0.25, "... and of a rectangle's centre, which moves as the robot sees other "
                                             "parts of the box and its corners [m]")
    acceleration_std: float = param(0.3, "white-noise acceleration of the motion model [m/s^2]")
    initial_velocity_std: float = param(0.8, "velocity uncertainty of a new track [m/s]")
    confirm_hits: int = param(5, "detections before a track is confirmed (reported); the velocity from 3 "
                                     "detections of an object coming into view is often 0.5-1 m/s off")
    confirm_velocity_std: float = param(math.inf, "... and once its velocity is known this well (a box's centre "
                                                  "jumps as its corners come and go: its velocity from 5 scans can "
                                                  "be 1 m/s off; with circle_fit_covariance a person's is known at "
                                                  "once; docs/design.md: why it is off by default) [m/s]")
    reacquire_distance: float = param(1.0, "a lost track takes up a detection within its grown covariance and no "
                                           "farther than this from its prediction (after 2 s unseen its covariance "
                                           "spans metres, and it took another person's detection) [m]")
    max_misses: int = param(5, "scans without a detection a confirmed track is still reported (coasting)")
    lost_time: float = param(2.0, "a confirmed track unseen this long is deleted; until then it is kept (lost: "
                                  "not confirmed, but known), to take up its object again after an occlusion [s]")
    moving_speed: float = param(0.05, "a track becomes moving above this speed [m/s] (the SI hall's tables "
                                      "move at 0.08 and 0.1) ...")
    moving_evidence: int = param(2, "... once this many of its detections lay in free space an earlier scan saw "
                                    "through (a static box seen from a moving robot shows a drifting centre, "
                                    "but its points stay where the beams end) ...")
    vacated_evidence: bool = param(False, "... or came with a scan that saw through the track's outline of before "
                                          "(an object moving away, never in earlier free space, is moving too; "
                                          "docs/design.md: why it is off by default)")
    moving_distance: float = param(1.0, "... or, fed detections without their scans, once it is this far from "
                                        "where it was born [m]")
    evidence_lag: float = param(0.8, "the earlier scan for the free-space evidence is at least this old [s] ...")
    short_evidence_lag: float = param(0.3, "... or, a second one, this old (at most evidence_lag): a person behind "
                                           "a turning robot lies where the scans of 0.8 s before did not look [s]")
    evidence_fraction: float = param(0.3, "a detection is evidence when this share of its points lies in free space")
    box_depth: float = param(0.5, "a box seen by one face only so far is taken to be this deep, its centre half of "
                                  "it behind the face (trolleys, carts and tables are 0.4-0.8 m deep); 0: on the face [m]")
    static_speed: float = param(0.03, "a moving track becomes static below this speed [m/s]")
    sonars: bool = param(True, "feed the tracker the sonars' echoes with each laser scan (read by the callers: "
                               "fast mode, the tracker node, bench tracking): the sonars look behind the robot, "
                               "where the laser does not (a person walking up from behind)")

    def __post_init__(self) -> None:
        if min(self.gate, self.measurement_std, self.acceleration_std, self.initial_velocity_std, self.lost_time) <= 0:
            raise ValueError("gate, measurement_std, acceleration_std, initial_velocity_std and lost_time must be > 0")
        if self.confirm_hits < 1 or self.max_misses < 0:
            raise ValueError("need confirm_hits >= 1 and max_misses >= 0")
        if not 0 <= self.static_speed <= self.moving_speed:
            raise ValueError(f"need 0 <= static_speed <= moving_speed, got {self.static_speed}, {self.moving_speed}")
        if self.circle_std < 0 or self.reacquire_distance <= 0 or self.confirm_velocity_std <= 0:
            raise ValueError(f"need circle_std >= 0, reacquire_distance > 0 and confirm_velocity_std > 0, got "
                             f"{self.circle_std}, {self.reacquire_distance}, {self.confirm_velocity_std}")
        if self.box_depth < 0:
            raise ValueError(f"need box_depth >= 0, got {self.box_depth}")
        if self.short_evidence_lag <= 0:
            raise ValueError(f"need short_evidence_lag > 0, got {self.short_evidence_lag}")
        if self.moving_evidence < 1 or self.evidence_lag <= 0 or not 0 < self.evidence_fraction <= 1:
            raise ValueError(f"need moving_evidence >= 1, evidence_lag > 0 and 0 < evidence_fraction <= 1, got "
                             f"{self.moving_evidence}, {self.evidence_lag}, {self.evidence_fraction}")


@dataclass
class Track:
    id: int
    filter: KalmanFilter
    time: float                      # of the last predict / update [s]
    radius: float
    hits: int = 1
    misses: int = 0
    confirmed: bool = False
    moving: bool = False
    boost: float = field(default=1.0, repr=False)   # process-noise factor for the next step
    box: tuple[float, tuple[float, float]] | None = None   # a rectangle's yaw and extents (box_seen, box_depth)
    box_seen: tuple[float, float] = (0.0, 0.0)              # the largest extents seen [m]
    rectangular: float = 0.0       # the share of its recent laser detections fitted as rectangles (running mean)
    born: float = 0.0                                       # time of the first detection [s]
    origin: tuple[float, float] = (0.0, 0.0)                # position of the first detection [m]
    evidence: int = 0                                       # detections that lay in earlier free space
    seen: float = 0.0                                       # time of the last detection [s]
    # recent laser outlines (time, points): where the object was, for the vacated-space evidence
    outlines: deque[tuple[float, np.ndarray]] = field(default_factory=deque, repr=False)

    @property
    def position(self) -> tuple[float, float]:
        x = self.filter.x
        return float(x[0, 0]), float(x[2, 0])

    @property
    def velocity(self) -> tuple[float, float]:
        x = self.filter.x
        return float(x[1, 0]), float(x[3, 0])

    @property
    def position_covariance(self) -> np.ndarray:
        return self.filter.P[np.ix_((0, 2), (0, 2))]

    @property
    def velocity_covariance(self) -> np.ndarray:
        return self.filter.P[np.ix_((1, 3), (1, 3))]

    def predict_position(self, horizon: float) -> tuple[float, float]:
        """Where the constant-velocity model puts the obstacle ``horizon`` seconds from now."""
        (x, y), (vx, vy) = self.position, self.velocity
        return x + vx * horizon, y + vy * horizon


class Tracker:
    """Feed :meth:`update` each scan's detections (odom frame) with the scan's time."""

    def __init__(self, params: TrackerParams | None = None) -> None:
        self.params = params or TrackerParams()
        self.tracks: list[Track] = []
        self._next_id = 1
        self._views: deque[tuple[float, ScanView | SensorView]] = deque()   # recent scans, for the free-space evidence

    def reset(self) -> None:
        """Forget every track and scan (after a time jump or a reset of the robot's odometry)."""
        self.tracks = []
        self._views.clear()

    def _earlier_view(self, time: float, view: ScanView | SensorView | None) -> SensorView | None:
        """The newest kept scans at least ``evidence_lag`` and ``short_evidence_lag`` older than
        ``time``, taken together (a static surface lies in no earlier scan's free space, whatever
        its age); keeps ``view``."""
        p = self.params
        while len(self._views) > 1 and time - self._views[1][0] >= p.evidence_lag:
            self._views.popleft()
        earlier = tuple(next((v for t, v in reversed(self._views) if time - t >= lag), None)
                        for lag in (p.evidence_lag, min(p.short_evidence_lag, p.evidence_lag)))
        if view is not None:
            self._views.append((time, view))
        long, short = earlier
        scans = tuple(v for v in (long, None if short is long else short) if v is not None)
        return SensorView(scans) if scans else None

    @property
    def confirmed(self) -> list[Track]:
        """Confirmed tracks seen within the last ``max_misses`` scans (lost ones are not reported)."""
        p = self.params
        return [t for t in self.tracks if t.confirmed and t.misses <= p.max_misses]

    @property
    def known(self) -> list[Track]:
        """Confirmed tracks including the lost ones (unseen for more than ``max_misses`` scans,
        kept ``lost_time``): an object that went out of view, behind the robot or an occluder, is
        still where its prediction puts it."""
        return [t for t in self.tracks if t.confirmed]

    def _new_track(self, detection: Detection, time: float) -> Track:
        p = self.params
        kf = KalmanFilter(dim_x=4, dim_z=2)
        kf.x = np.array([[detection.position[0]], [0.0], [detection.position[1]], [0.0]])
        kf.P = np.diag([p.measurement_std ** 2, p.initial_velocity_std ** 2] * 2)
        kf.H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
        kf.R = np.eye(2) * p.measurement_std ** 2
        track = Track(self._next_id, kf, time, detection.radius, born=time, seen=time,
                      rectangular=float(detection.yaw is not None))
        centre, covariance = self._measured_centre(track, detection)
        kf.x[[0, 2]] = centre
        kf.P[np.ix_((0, 2), (0, 2))] = covariance
        track.origin = track.position
        track.confirmed = self._confirms(track, detection)
        self._remember_outline(track, time, detection)
        self._next_id += 1
        return track

    def _confirms(self, track: Track, detection: Detection) -> bool:
        """Whether ``detection``, just taken in, confirms the track: ``confirm_hits`` detections and
        its velocity's σ within ``confirm_velocity_std``. (An echo places its object only across a
        cone: behind the robot, where only the sonars look, an object is reported on its hits;
        the prediction's spread covers its velocity.)"""
        p = self.params
        return track.hits >= p.confirm_hits and \
            (_std(track.velocity_covariance) <= p.confirm_velocity_std or detection.cone > 0)

    def _measured_centre(self, track: Track, detection: Detection) -> tuple[np.ndarray, np.ndarray]:
        """The detection's centre (2 x 1) and its covariance (a rectangle's: :meth:`_box_fit`,
        whose extents the track then remembers). When the box shows more of itself, the track's
        position moves by the half of it first (:meth:`_reshape`)."""
        std = self.params.measurement_std
        if detection.cone > 0:
            return self._echo_centre(track, detection)
        if detection.yaw is None:
            covariance = np.eye(2) * std ** 2
            if detection.covariance is not None and self.params.circle_fit_covariance:
                covariance = detection.covariance + np.eye(2) * self.params.circle_std ** 2
            return np.array(detection.position).reshape(2, 1), covariance
        fit = self._box_fit(track, detection)
        track.box, track.box_seen = fit.box, fit.seen
        if fit.grown is not None:
            self._reshape(track, fit.centre, fit.axes, fit.grown, fit.sides)
        return fit.centre, fit.covariance

    def _box_fit(self, track: Track, detection: Detection) -> _BoxFit:
        """A rectangle detection's centre as the track would measure it, without changing the
        track. The centre moves along each axis where the track has shown the box longer than seen
        now, towards the side that may hide the rest (behind a nearer object, out of view, the
        far side of a box seen by one face); with both sides hidden it stays, uncertain by half
        the unseen length. The largest extents per orientation are remembered; a side never seen
        deeper than one face counts as ``box_depth`` deep."""
        same = track.box is not None and \
            abs((detection.yaw - track.box[0] + math.pi / 4) % (math.pi / 2) - math.pi / 4) <= _SAME_ORIENTATION
        yaw, largest = (track.box[0], track.box_seen) if same else (detection.yaw, detection.extent)
        # the same box may come with its axes named the other way round (yaw near 0 vs near pi/2)
        swapped = abs(detection.yaw - yaw) > math.pi / 4
        seen = detection.extent[::-1] if swapped else detection.extent
        largest = (min(max(largest[0], seen[0]), _LARGEST_SIDE), min(max(largest[1], seen[1]), _LARGEST_SIDE))
        # A side never seen deeper than one face has the assumed depth (a box is not a plane).
        size = tuple(max(e, self.params.box_depth) if e < ONE_FACE else e for e in largest)
        full = size[::-1] if swapped else size           # along the detection's axes
        c, s = math.cos(detection.yaw), math.sin(detection.yaw)
        axes = np.array([[c, -s], [s, c]])               # columns: the detection's axes
        shifts, sides, variances, box_std = [], [], [], self.params.box_measurement_std
        for whole, part, (lower_open, upper_open) in zip(full, detection.extent, detection.open_ends):
            unseen = max(whole - part, 0.0)
            sides.append(0.0 if lower_open == upper_open else 1.0 if upper_open else -1.0)
            shifts.append(sides[-1] * unseen / 2)
            variances.append(box_std ** 2 + ((whole / 2) ** 2 if lower_open and upper_open else 0.0))
        centre = (np.array(detection.position) + axes @ np.array(shifts)).reshape(2, 1)
        before = track.box[1] if same else None
        grown = None if before is None else np.array(full) - np.array(before[::-1] if swapped else before)
        return _BoxFit((yaw, size), largest, centre, axes @ np.diag(variances) @ axes.T, axes, grown, np.array(sides))

    @staticmethod
    def _reshape(track: Track, centre: np.ndarray, axes: np.ndarray, grown: np.ndarray, sides: np.ndarray) -> None:
        """A box seen longer than before along an axis (by ``grown``) had its centre placed up to half
        of that off: move the track's position by that much, velocity unchanged, so that the filter
        does not take the better-known shape for motion (a long cart coming into full view would
        otherwise get a speed of half its unseen length per scan). With one end of the axis seen
        and the other hidden (``sides``: +1 / -1, the hidden end the upper / lower one), the box is
        longer towards the hidden end: the centre moves that way. (Moved towards the measurement,
        a trolley coming out from behind a cart, its seen face growing at the trolley's own speed,
        had all its motion taken for shape: a speed of 0.03 m/s, against 0.2.) With both ends seen,
        or neither, towards ``centre``, by up to that much."""
        grown = np.maximum(grown, 0.0)
        if grown.any():
            position = track.filter.x[[0, 2]]
            along = (axes.T @ (centre - position))[:, 0]          # along the detection's axes
            moved = np.where(sides != 0, sides * grown / 2, np.clip(along, -grown / 2, grown / 2))
            track.filter.x[[0, 2]] = position + axes @ moved[:, None]

    def _echo_centre(self, track: Track, detection: Detection) -> tuple[np.ndarray, np.ndarray]:
        """A sonar echo's centre: the track's radius beyond the echo, at the track's (predicted)
        bearing clipped to the cone, uncertain by a quarter of that radius along that bearing
        (the echo may come off the object's flank); across it, as by a uniform spread over the
        cone's width there when it was clipped (or the track is new), else not known at all. An
        echo gives the distance, not the bearing: placed on the cone's axis, an object the cone
        sweeps across as the robot turns would run along with the axis (a person beside the
        turning robot got a track at 0.8 m/s running away from them)."""
        sensor = np.asarray(detection.sensor)
        axis = np.asarray(detection.position) - sensor
        axis /= max(float(np.hypot(*axis)), 1e-9)
        to_track = np.asarray(track.position) - sensor
        unclipped = math.atan2(axis[0] * to_track[1] - axis[1] * to_track[0], float(axis @ to_track))
        bearing = min(max(unclipped, -detection.cone), detection.cone)
        c, s = math.cos(bearing), math.sin(bearing)
        axis = np.array([c * axis[0] - s * axis[1], s * axis[0] + c * axis[1]])
        radius = min(max(track.radius, _SMALLEST_HALF_SIDE), _LARGEST_ECHO_RADIUS)
        distance = float(np.hypot(*(detection.outline[len(detection.outline) // 2] - sensor))) + radius
        along = max(self.params.measurement_std, radius / 4)
        across = max(self.params.measurement_std, distance * math.sin(detection.cone) / math.sqrt(3))
        if bearing == unclipped and track.hits > 1:
            # The track's own bearing is no measurement: fed back with the cone's spread as its σ,
            # it made the filter sure of a bearing no sensor had seen (0.4 m off, 3.5 σ, when the
            # laser saw the person again: no association, a new tentative track, a contact).
            across = _NO_BEARING_STD
        rotation = np.array([[axis[0], -axis[1]], [axis[1], axis[0]]])
        centre = sensor + distance * axis
        return centre.reshape(2, 1), rotation @ np.diag([along ** 2, across ** 2]) @ rotation.T

    def _remember_outline(self, track: Track, time: float, detection: Detection) -> None:
        if self.params.vacated_evidence and detection.cone == 0 and len(detection.outline):  # (an echo's arc is none)
            # a share of the points is what counts: a few dozen of them are enough to test
            track.outlines.append((time, detection.outline[::-(-len(detection.outline) // _OUTLINE_POINTS)]))

    def _vacated(self, track: Track, time: float, view: ScanView | SensorView | None) -> bool:
        """Whether ``view`` sees through ``evidence_fraction`` of the track's outline of at least
        ``evidence_lag`` (or ``short_evidence_lag``) before: the object has left where it was. The
        free-space evidence of an object moving away, whose points lie behind what earlier scans
        saw (a trolley going away from the robot is never in earlier free space); a static
        surface's earlier points are where the beams still end. Drops the outlines older than
        needed. (Outlines are kept with ``vacated_evidence`` only.)"""
        p, outlines = self.params, track.outlines
        while len(outlines) > 1 and time - outlines[1][0] >= p.evidence_lag:
            outlines.popleft()
        if view is None:
            return False
        for lag in (p.evidence_lag, min(p.short_evidence_lag, p.evidence_lag)):
            earlier = next((points for t, points in reversed(outlines) if time - t >= lag), None)
            if earlier is not None and view.seen_through(earlier).mean() >= p.evidence_fraction:
                return True
        return False

    def _predict(self, track: Track, time: float) -> None:
        dt = time - track.time
        if dt <= 0:
            return
        kf = track.filter
        kf.F, kf.Q = _motion_model(round(dt, 6), track.boost * self.params.acceleration_std ** 2)
        kf.predict()
        track.time, track.boost = time, 1.0

    def _distances(self, tracks: list[Track], detections: list[Detection]) -> np.ndarray:
        """Distances between the tracks' predicted positions and the detections' centres; a box
        track's (one whose detections are mostly rectangles) to a rectangle's centre as the track
        would place it (:meth:`_box_fit`): a trolley seen by one face lies half its remembered
        length behind it, farther than the gate from the face's own centre (the track then coasted
        on a velocity from before the trolley turned back, and a new, tentative track took the
        face)."""
        predicted = np.array([t.position for t in tracks])
        positions = np.array([d.position for d in detections])
        distances = np.hypot(*(predicted[:, None, :] - positions[None, :, :]).transpose(2, 0, 1))
        for i, track in enumerate(tracks):
            if not _is_box(track):
                continue
            for j, detection in enumerate(detections):
                if detection.yaw is not None and distances[i, j] <= self.params.gate + max(track.box[1]):
                    distances[i, j] = float(np.hypot(*(self._box_fit(track, detection).centre[:, 0] - predicted[i])))
        return distances

    def _mahalanobis2(self, tracks: list[Track], detections: list[Detection]) -> np.ndarray:
        """Squared Mahalanobis distances of the detections' centres under each track's predicted
        position covariance plus the detection's own (an echo's across its cone, where it does not
        place the object: an object gone behind the robot is picked up again by the sonars; a
        rectangle's as a box track places it); infinite beyond ``reacquire_distance``."""
        rows = []
        for track in tracks:
            row = []
            for detection in detections:
                if detection.cone > 0:
                    centre, covariance = self._echo_centre(track, detection)
                elif detection.yaw is not None and _is_box(track):
                    fit = self._box_fit(track, detection)
                    centre, covariance = fit.centre, fit.covariance
                else:
                    centre, covariance = np.array(detection.position).reshape(2, 1), track.filter.R
                offset = centre[:, 0] - np.array(track.position)
                row.append(float(offset @ np.linalg.solve(track.position_covariance + covariance, offset)))
            rows.append(row)
        return np.where(self._distances(tracks, detections) <= self.params.reacquire_distance, np.array(rows), np.inf)

    def _associate(self, rows: list[int], detections: list[Detection], taken: set[int], cost_of, gate: float
                   ) -> list[tuple[int, int]]:
        """(track index, detection index) pairs of least total cost within ``gate`` among the
        tracks ``rows`` and the detections not ``taken`` (which it extends)."""
        cols = [j for j in range(len(detections)) if j not in taken]
        if not rows or not cols:
            return []
        cost = cost_of([self.tracks[i] for i in rows], [detections[j] for j in cols])
        pairs = [(rows[r], cols[c]) for r, c in zip(*linear_sum_assignment(np.where(cost <= gate, cost, 1e6)))
                 if cost[r, c] <= gate]
        taken.update(c for _, c in pairs)
        return pairs

    def _one_per_object(self, detections: list[Detection]) -> list[Detection]:
        """The detections without the sonar echoes within ``gate`` of a laser detection, of a
        nearer echo or of the outline of a box track longer than ``gate``: an object at the edge
        of the laser's view is seen better by the laser, one behind the robot often echoes in two
        sonars, and the echo of a long box (a trolley's face) slides along it as the robot turns,
        farther than an association tolerates, which would give the box a speed it does not
        have; none of them must make a second track or move one. (A person's track may have a
        small box from a scan that fitted a rectangle: its echoes count.)"""
        kept = [d for d in detections if d.cone == 0]
        if len(kept) == len(detections):
            return detections
        gate = self.params.gate
        boxes = [t for t in self.tracks if t.box is not None and max(t.box[1]) > gate]
        for echo in sorted((d for d in detections if d.cone > 0), key=lambda d: math.dist(d.position, d.sensor)):
            if all(math.dist(echo.position, d.position) > gate for d in kept) and \
                    all(_to_box(echo.position, t) > gate for t in boxes):
                kept.append(echo)
        return kept

    def update(self, time: float, detections: list[Detection], view: ScanView | SensorView | None = None
               ) -> list[Track]:
        """Predict every track to ``time``, associate, correct, start and end tracks; returns the
        confirmed tracks. ``detections`` may mix the laser's and the sonars' (``sonar_detections``).
        ``view``, the scan (or the laser and sonars, :class:`SensorView`) the detections came from,
        gives the free-space evidence of motion and ends the unmatched tracks it sees through
        (nothing is where they were predicted). Raises ValueError for a time before the last update (reset first)."""
        p = self.params
        if self.tracks and time < max(t.time for t in self.tracks):
            raise ValueError(f"tracker time went back from {max(t.time for t in self.tracks):.3f} to {time:.3f} s "
                             f"(reset the tracker after a time jump)")
        earlier = self._earlier_view(time, view)
        for track in self.tracks:
            self._predict(track, time)
        detections = self._one_per_object(detections)
        # Tracks seen lately take their detections first (nearest within the gate); a lost track
        # then takes a detection left over within its predicted covariance, which has grown with
        # the time it was unseen: the object back from behind an occluder keeps its id and velocity.
        active = [i for i, t in enumerate(self.tracks) if t.misses <= p.max_misses]
        lost = [i for i, t in enumerate(self.tracks) if t.misses > p.max_misses]
        matched_tracks, matched_detections = set(), set()
        for row, col in self._associate(active, detections, matched_detections, self._distances, p.gate) + \
                self._associate(lost, detections, matched_detections, self._mahalanobis2, _MANOEUVRE_NIS):
            track, detection = self.tracks[row], detections[col]
            kf = track.filter
            kf.update(*self._measured_centre(track, detection))
            if (kf.y.T @ kf.SI @ kf.y).item() > _MANOEUVRE_NIS:
                track.boost = 10.0
            if detection.cone == 0:         # (an echo says nothing of the object's size)
                track.radius = 0.8 * track.radius + 0.2 * detection.radius
                track.rectangular = 0.8 * track.rectangular + 0.2 * (detection.yaw is not None)
            track.hits += 1
            track.confirmed = track.confirmed or self._confirms(track, detection)
            track.misses = 0
            track.seen = time
            # (an echo's surface lies anywhere on its arc: all of it must have been free)
            needed = 1.0 if detection.cone > 0 else p.evidence_fraction
            # (an echo is no laser outline to compare, and the wide sonar cones are no laser view)
            vacated = p.vacated_evidence and detection.cone == 0 and self._vacated(track, time, view)
            if vacated or earlier is not None and len(detection.outline) and \
                    earlier.seen_through(detection.outline).mean() >= needed:
                track.evidence += 1
            self._remember_outline(track, time, detection)
            matched_tracks.add(row)
        survivors = []
        for i, track in enumerate(self.tracks):
            if i not in matched_tracks:
                track.misses += 1
            # A tentative track that missed once is clutter; a confirmed one is kept lost_time,
            # unless the scan sees through where it should be.
            if track.misses > 0 and (track.hits < p.confirm_hits or time - track.seen > p.lost_time or
                                     view is not None and view.seen_through(np.array([track.position]))[0]):
                continue
            if i in matched_tracks:     # (an unseen track's prediction is no evidence of its motion)
                speed = math.hypot(*track.velocity)
                travelled = math.hypot(track.position[0] - track.origin[0], track.position[1] - track.origin[1])
                evident = track.evidence >= p.moving_evidence if view is not None else travelled >= p.moving_distance
                track.moving = speed >= p.static_speed if track.moving else speed > p.moving_speed and evident
            survivors.append(track)
        self.tracks = survivors + [self._new_track(d, time) for j, d in enumerate(detections)
                                   if j not in matched_detections]
        return self.confirmed


def _std(covariance: np.ndarray) -> float:
    """The standard deviation along an average direction of a 2 x 2 covariance."""
    return math.sqrt(max(float(np.trace(covariance)) / 2, 0.0))


def predicted_shape(radius: float, box: tuple[float, tuple[float, float]] | None,
                    position_covariance: np.ndarray, velocity_covariance: np.ndarray
                    ) -> tuple[float, float, float, float, float]:
    """How the navigator predicts a track's outline (see :class:`~sinav_core.planner.MovingObstacles`):
    (yaw, half length, half width, radius, spread) — a box track as its rectangle of the largest
    extents seen, its sides at least ``_SMALLEST_HALF_SIDE``, any other as its circle; grown by the
    position's standard deviation up to ``_LARGEST_PADDING`` (a track unseen for a while is less
    sure), and over time by the velocity's (``spread``)."""
    padding = min(_std(position_covariance), _LARGEST_PADDING)
    spread = _std(velocity_covariance)
    if box is None:
        return 0.0, 0.0, 0.0, radius + padding, spread
    yaw, (length, width) = box
    return yaw, max(length / 2, _SMALLEST_HALF_SIDE), max(width / 2, _SMALLEST_HALF_SIDE), padding, spread


def _f32(value: float) -> float:
    return float(np.float32(value))


class TrackReport(NamedTuple):
    """A track as a sinav_msgs/TrackedObstacle reports it, its float32 fields rounded as the
    message stores them: what the tracker node publishes, a bag records and a replay reads back,
    so that predictions made from a report are the same in every one of them."""

    id: int
    x: float
    y: float
    vx: float
    vy: float
    position_covariance: tuple[float, float, float, float]   # 2 x 2, row-major
    velocity_covariance: tuple[float, float, float, float]
    radius: float
    moving: bool
    hits: int
    box_yaw: float                   # a box track: its orientation and largest extents; 0 for a round one
    box_length: float
    box_width: float
    unseen: float                    # [s] since its last detection

    @classmethod
    def of(cls, track: Track) -> "TrackReport":
        (x, y), (vx, vy) = track.position, track.velocity
        yaw, (length, width) = track.box if track.box is not None else (0.0, (0.0, 0.0))
        return cls(track.id, x, y, vx, vy, tuple(map(_f32, track.position_covariance.ravel())),
                   tuple(map(_f32, track.velocity_covariance.ravel())), _f32(track.radius), track.moving,
                   track.hits, _f32(yaw), _f32(length), _f32(width), _f32(track.time - track.seen))

    @classmethod
    def of_message(cls, o) -> "TrackReport":
        """From a TrackedObstacle message (rospy's or a bag's: the same fields)."""
        return cls(int(o.id), float(o.position.x), float(o.position.y), float(o.velocity.x), float(o.velocity.y),
                   tuple(map(_f32, o.position_covariance)), tuple(map(_f32, o.velocity_covariance)),
                   _f32(o.radius), bool(o.moving), int(o.hits), _f32(o.box_yaw), _f32(o.box_length),
                   _f32(o.box_width), _f32(o.unseen))


#: A tracker report: the time of its scan and the tracks (``NavStack.track_reports``, /sinav/tracks).
Tracks = tuple[float, list[TrackReport]]


def reported_movers(time: float, reports: list[TrackReport]) -> MovingObstacles:
    """The moving obstacles of tracks reported at ``time`` (a message's stamp), as the navigator
    and the shared intelligence predict them (:func:`predicted_shape`)."""
    rows = []
    for r in (r for r in reports if r.moving):
        box = (r.box_yaw, (r.box_length, r.box_width)) if r.box_length > 0 else None
        rows.append((r.x, r.y, r.vx, r.vy,
                     *predicted_shape(r.radius, box, np.asarray(r.position_covariance, dtype=float).reshape(2, 2),
                                      np.asarray(r.velocity_covariance, dtype=float).reshape(2, 2))))
    return MovingObstacles.of(time, rows)


def moving_obstacles(tracks: list[Track], time: float) -> MovingObstacles:
    """The moving ones among ``tracks`` as the navigator predicts them (:func:`predicted_shape`),
    all moved on to ``time``."""
    rows = []
    for track in (t for t in tracks if t.moving):
        (x, y), (vx, vy) = track.position, track.velocity
        ahead = time - track.time
        rows.append((x + vx * ahead, y + vy * ahead, vx, vy,
                     *predicted_shape(track.radius, track.box, track.position_covariance, track.velocity_covariance)))
    return MovingObstacles.of(time, rows)
