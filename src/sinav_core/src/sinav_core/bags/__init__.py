"""Bags: the typestore for rosbags and the topics that make a sinav run."""

from sinav_core.bags.topics import INPUT_TOPICS, OUTPUT_TOPICS, RUN_TOPICS
from sinav_core.bags.typestore import EXTRA_PACKAGES, sinav_typestore

__all__ = ["EXTRA_PACKAGES", "INPUT_TOPICS", "OUTPUT_TOPICS", "RUN_TOPICS", "sinav_typestore"]
