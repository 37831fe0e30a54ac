"""World files: the shipped ones are valid and believable; invalid ones get precise errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from sinav_sim.geometry import Scene
from sinav_sim.robot import RobotParams
from sinav_sim.simulator import Simulator
from sinav_sim.world import WorldError, load_world, parse_world, shipped_worlds

DESIGNED = {"office", "static_1", "static_2", "static_3", "dynamic_1", "dynamic_2", "si_experiment"}


def test_all_designed_worlds_ship():
    assert set(shipped_worlds()) >= DESIGNED


@pytest.mark.parametrize("name", sorted(DESIGNED))
def test_shipped_world_is_usable(name):
    world = load_world(name)
    sim = Simulator(world, seed=1)
    start = sim.pose
    assert sim.scene.clearance(np.array([start[:2]]))[0][0] >= RobotParams.radius
    assert world.is_dynamic == name.startswith("dynamic") or name == "si_experiment"
    # The start sits inside walls: (nearly) every laser beam hits something within 10 m.
    assert np.isfinite(sim.laser_scan().ranges).mean() > 0.9
    if name.startswith(("static", "dynamic")):
        # Test worlds surround the start with obstacles inside the 4 x 4 m local window.
        centers = [s.center for s in (*world.boxes, *world.circles) if not s.name.startswith("wall")]
        centers += [m.path[0] for m in world.moving]
        near = [c for c in centers if math.hypot(c[0] - start.x, c[1] - start.y) < 2.5]
        assert len(near) >= 4, near


def test_si_experiment_has_seven_reachable_targets():
    world = load_world("si_experiment")
    assert len(world.targets) == 7
    scene = Scene(world)
    clearance, _ = scene.clearance(np.array(world.targets))
    assert np.all(clearance >= 0.4), clearance


def test_office_dynamic_is_office_with_people_clear_of_furniture():
    office, dynamic = load_world("office"), load_world("office_dynamic")
    assert (dynamic.boxes, dynamic.circles, dynamic.start, dynamic.goal) == \
        (office.boxes, office.circles, office.start, office.goal)
    assert len(dynamic.moving) == 3 and not office.is_dynamic
    # Each person's whole path keeps clear of the static furniture (they walk, not push).
    scene = Scene(office)
    for person in dynamic.moving:
        (x0, y0), (x1, y1) = person.path
        points = np.stack([np.linspace(x0, x1, 50), np.linspace(y0, y1, 50)], axis=1)
        assert scene.clearance(points)[0].min() > 0.25, person.name


def test_any_path_works(tmp_path):
    document = {"name": "mine", "boxes": [{"center": [1, 0], "size": [0.5, 0.5]}], "start": {"center": [0, 0]}}
    path = tmp_path / "held_out.yaml"
    path.write_text(yaml.safe_dump(document))
    world = load_world(str(path))
    assert world.name == "mine" and world.boxes[0].name == "box_0"


@pytest.mark.parametrize("document, message", [
    ({"boxes": []}, "missing required field 'start'"),
    ({"start": {"center": [0, 0]}, "boxes": [{"center": [1, 1]}]}, "boxes[0]: missing required field 'size'"),
    ({"start": {"center": [0, 0]}, "boxes": [{"center": [1, "a"], "size": [1, 1]}]},
     "boxes[0], field 'center'[1]: expected a finite number, got 'a'"),
    ({"start": {"center": [0, 0]}, "cylinders": [{"center": [1, 1], "radius": -1}]},
     "cylinders[0], field 'radius': must be > 0"),
    ({"start": {"center": [0, 0]}, "boxes": [{"center": [1, 1], "size": [1, 1], "colour": "red"}]},
     "boxes[0]: unknown field(s) ['colour']"),
    ({"start": {"center": [0, 0]}, "moving": [{"shape": "cylinder", "radius": 0.2, "path": [[0, 0], [1, 0]],
                                               "speed": 0.3, "mode": "bounce"}]},
     "moving[0], field 'mode': expected 'loop' or 'pingpong', got 'bounce'"),
    ({"start": {"center": [0, 0]}, "moving": [{"shape": "cone", "path": [[0, 0], [1, 0]], "speed": 1}]},
     "moving[0], field 'shape'"),
    ({"start": {"center": [0, 0]}, "moving": [{"shape": "box", "size": [1, 1], "path": [[0, 0]], "speed": 1}]},
     "moving[0], field 'path': expected a list of at least 2 entries"),
    ({"start": {"center": [0, 0]}, "moving": [{"shape": "box", "path": [[0, 0], [1, 0]], "speed": 1}]},
     "moving[0], field 'size': required for shape 'box'"),
    ({"start": {"center": [0, 0]}, "moving": [{"shape": "cylinder", "radius": 0.2, "size": [1, 1],
                                               "path": [[0, 0], [1, 0]], "speed": 1}]},
     "moving[0], field 'size': not for shape 'cylinder'"),
    ({"start": {"center": [0, 0]}, "boxes": [{"center": [1, 1], "size": [1, 0]}]},
     "boxes[0], field 'size'[1]: must be > 0, got 0"),
    ({"start": {"center": [0, 0], "size": [1]}}, "start, field 'size': expected a list of 2 values, got [1]"),
    ({"start": {"center": [0, 0]}, "targets": [[0, float("nan")]]}, "field 'targets'[0][1]: expected a finite number"),
    ({"start": {"center": [0, 0]}, "walls": [{"from": [0, 0], "to": [0, 0]}]}, "walls[0]: wall 'from' and 'to'"),
    ({"start": {"center": [0, 0]}, "cylinders": [{"name": "a", "center": [1, 1], "radius": 1},
                                                  {"name": "a", "center": [3, 1], "radius": 1}]},
     "names must be unique, repeated: ['a']"),
    ({"start": {"center": [0, 0], "yaw": [1, 0]}}, "start, field 'yaw': range must be [min, max]"),
    ([1, 2], "expected a mapping, got list"),
    ({"start": {"center": [0, 0]}, "boxes": [[1, 1]]}, "boxes[0]: expected a mapping, got list"),
])
def test_validation_errors_name_file_entry_and_field(tmp_path, document, message):
    path = tmp_path / "broken.yaml"
    path.write_text(yaml.safe_dump(document))
    with pytest.raises(WorldError) as error:
        load_world(str(path))
    assert str(path) in str(error.value)
    assert message in str(error.value)


def test_unknown_world_and_bad_yaml(tmp_path):
    with pytest.raises(WorldError, match="world 'atlantis' not found"):
        load_world("atlantis")
    bad = tmp_path / "bad.yaml"
    bad.write_text("start: {center: [0, 0]\n")
    with pytest.raises(WorldError, match="not valid YAML"):
        load_world(str(bad))


def test_moving_obstacle_paths():
    world = parse_world({"start": {"center": [0, 0]}, "moving": [
        {"name": "loop", "shape": "cylinder", "radius": 0.1, "path": [[0, 0], [2, 0], [2, 2]], "speed": 1.0,
         "mode": "loop"},
        {"name": "pp", "shape": "cylinder", "radius": 0.1, "path": [[0, 0], [2, 0]], "speed": 1.0,
         "mode": "pingpong"}]}, "inline")
    loop, pingpong = world.moving
    assert loop.position(1.0) == pytest.approx((1.0, 0.0))
    assert loop.position(3.0) == pytest.approx((2.0, 1.0))
    # The loop closes from (2, 2) back to (0, 0): total length 4 + 2*sqrt(2).
    total = 4 + 2 * math.sqrt(2)
    assert loop.position(total) == pytest.approx((0.0, 0.0))
    assert loop.position(4 + math.sqrt(2)) == pytest.approx((1.0, 1.0))
    assert pingpong.position(1.5) == pytest.approx((1.5, 0.0))
    assert pingpong.position(2.5) == pytest.approx((1.5, 0.0))
    assert pingpong.position(4.0) == pytest.approx((0.0, 0.0))
