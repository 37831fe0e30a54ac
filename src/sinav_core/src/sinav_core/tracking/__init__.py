"""Moving-obstacle tracking: laser-scan and sonar detections and a multi-object constant-velocity
Kalman tracker (docs/design.md, "Tracking")."""

from sinav_core.tracking.detection import (ConeView, Detection, DetectionParams, ScanView, SensorView, SonarReading,
                                           scan_detections, sonar_detections)
from sinav_core.tracking.tracker import (Track, Tracker, TrackerParams, TrackReport, Tracks, moving_obstacles,
                                         predicted_shape, reported_movers)

__all__ = ["ConeView", "Detection", "DetectionParams", "ScanView", "SensorView", "SonarReading", "Track", "TrackReport", "Tracker",
           "TrackerParams", "Tracks", "moving_obstacles", "predicted_shape", "reported_movers", "scan_detections",
           "sonar_detections"]
