"""The shared-intelligence system against thesis §4.1-4.2: the user's intent (u_i for LEFT, RIGHT and
chained commands, ageing after command_lifetime, NONE, unknown values), the RL attractor, the whole
decision (SharedIntelligence.decide), the subgoal hand-over's hysteresis, the simulated user's rule
and noise, and SIParams through the typed loader. Hand-made grids; every test is fast."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sinav_core.params import ParamsError, from_mapping
from sinav_core.costgrid import CostGrid
from sinav_core.si.params import SIParams, UserParams
from sinav_core.si.system import Command, SharedIntelligence, SubgoalHandover, UserIntent
from sinav_core.si.user import SimulatedUser

P = SIParams()
ROBOT = (1.0, 2.0, 0.3)


def ahead(robot, angle: float, distance: float = P.user_distance) -> tuple[float, float]:
    return robot[0] + distance * math.cos(angle), robot[1] + distance * math.sin(angle)


# --- user intent ------------------------------------------------------------------------------

def test_without_a_command_u_i_is_straight_ahead_and_inactive():
    intent = UserIntent(P)
    assert not intent.active(0.0)
    assert intent.goal(0.0, ROBOT) == pytest.approx(ahead(ROBOT, 0.3))


@pytest.mark.parametrize("command, turn", [(Command.LEFT, math.pi / 4), (Command.RIGHT, -math.pi / 4)])
def test_a_command_puts_u_i_at_d_u_rotated_45_degrees(command, turn):
    intent = UserIntent(P)
    intent.on_command(command, 10.0, ROBOT)
    assert intent.active(10.0)
    assert intent.goal(10.5, ROBOT) == pytest.approx(ahead(ROBOT, 0.3 + turn))


def test_left_then_left_while_live_turns_90_degrees():
    intent = UserIntent(P)
    intent.on_command(Command.LEFT, 0.0, ROBOT)
    intent.on_command(Command.LEFT, 1.0, ROBOT)
    assert intent.goal(1.0, ROBOT) == pytest.approx(ahead(ROBOT, 0.3 + math.pi / 2))


def test_left_then_right_while_live_points_back_along_the_first_heading():
    intent = UserIntent(P)
    intent.on_command(Command.LEFT, 0.0, (0.0, 0.0, 0.3))
    intent.on_command(Command.RIGHT, 1.0, ROBOT)
    assert intent.goal(1.0, ROBOT) == pytest.approx(ahead(ROBOT, 0.3))


def test_a_second_command_after_the_first_aged_out_turns_from_the_current_heading():
    intent = UserIntent(P)
    intent.on_command(Command.LEFT, 0.0, (0.0, 0.0, 0.0))
    later = P.command_lifetime + 1.0
    intent.on_command(Command.LEFT, later, ROBOT)
    assert intent.goal(later, ROBOT) == pytest.approx(ahead(ROBOT, 0.3 + math.pi / 4))


def test_u_i_follows_the_robot_along_the_commanded_direction():
    intent = UserIntent(P)
    intent.on_command(Command.LEFT, 0.0, (0.0, 0.0, 0.0))
    moved = (3.0, -1.0, 1.2)
    assert intent.goal(1.0, moved) == pytest.approx(ahead(moved, math.pi / 4))


def test_a_command_is_active_before_its_lifetime_and_inactive_after():
    intent = UserIntent(P)
    intent.on_command(Command.LEFT, 5.0, ROBOT)
    assert intent.active(5.0 + P.command_lifetime - 0.01)
    assert not intent.active(5.0 + P.command_lifetime + 0.01)
    assert intent.goal(5.0 + P.command_lifetime + 0.01, ROBOT) == pytest.approx(ahead(ROBOT, 0.3))


def test_none_changes_nothing():
    intent = UserIntent(P)
    intent.on_command(Command.NONE, 0.0, ROBOT)
    assert not intent.active(0.0)
    intent.on_command(Command.LEFT, 0.0, ROBOT)
    intent.on_command(Command.NONE, 3.0, ROBOT)              # no refresh of the command's age
    assert intent.command is Command.LEFT
    assert intent.goal(3.0, ROBOT) == pytest.approx(ahead(ROBOT, 0.3 + math.pi / 4))
    assert not intent.active(P.command_lifetime + 0.5)


@pytest.mark.parametrize("value", [3, -1, 255, "left"])
def test_an_unknown_command_raises_naming_the_valid_values(value):
    with pytest.raises(ValueError, match=r"0 \(NONE\), 1 \(LEFT\), 2 \(RIGHT\)"):
        UserIntent(P).on_command(value, 0.0, ROBOT)


@pytest.mark.parametrize("value", [1.5, 2.9, True])
def test_a_non_integral_command_raises(value):
    with pytest.raises(ValueError):
        UserIntent(P).on_command(value, 0.0, ROBOT)


# --- the decision -----------------------------------------------------------------------------

RES, N = 0.05, 80                        # a 4 x 4 m window: every cell within d_max = 1.8 m of the centre
ORIGIN = (-2.0, -2.0)
CENTRE = (0.025, 0.025, 0.0)             # a cell centre, so the row straight ahead holds cell centres


def costmap(values: np.ndarray) -> CostGrid:
    """The window with these published values (100: lethal)."""
    return CostGrid.from_occupancy(values.ravel(), N, N, RES, ORIGIN)


def empty_grid() -> CostGrid:
    return costmap(np.zeros((N, N), dtype=int))


def bearing(robot, point) -> float:
    return math.atan2(point[1] - robot[1], point[0] - robot[0]) - robot[2]


def test_no_obstacles_no_command_puts_the_subgoal_straight_ahead_at_d_min():
    decision = SharedIntelligence(P).decide(empty_grid(), CENTRE, 0.0)
    x, y, yaw = decision.subgoal
    assert y == pytest.approx(CENTRE[1], abs=1e-6)
    assert P.d_min <= x - CENTRE[0] <= P.d_min + RES + 1e-6  # the nearest cell at >= d_min
    assert yaw == pytest.approx(0.0, abs=1e-6)
    assert decision.command is Command.NONE
    assert decision.active == ("obstacle", "distance", "direction")


@pytest.mark.parametrize("heading", [math.pi / 2, -3 * math.pi / 4])
def test_subgoal_follows_the_heading_and_its_yaw_points_from_the_robot(heading):
    robot = (CENTRE[0], CENTRE[1], heading)
    x, y, yaw = SharedIntelligence(P).decide(empty_grid(), robot, 0.0).subgoal
    assert math.hypot(x - robot[0], y - robot[1]) == pytest.approx(P.d_min, abs=2 * RES)
    assert math.atan2(y - robot[1], x - robot[0]) == pytest.approx(heading, abs=0.07)
    assert yaw == pytest.approx(math.atan2(y - robot[1], x - robot[0]), abs=1e-9)


def test_left_moves_the_subgoal_to_the_left_and_activates_the_user_policy():
    si = SharedIntelligence(P)
    si.command(Command.LEFT, 0.0, CENTRE)
    decision = si.decide(empty_grid(), CENTRE, 0.2)
    assert bearing(CENTRE, decision.subgoal) > math.radians(10)
    assert decision.command is Command.LEFT
    assert decision.active == ("obstacle", "distance", "direction", "user")
    assert decision.intent == pytest.approx(ahead(CENTRE, math.pi / 4))


def test_right_moves_the_subgoal_to_the_right():
    si = SharedIntelligence(P)
    si.command(Command.RIGHT, 0.0, CENTRE)
    assert bearing(CENTRE, si.decide(empty_grid(), CENTRE, 0.2).subgoal) < -math.radians(10)


def test_an_aged_command_no_longer_shapes_the_decision():
    si = SharedIntelligence(P)
    si.command(Command.LEFT, 0.0, CENTRE)
    decision = si.decide(empty_grid(), CENTRE, P.command_lifetime + 0.2)
    assert decision.subgoal[1] == pytest.approx(CENTRE[1], abs=1e-6)
    assert decision.command is Command.NONE
    assert "user" not in decision.active
    assert np.all(decision.grids["user"] == 1.0)


def test_every_grid_is_in_zero_one_and_the_fused_grid_sums_to_one():
    values = np.zeros((N, N), dtype=int)
    values[40:50, 60:62] = 100                               # a box 1.5 m ahead
    si = SharedIntelligence(P)
    si.command(Command.RIGHT, 0.0, CENTRE)
    decision = si.decide(costmap(values), CENTRE, 0.5)
    assert set(decision.grids) == {"obstacle", "distance", "direction", "user", "rl", "fused"}
    for name, g in decision.grids.items():
        assert g.shape == (N, N), name
        assert float(g.min()) >= 0.0 and float(g.max()) <= 1.0, name
    assert float(decision.grids["fused"].sum()) == pytest.approx(1.0, abs=1e-4)
    assert decision.fused_max == pytest.approx(float(decision.grids["fused"].max()), rel=1e-5)


def test_the_subgoal_is_not_placed_behind_a_closed_wall():
    values = np.zeros((N, N), dtype=int)
    values[:, 58] = 100                                      # a wall across the window, 1.0 m ahead
    decision = SharedIntelligence(P).decide(costmap(values), CENTRE, 0.0)
    assert decision.subgoal[0] < 0.925 - P.safety_radius


def test_no_free_cell_gives_no_subgoal():
    values = np.full((N, N), 100)                            # everything lethal
    decision = SharedIntelligence(P).decide(costmap(values), CENTRE, 0.0)
    assert decision.subgoal is None
    assert np.all(decision.grids["fused"] == 0.0)


def _shipped_rl():
    from sinav_core.ddpg.policy import SHIPPED_POLICY, load_agent
    from sinav_core.si.system import RLProposal

    return RLProposal(load_agent(SHIPPED_POLICY))


def _assert_gaussian_around(grid, target, sigma):
    for row, col in [(40, 40), (35, 45), (50, 30), (60, 62)]:
        x, y = ORIGIN[0] + (col + 0.5) * RES, ORIGIN[1] + (row + 0.5) * RES
        expected = math.exp(-((x - target[0]) ** 2 + (y - target[1]) ** 2) / (2 * sigma ** 2))
        assert grid[row, col] == pytest.approx(expected, rel=1e-4, abs=1e-7)


def test_rl_grid_is_a_gaussian_around_robot_plus_action_and_its_goal_is_u_i():
    params = SIParams(rl_reach=0.0)                      # the thesis' placement
    si = SharedIntelligence(params, rl=_shipped_rl())
    si.command(Command.LEFT, 0.0, CENTRE)
    decision = si.decide(empty_grid(), CENTRE, 0.1)
    # The actor's goal is u_i: the state starts with the offset robot -> u_i.
    assert decision.intent == pytest.approx(ahead(CENTRE, math.pi / 4))
    assert decision.state[:2] == pytest.approx(np.subtract(decision.intent, CENTRE[:2]), abs=1e-5)
    assert decision.action.shape == (2,) and np.all(np.abs(decision.action) <= 0.25 + 1e-6)
    target = (CENTRE[0] + decision.action[0], CENTRE[1] + decision.action[1])
    _assert_gaussian_around(decision.grids["rl"], target, params.sigma_rl)
    assert decision.active == ("obstacle", "distance", "direction", "user", "rl")


def test_rl_reach_places_the_attractor_along_the_action_direction():
    params = SIParams(rl_reach=1.2)
    decision = SharedIntelligence(params, rl=_shipped_rl()).decide(empty_grid(), CENTRE, 0.0)
    dx, dy = decision.action
    scale = 1.2 / math.hypot(dx, dy)
    _assert_gaussian_around(decision.grids["rl"], (CENTRE[0] + dx * scale, CENTRE[1] + dy * scale), params.sigma_rl)


@pytest.mark.parametrize("memory", [True, False])
def test_rl_intent_memory_keeps_the_last_command_direction_after_it_aged_out(memory):
    params = SIParams(rl_intent_memory=memory)
    si = SharedIntelligence(params, rl=_shipped_rl())
    si.command(Command.LEFT, 0.0, CENTRE)
    decision = si.decide(empty_grid(), CENTRE, params.command_lifetime + 1.0)
    assert decision.command is Command.NONE and "user" not in decision.active
    assert decision.intent == pytest.approx(ahead(CENTRE, 0.0))          # the user's u_i aged out
    rl_goal = ahead(CENTRE, math.pi / 4) if memory else ahead(CENTRE, 0.0)
    assert decision.state[:2] == pytest.approx(np.subtract(rl_goal, CENTRE[:2]), abs=1e-5)


def test_an_rl_policy_with_mover_features_gets_the_tracks_and_the_si_asks_for_them():
    """A policy whose state holds tracked movers (sinav_agent4_movers' layout, untrained weights):
    the decision's state carries the reported person, predicted to the decision's time."""
    import dataclasses

    from sinav_core.ddpg import DDPG, load_config
    from sinav_core.si.system import RLProposal
    from sinav_core.tracking import TrackReport

    config = dataclasses.replace(load_config("sinav_agent4_movers"), actor_hidden=(16,), critic_hidden=(16,))
    si = SharedIntelligence(P, rl=RLProposal(DDPG(config, seed=0)))
    assert si.uses_tracks() and not SharedIntelligence(P, rl=_shipped_rl()).uses_tracks()
    certain = (0.0, 0.0, 0.0, 0.0)
    person = TrackReport(4, 1.0, 0.5, -0.3, 0.0, certain, certain, 0.25, True, 20, 0.0, 0.0, 0.0, 0.0)
    decision = si.decide(empty_grid(), CENTRE, 2.5, (2.0, [person]))
    assert decision.state.shape == (26,)
    assert decision.state[18:] == pytest.approx([1.0 - 0.15 - CENTRE[0], 0.5 - CENTRE[1], -0.3, 0.0, 2.0, 0, 0, 0])
    assert si.decide(empty_grid(), CENTRE, 2.5).state[18:] == pytest.approx([2.0, 0, 0, 0, 2.0, 0, 0, 0])


def test_without_rl_the_rl_grid_is_uniform():
    decision = SharedIntelligence(P).decide(empty_grid(), CENTRE, 0.0)
    assert np.all(decision.grids["rl"] == 1.0)
    assert decision.action.size == 0


# --- hand-over --------------------------------------------------------------------------------

def test_handover_sends_the_first_subgoal_and_never_none():
    handover = SubgoalHandover(0.3)
    assert handover.offer(None, executing=False) is False
    assert handover.offer((1.0, 0.0, 0.0), executing=True) is True
    assert handover.offer(None, executing=False) is False
    assert handover.current == (1.0, 0.0, 0.0)


def test_handover_holds_a_small_change_while_the_planner_executes():
    handover = SubgoalHandover(0.5)
    handover.offer((1.0, 0.0, 0.0), executing=False)
    assert handover.offer((1.25, 0.0, 1.0), executing=True) is False
    assert handover.current == (1.0, 0.0, 0.0)


def test_handover_measures_the_change_from_the_last_sent_subgoal():
    handover = SubgoalHandover(0.5)
    handover.offer((1.0, 0.0, 0.0), executing=False)
    assert handover.offer((1.25, 0.0, 0.0), executing=True) is False
    assert handover.offer((1.5, 0.0, 0.0), executing=True) is True        # 0.5 from (1, 0): >= min_change
    assert handover.current == (1.5, 0.0, 0.0)
    assert handover.offer((1.75, 0.0, 0.0), executing=True) is False


def test_handover_sends_again_when_the_planner_stopped_executing():
    handover = SubgoalHandover(0.5)
    handover.offer((1.0, 0.0, 0.0), executing=False)
    assert handover.offer((1.0, 0.0, 0.0), executing=False) is True


def test_handover_reset_forgets_the_current_subgoal():
    handover = SubgoalHandover(0.5)
    handover.offer((1.0, 0.0, 0.0), executing=False)
    handover.reset()
    assert handover.offer((1.0, 0.0, 0.0), executing=True) is True


# --- the simulated user -----------------------------------------------------------------------

EXACT = UserParams(accuracy=1.0, miss_probability=0.0, bearing_threshold=math.radians(30), reaction_delay=0.5,
                   min_interval=2.0)


def watch(user: SimulatedUser, pose, seconds: float, step: float = 0.1, start: float = 0.0):
    """(time, command) of every non-NONE command while the user watches a fixed pose."""
    sent = []
    for i in range(int(round(seconds / step)) + 1):
        now = start + i * step
        command = user.observe(pose, now)
        if command is not Command.NONE:
            sent.append((now, command))
    return sent


def target_at(angle: float, distance: float = 3.0) -> tuple[float, float]:
    return distance * math.cos(angle), distance * math.sin(angle)


def test_user_gives_no_command_while_the_bearing_error_is_below_the_threshold():
    user = SimulatedUser([target_at(math.radians(25))], EXACT)
    assert watch(user, (0.0, 0.0, 0.0), 10.0) == []
    assert user.inputs == 0


def test_user_commands_towards_a_target_on_the_left_after_the_reaction_delay():
    user = SimulatedUser([target_at(math.radians(90))], EXACT)
    sent = watch(user, (0.0, 0.0, 0.0), 0.4)
    assert sent == []                                        # before the reaction delay
    sent = watch(user, (0.0, 0.0, 0.0), 0.2, start=0.5)
    assert [c for _, c in sent] == [Command.LEFT]
    assert sent[0][0] == pytest.approx(0.5)


def test_user_commands_right_for_a_target_on_the_right():
    user = SimulatedUser([target_at(math.radians(-60))], EXACT)
    sent = watch(user, (0.0, 0.0, 0.0), 1.0)
    assert [c for _, c in sent] == [Command.RIGHT]


def test_user_bearing_error_uses_the_robots_heading():
    user = SimulatedUser([(0.0, 3.0)], EXACT)                # north of the robot
    assert watch(user, (0.0, 0.0, math.pi / 2), 3.0) == []  # facing it
    assert [c for _, c in watch(user, (0.0, 0.0, math.pi), 1.0, start=10.0)] == [Command.RIGHT]


def test_user_respects_the_minimum_interval_between_commands():
    user = SimulatedUser([target_at(math.radians(120))], EXACT)
    times = [t for t, _ in watch(user, (0.0, 0.0, 0.0), 10.0)]
    assert len(times) >= 4
    gaps = np.diff(times)
    assert np.all(gaps >= EXACT.min_interval - 1e-9)
    assert np.all(gaps <= EXACT.min_interval + 0.1 + 1e-9)   # and reacts again as soon as it may


def test_user_reaction_delay_restarts_when_the_error_disappears():
    user = SimulatedUser([target_at(math.radians(90))], EXACT)
    off, on = (0.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2)     # target 90 deg off / straight ahead
    for now in (0.0, 0.1, 0.2, 0.3):
        assert user.observe(off, now) is Command.NONE
    assert user.observe(on, 0.4) is Command.NONE            # the error went away
    assert user.observe(off, 0.5) is Command.NONE           # the delay starts again
    assert user.observe(off, 0.9) is Command.NONE
    assert user.observe(off, 1.0) is Command.LEFT


def test_user_moves_through_the_targets_and_is_then_done():
    user = SimulatedUser([(1.0, 0.0), (2.0, 2.0)], EXACT)
    assert user.reached((0.6, 0.1, 0.0)) and not user.reached((0.4, 0.0, 0.0))
    user.next_target()
    assert user.target == (2.0, 2.0) and not user.done
    user.next_target()
    assert user.done and user.target is None
    assert user.observe((0.0, 0.0, 0.0), 5.0) is Command.NONE


NOISY = UserParams(accuracy=0.7, miss_probability=0.1, bearing_threshold=math.radians(30), reaction_delay=0.0,
                   min_interval=0.0)
COMMANDS = 2000


def noisy_sequence(seed: int) -> tuple[SimulatedUser, list[Command]]:
    """COMMANDS intended LEFTs (the target is 90 deg to the left; no delay, no interval)."""
    user = SimulatedUser([target_at(math.radians(90))], NOISY, seed=seed)
    return user, [user.observe((0.0, 0.0, 0.0), 0.1 * i) for i in range(COMMANDS)]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_user_noise_loses_ten_percent_and_flips_thirty_percent(seed):
    # Binomial shares: lost ~ B(2000, 0.1)/2000 has sd 0.0067; wrong ~ B(~1800, 0.3)/1800 has sd 0.0108.
    # 4 sd (0.027 and 0.043; tolerances 0.03 and 0.045) fail for a random seed with probability ~1e-4.
    user, sequence = noisy_sequence(seed)
    lost = sum(c is Command.NONE for c in sequence)
    wrong = sum(c is Command.RIGHT for c in sequence)
    assert user.inputs == COMMANDS
    assert user.delivered == COMMANDS - lost
    assert lost / COMMANDS == pytest.approx(0.1, abs=0.03)
    assert wrong / user.delivered == pytest.approx(0.3, abs=0.045)


def test_same_seed_same_commands_other_seed_other_commands():
    first, second, other = noisy_sequence(7)[1], noisy_sequence(7)[1], noisy_sequence(8)[1]
    assert first == second
    assert first != other


def test_a_perfect_interface_delivers_every_command_on_the_intended_side():
    user = SimulatedUser([target_at(math.radians(90))], EXACT)
    sequence = watch(user, (0.0, 0.0, 0.0), 30.0)
    assert user.inputs == user.delivered == len(sequence) > 10
    assert {c for _, c in sequence} == {Command.LEFT}


# --- SIParams through the typed loader ----------------------------------------------------------

def test_from_mapping_rejects_an_unknown_key_naming_it():
    with pytest.raises(ParamsError, match="d_mni") as info:
        from_mapping(SIParams, {"d_mni": 1.0}, "test.yaml")
    assert "test.yaml" in str(info.value)


@pytest.mark.parametrize("field, value", [("d_min", "far"), ("safety_radius", True), ("reachable_only", 1),
                                          ("sigma_user", None)])
def test_from_mapping_names_the_field_of_a_wrong_type(field, value):
    with pytest.raises(ParamsError, match=f"'{field}'"):
        from_mapping(SIParams, {field: value}, "test.yaml")


def test_from_mapping_accepts_ints_for_floats():
    params = from_mapping(SIParams, {"d_min": 1, "d_max": 2, "obstacle_lambda": 4}, "test.yaml")
    assert (params.d_min, params.d_max, params.obstacle_lambda) == (1.0, 2.0, 4.0)
    assert all(isinstance(v, float) for v in (params.d_min, params.d_max, params.obstacle_lambda))
    assert params.sigma_user == SIParams().sigma_user            # the rest keeps the defaults


@pytest.mark.parametrize("values, named", [({"d_min": 2.0, "d_max": 1.0}, "d_min"),
                                           ({"obstacle_lambda": 0}, "obstacle_lambda"),
                                           ({"command_lifetime": -1.0}, "command_lifetime"),
                                           ({"safety_radius": -0.1}, "safety_radius")])
def test_from_mapping_turns_an_invalid_range_into_a_params_error(values, named):
    with pytest.raises(ParamsError, match=named) as info:
        from_mapping(SIParams, values, "test.yaml")
    assert "test.yaml" in str(info.value)


def test_a_policy_whose_weights_do_not_fit_its_state_size_is_refused_naming_both(tmp_path):
    import torch

    from sinav_core.ddpg.policy import SHIPPED_POLICY, PolicyFileError, load_agent

    state = torch.load(SHIPPED_POLICY, weights_only=False)
    state["config"]["state_size"], state["config"]["sectors"] = 14, 0     # the cluster state: 14 inputs
    bad = tmp_path / "mismatch.pt"
    torch.save(state, bad)
    with pytest.raises(PolicyFileError) as error:
        load_agent(bad)
    message = str(error.value)
    assert str(bad) in message and "state_size 14" in message and "(400, 20)" in message and "(400, 16)" in message
