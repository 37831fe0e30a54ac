"""A node's parameters as a typed parameter set (:mod:`sinav_core.params`): the dataclass (or a
base set) holds the defaults, the parameter server overrides them, and a wrong value stops the
node with a message naming the namespace and the parameter."""

from __future__ import annotations

import dataclasses
from typing import TypeVar

import rospy

from sinav_core.params import from_mapping, to_mapping

__all__ = ["params_at", "private_params"]

T = TypeVar("T")


def params_at(cls: type[T], namespace: str, base: T | None = None) -> T:
    """``cls`` from the parameters ``NAMESPACE/FIELD`` of its field names (move_base's namespaces,
    e.g. ``/move_base/local_costmap``) over ``base`` (default: the dataclass's defaults)."""
    values = to_mapping(base) if base is not None else {}
    for field in dataclasses.fields(cls):
        key = f"{namespace.rstrip('/')}/{field.name}"
        if rospy.has_param(key):
            values[field.name] = rospy.get_param(key)
    return from_mapping(cls, values, f"{namespace} parameters")


def private_params(cls: type[T], base: T | None = None) -> T:
    """``cls`` from the node's private parameters of the same names (unset ones keep the defaults)."""
    return params_at(cls, rospy.get_name(), base)
