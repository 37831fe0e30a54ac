"""SE(2) helpers: composition and inverse are consistent, angles wrap, quaternions round-trip."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sinav_sim.se2 import compose, inverse, path_length, quaternion_to_yaw, relative, wrap_angle, yaw_to_quaternion


def test_compose_then_relative_is_identity():
    a, b = (1.0, -2.0, 0.7), (0.3, 0.4, -2.0)
    world = compose(a, b)
    back = relative(a, world)
    assert back[:2] == pytest.approx(b[:2])
    assert wrap_angle(back[2] - b[2]) == pytest.approx(0.0, abs=1e-12)
    zero = compose(a, inverse(a))
    assert zero[:2] == pytest.approx((0.0, 0.0), abs=1e-12)


def test_compose_rotates_the_offset():
    x, y, yaw = compose((1.0, 1.0, math.pi / 2), (1.0, 0.0, 0.0))
    assert (x, y) == pytest.approx((1.0, 2.0))
    assert yaw == pytest.approx(math.pi / 2)


def test_wrap_angle_scalars_and_arrays():
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-3 * math.pi / 2) == pytest.approx(math.pi / 2)
    assert isinstance(wrap_angle(0.5), float)
    np.testing.assert_allclose(wrap_angle(np.array([0.0, 2 * math.pi + 0.1])), [0.0, 0.1], atol=1e-12)


@pytest.mark.parametrize("yaw", [-3.0, -1.0, 0.0, 0.5, 3.1])
def test_quaternion_round_trip(yaw):
    q = yaw_to_quaternion(yaw)
    assert sum(v * v for v in q) == pytest.approx(1.0)
    assert quaternion_to_yaw(*q) == pytest.approx(yaw)


def test_path_length():
    assert path_length([[0, 0], [3, 4], [3, 5]]) == pytest.approx(6.0)
    assert path_length([[1, 1]]) == 0.0


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("low, high", [(-math.pi, math.pi), (-3 * math.pi, 3 * math.pi - 1e-3), (-20.0, 20.0)])
def test_wrap_angle_arrays_are_bit_identical_to_the_remainder_formula(dtype, low, high):
    angles = np.random.default_rng(0).uniform(low, high, 50_000).astype(dtype)
    angles[:3] = [-math.pi, math.pi, 0.0]
    expected = (angles + math.pi) % (2 * math.pi) - math.pi
    wrapped = wrap_angle(angles)
    assert wrapped.dtype == expected.dtype
    assert np.array_equal(wrapped.view(np.uint8), expected.view(np.uint8))
