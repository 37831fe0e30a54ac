"""Bags: the typestore for rosbags, the topics that make a sinav run, and the fast-mode recorder."""

from sinav_core.bags.recorder import PARTIAL_SUFFIX, RECORDED_TYPES, BagError, BagRecorder, stamp_ns
from sinav_core.bags.topics import INPUT_TOPICS, OUTPUT_TOPICS, RUN_TOPICS
from sinav_core.bags.typestore import EXTRA_PACKAGES, sinav_typestore

__all__ = ["EXTRA_PACKAGES", "INPUT_TOPICS", "OUTPUT_TOPICS", "PARTIAL_SUFFIX", "RECORDED_TYPES", "RUN_TOPICS",
           "BagError", "BagRecorder", "sinav_typestore", "stamp_ns"]
