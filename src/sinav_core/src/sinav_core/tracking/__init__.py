"""Moving-obstacle tracking: laser-scan detections and a multi-object constant-velocity Kalman
tracker (docs/design.md, "Tracking")."""

from sinav_core.tracking.detection import Detection, DetectionParams, ScanView, scan_detections
from sinav_core.tracking.tracker import (Track, Tracker, TrackerParams, TrackReport, Tracks, moving_obstacles,
                                         predicted_shape, reported_movers)

__all__ = ["Detection", "DetectionParams", "ScanView", "Track", "TrackReport", "Tracker", "TrackerParams", "Tracks",
           "moving_obstacles", "predicted_shape", "reported_movers", "scan_detections"]
