"""Bags: the typestore for rosbags, and (later) recording, inspection, replay and offline training."""

from sinav_core.bags.typestore import EXTRA_PACKAGES, sinav_typestore

__all__ = ["EXTRA_PACKAGES", "sinav_typestore"]
