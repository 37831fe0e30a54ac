"""Moving-obstacle tracking: laser-scan detections and a multi-object constant-velocity Kalman
tracker (docs/design.md, "Tracking")."""

from sinav_core.tracking.detection import Detection, DetectionParams, scan_detections
from sinav_core.tracking.tracker import Track, Tracker, TrackerParams

__all__ = ["Detection", "DetectionParams", "Track", "Tracker", "TrackerParams", "scan_detections"]
