"""A node's ``~`` parameters as a typed parameter set (:mod:`sinav_core.params`): the dataclass
holds the defaults, the parameter server overrides them, and a wrong value stops the node with a
message naming the parameter."""

from __future__ import annotations

import dataclasses
from typing import TypeVar

import rospy

from sinav_core.params import from_mapping

__all__ = ["private_params"]

T = TypeVar("T")


def private_params(cls: type[T]) -> T:
    """``cls`` from the node's private parameters of the same names (unset ones keep their defaults)."""
    names = [f.name for f in dataclasses.fields(cls)]
    values = {name: rospy.get_param(f"~{name}") for name in names if rospy.has_param(f"~{name}")}
    return from_mapping(cls, values, f"{rospy.get_name()} ~parameters")
