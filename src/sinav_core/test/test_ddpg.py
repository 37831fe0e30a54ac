"""DDPG parts: shapes and bounds, batch norm modes, buffer masks, polyak, reward, determinism,
checkpoint/resume, the Gymnasium environment."""

from __future__ import annotations

import csv
import dataclasses
import math

import numpy as np
import pytest
import torch

from sinav_core.ddpg import (DDPG, Actor, AgentConfig, ConfigError, Critic, OrnsteinUhlenbeckNoise, ReplayBuffer,
                             executed_action, load_config, polyak_update, shaping)
from sinav_core.ddpg.config import CONFIG_DIR
from sinav_core.ddpg.train import TrainArgs, train

EASY_EPISODES = 30

TINY = AgentConfig(name="tiny", actor_hidden=(32, 32), critic_hidden=(32, 32), max_actions=4, warmup_steps=4,
                   batch_size=4, world="static_1")


def test_network_shapes_and_action_bounds():
    actor = Actor(14, (64, 64), upper_bound=0.25, batch_norm=True)
    critic = Critic(14, (64, 64), batch_norm=True)
    states = torch.randn(32, 14) * 10
    actor.eval()
    actions = actor(states)
    assert actions.shape == (32, 2) and actions.abs().max() <= 0.25
    assert critic(states, actions).shape == (32,)
    executed = executed_action(torch.tensor([0.0, -0.001, 0.1, -0.3]), 0.02)
    assert executed.tolist() == pytest.approx([0.02, -0.02, 0.1, -0.3])


def test_goal_direction_features_point_at_the_goal_at_any_distance():
    from sinav_core.ddpg.networks import StateFeatures

    features = StateFeatures(4, scale=2.0, goal_direction=True)
    state = torch.tensor([[0.03, -0.04, 1.0, 2.0], [0.0, 0.0, 1.0, 2.0]])
    out = features(state)
    assert features.size == 6 and out.shape == (2, 6)
    assert torch.allclose(out[0], torch.tensor([0.015, -0.02, 0.5, 1.0, 0.6, -0.8]))
    assert torch.isfinite(out).all() and torch.equal(out[1, 4:], torch.zeros(2))   # goal reached: no direction
    assert torch.equal(StateFeatures(4, scale=2.0)(state), state / 2.0)
    agent = DDPG(AgentConfig(state_size=18, sectors=16, goal_direction=True, actor_hidden=(8,), critic_hidden=(8,)))
    assert agent.actor.body[0].in_features == 20 and agent.critic.body[0].in_features == 22


def test_batch_norm_train_vs_eval():
    actor = Actor(8, (16,), upper_bound=0.25, batch_norm=True)
    states = torch.randn(16, 8)
    actor.train()
    train_out = actor(states)
    actor.eval()
    eval_out = actor(states)
    assert not torch.allclose(train_out, eval_out), "eval mode must use running statistics"
    single = actor(states[:1])       # one sample works in eval mode (BN would fail in train mode)
    assert single.shape == (1, 2)


def test_buffer_masks_and_sampling():
    buffer = ReplayBuffer(4, 3, 2, seed=0)
    for i in range(6):   # wraps around: the first two are overwritten
        buffer.add(np.full(3, i), np.zeros(2), float(i), np.full(3, i + 1), terminated=(i == 5))
    assert len(buffer) == 4
    batch = buffer.sample(64)
    assert set(batch.rewards.tolist()) <= {2.0, 3.0, 4.0, 5.0}
    for reward, not_terminated in zip(batch.rewards.tolist(), batch.not_terminated.tolist()):
        assert not_terminated == (0.0 if reward == 5.0 else 1.0)


def test_terminal_transitions_do_not_bootstrap():
    """update()'s critic loss is against r for a terminal transition and against
    r + discount * Q'(s', mu'(s')) (the agent's own target networks) for any other."""
    from sinav_core.ddpg import Batch

    generator = torch.Generator().manual_seed(0)
    states, next_states = torch.randn(2, 14, generator=generator), torch.randn(2, 14, generator=generator)
    actions, rewards = torch.full((2, 2), 0.1), torch.tensor([1.0, -2.0])

    def critic_loss_and_expected(not_terminated: torch.Tensor) -> tuple[float, float]:
        agent = DDPG(TINY, seed=0)
        with torch.no_grad():
            # A fresh critic outputs ~0; lift the target critic so that bootstrapping is visible.
            [m for m in agent.critic_target.modules() if isinstance(m, torch.nn.Linear)][-1].bias.fill_(3.0)
            q = agent.critic(states, actions)
            bootstrap = TINY.discount * agent.critic_target(next_states, agent.actor_target(next_states))
        expected = float(((q - (rewards + not_terminated * bootstrap)) ** 2).mean())
        return agent.update(Batch(states, actions, rewards, next_states, not_terminated)).critic_loss, expected

    for not_terminated in (torch.tensor([0.0, 0.0]), torch.tensor([0.0, 1.0]), torch.tensor([1.0, 1.0])):
        loss, expected = critic_loss_and_expected(not_terminated)
        assert loss == pytest.approx(expected, rel=1e-5)


def test_td3_twin_critic_target_is_the_minimum_and_actor_is_delayed():
    config = AgentConfig(name="td3", actor_hidden=(16,), critic_hidden=(16,), twin_critics=True, policy_delay=2,
                         target_noise=0.02, target_noise_clip=0.05, grad_clip=1.0)
    agent = DDPG(config, seed=0)
    assert agent.critic_twin is not None
    rng = np.random.default_rng(0)
    buffer = ReplayBuffer(100, 14, 2, seed=0)
    for _ in range(100):
        buffer.add(rng.normal(size=14), rng.uniform(-0.25, 0.25, 2), rng.normal(), rng.normal(size=14), False)
    actor_before = [p.detach().clone() for p in agent.actor.parameters()]
    agent.update(buffer.sample(8))
    assert all(torch.equal(a, b) for a, b in zip(actor_before, agent.actor.parameters())), \
        "the actor must wait for the second critic update"
    agent.update(buffer.sample(8))
    assert not all(torch.equal(a, b) for a, b in zip(actor_before, agent.actor.parameters()))
    # Target smoothing stays within the clip and the action bounds.
    states = torch.randn(256, 14)
    with torch.no_grad():
        smoothed = agent._target_action(states)
        offset = smoothed - agent.actor_target(states)
    assert offset.abs().max() <= 0.05 + 1e-6 and smoothed.abs().max() <= 0.25 + 1e-6
    # A checkpoint round trip keeps both critics.
    clone = DDPG(config, seed=1)
    clone.load_state_dict(agent.state_dict())
    for a, b in zip(agent.critic_twin.parameters(), clone.critic_twin.parameters()):
        assert torch.equal(a, b)


def test_polyak_update():
    source, target = torch.nn.Linear(2, 2), torch.nn.Linear(2, 2)
    expected = 0.1 * source.weight.detach() + 0.9 * target.weight.detach()
    polyak_update(source, target, 0.1)
    assert torch.allclose(target.weight, expected)


def test_apf_reward_hand_computed():
    # Far from the goal (2 m > d_infl = 1.5 m): beta = delta.
    far = shaping(2.0, [0.5, 2.0], attraction=100, repulsion=4)
    assert far == pytest.approx(-200 - 4 * (1 / 1.3 - 1 / 2.8))
    # Near the goal (1 m): beta = delta / exp(4 * 0.5).
    near = shaping(1.0, [0.5], attraction=100, repulsion=4)
    assert near == pytest.approx(-100 - 4 / math.exp(2.0) * (1 / 1.3 - 1 / 2.8))
    # Clusters at l_max add nothing; moving closer to the goal is rewarded.
    assert shaping(1.0, [2.0] * 6, 100, 4) == pytest.approx(-100.0)
    assert shaping(0.9, [], 100, 4) - shaping(1.0, [], 100, 4) == pytest.approx(10.0)


def test_episode_outcome_terminals_truncation_and_step_reward():
    from sinav_core.ddpg.episode import outcome

    config = AgentConfig(step_reward=-0.2, goal_reward=10, collision_reward=-20, max_actions=70)
    moving = outcome(config, -10.0, -9.0, 1.3, collided=False, steps=3)
    assert moving == (pytest.approx(0.8), False, False, False)
    goal = outcome(config, -2.0, -1.0, 0.15, collided=False, steps=4)
    assert goal.reward == pytest.approx(1.0 - 0.2 + 10) and goal.terminated and goal.goal_reached
    crash = outcome(config, -2.0, -1.0, 0.15, collided=True, steps=4)
    assert crash.reward == pytest.approx(1.0 - 0.2 - 20) and crash.terminated and not crash.goal_reached
    limit = outcome(config, -2.0, -2.0, 1.0, collided=False, steps=70)
    assert limit.truncated and not limit.terminated
    assert outcome(AgentConfig(), -2.0, -1.0, 1.0, False, 1).reward == pytest.approx(1.0)   # the thesis: no step cost


def test_ou_noise_is_seeded_and_resumable():
    a, b = OrnsteinUhlenbeckNoise(2, seed=3), OrnsteinUhlenbeckNoise(2, seed=3)
    assert np.array_equal(a.sample(), b.sample())
    state = a.state_dict()
    after = [a.sample() for _ in range(3)]
    b.load_state_dict(state)
    assert np.array_equal(np.array(after), np.array([b.sample() for _ in range(3)]))


def test_thirteen_thesis_configs_load():
    names = sorted(p.stem for p in CONFIG_DIR.glob("table5_*.yaml"))
    assert len(names) == 13
    for name in names:   # the thesis' agents are plain DDPG
        config = load_config(name)
        assert not config.twin_critics and config.policy_delay == 1 and config.target_noise == 0
    agent4 = load_config("table5_2_agent4")
    assert (agent4.state_size, agent4.batch_norm, agent4.collision_reward, agent4.repulsion, agent4.attraction) == \
        (14, True, -200, 18, 70)
    assert agent4.actor_hidden == (400, 400, 400) and agent4.critic_hidden == (600, 600, 600)


@pytest.mark.parametrize("text, message", [
    ("state_size: 9\n", r"bad.yaml, field 'state_size'"),
    ("sectors: 16\nstate_size: 14\n", r"field 'state_size': must be 18 \(2 \+ sectors\)"),
    ("unchecked_goals: 1.5\n", r"field 'unchecked_goals': must be in \[0, 1\], got 1.5"),
    ("colour: red\n", r"unknown field\(s\) \['colour'\]"),
    ("actor_lr: 1e-3\n", r"bad.yaml, field 'actor_lr': expected a finite number, got '1e-3'"),   # YAML 1.1: a string
    ("actor_hidden: [400, 0]\n", r"field 'actor_hidden'\[1\]: must be > 0, got 0"),
    ("noise: brown\n", r"field 'noise': expected 'ou' or 'gaussian', got 'brown'"),
])
def test_bad_config_names_file_and_field(tmp_path, text, message):
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_config(bad)


def test_a_policy_file_config_is_validated_naming_the_file(tmp_path):
    import torch

    from sinav_core.ddpg.policy import SHIPPED_POLICY, PolicyFileError, load_agent

    state = torch.load(SHIPPED_POLICY, weights_only=False)
    state["config"]["colour"] = "red"
    bad = tmp_path / "unknown.pt"
    torch.save(state, bad)
    with pytest.raises(PolicyFileError, match=r"unknown.pt \[config\]: unknown field\(s\) \['colour'\]"):
        load_agent(bad)
    del state["config"]["colour"]
    state["config"]["policy_delay"] = 0
    torch.save(state, bad)
    with pytest.raises(PolicyFileError, match=r"field 'policy_delay': must be >= 1, got 0"):
        load_agent(bad)


def test_environment_passes_gymnasium_checker():
    from gymnasium.utils.env_checker import check_env

    from sinav_core.ddpg.env import SubgoalEnv

    env = SubgoalEnv(TINY, seed=0)
    check_env(env, skip_render_check=True)
    state, info = env.reset(seed=5)
    assert state.shape == (14,) and np.all(np.isfinite(state))
    _, reward, terminated, truncated, info = env.step(np.array([0.2, 0.0], dtype=np.float32))
    assert np.isfinite(reward) and {"collision", "goal_reached", "steps"} <= set(info)


def test_mover_state_tracks_the_people_and_repeats_for_a_seed():
    """movers: 2 runs the tracker in the environment and appends the two nearest moving tracks'
    (dx, dy, vx, vy) to the state; among office_dynamic's walking people some state holds one."""
    from sinav_core.ddpg.env import SubgoalEnv

    config = dataclasses.replace(TINY, world="office_dynamic", sectors=16, movers=2, state_size=26, max_actions=30)

    def states(seed):
        env = SubgoalEnv(config, seed=seed)
        state, _ = env.reset(seed=seed)
        seen = [state]
        for _ in range(30):
            state, _, terminated, truncated, _ = env.step(np.array([0.05, 0.0], dtype=np.float32))
            seen.append(state)
            if terminated or truncated:
                break
        return np.array(seen)

    first = states(3)
    assert first.shape[1] == 26 and np.array_equal(first, states(3))
    movers = first[:, 18:22]
    seen = movers[~np.all(movers == [2.0, 0.0, 0.0, 0.0], axis=1)]
    assert len(seen), "no person tracked in 30 actions"
    assert np.all(np.hypot(seen[:, 2], seen[:, 3]) < 0.8)          # people walk at 0.25-0.35 m/s


def test_unchecked_goals_are_drawn_like_test_goals():
    """With unchecked_goals: 1 every goal skips the reachability check (some land on or behind
    obstacles, as in the tests), within 0.5..2 m; with 0 every goal is reachable."""
    from sinav_core.ddpg.env import SubgoalEnv
    from sinav_sim.reachability import ReachabilityMap

    def reachable_goals(share):
        env = SubgoalEnv(dataclasses.replace(TINY, world="office", unchecked_goals=share), seed=0)
        flags = []
        for seed in range(20):
            _, info = env.reset(seed=seed)
            start, goal = info["start"][:2], info["goal"]
            assert 0.5 <= math.dist(start, goal) <= 2.0 * math.sqrt(2)
            flags.append(ReachabilityMap(env.sim.world, start).reachable(start, goal))
        return flags

    assert all(reachable_goals(0.0))
    assert 0 < reachable_goals(1.0).count(False) < 20


def _rows(path):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in csv.DictReader(path.open())]


def test_same_seed_same_training_and_resume_matches(tmp_path):
    def run(out, episodes, resume=False):
        train(TINY, TrainArgs(out=out, seed=7, episodes=episodes, resume=resume, eval_every=1, eval_episodes=1,
                              tensorboard=False, progress=False))

    straight, again, resumed = tmp_path / "straight", tmp_path / "again", tmp_path / "resumed"
    run(straight, 4)
    run(again, 4)
    assert _rows(straight / "episodes.csv") == _rows(again / "episodes.csv")
    run(resumed, 2)
    run(resumed, 4, resume=True)
    for name in ("episodes.csv", "evaluations.csv"):
        assert _rows(resumed / name) == _rows(straight / name)
    assert len(_rows(straight / "evaluations.csv")) == 4


def test_learner_process_updates_the_shared_weights_and_reports_its_death():
    from sinav_core.ddpg.train import _Learner

    agent, buffer = DDPG(TINY, seed=1), ReplayBuffer(TINY.buffer_size, TINY.state_size, 2, seed=1)
    reference, reference_buffer = DDPG(TINY, seed=1), ReplayBuffer(TINY.buffer_size, TINY.state_size, 2, seed=1)
    learner = _Learner(agent, buffer, TINY)
    rng = np.random.default_rng(0)
    for _ in range(TINY.warmup_steps + 3):
        transition = (rng.normal(size=TINY.state_size), rng.normal(size=2), float(rng.normal()),
                      rng.normal(size=TINY.state_size), False)
        for b in (buffer, reference_buffer):
            b.add(*transition)
        learner.start()
        learner.join()
        if len(reference_buffer) >= TINY.warmup_steps:
            for _ in range(TINY.updates_per_step):
                reference.update(reference_buffer.sample(TINY.batch_size))
    learner.sync()
    assert agent.updates == reference.updates > 0
    for mine, theirs in zip(agent.networks(), reference.networks()):
        for a, b in zip(mine.state_dict().values(), theirs.state_dict().values()):
            assert torch.equal(a, b)
    assert buffer.rng.bit_generator.state == reference_buffer.rng.bit_generator.state
    learner._process.kill()
    learner._process.join()
    with pytest.raises(RuntimeError, match="learner process exited"):
        learner.start()
    learner.close()


def test_background_evaluations_equal_inline_ones_and_pending_ones_survive_a_resume(tmp_path):
    from sinav_core.ddpg.train import load_checkpoint, save_checkpoint

    def run(out, episodes, background, resume=False):
        train(TINY, TrainArgs(out=out, seed=3, episodes=episodes, resume=resume, eval_every=1, eval_episodes=2,
                              tensorboard=False, progress=False, background_eval=background))

    inline, background, resumed = tmp_path / "inline", tmp_path / "background", tmp_path / "resumed"
    run(inline, 3, background=False)
    run(background, 3, background=True)
    assert _rows(background / "evaluations.csv") == _rows(inline / "evaluations.csv")
    assert _rows(background / "episodes.csv") == _rows(inline / "episodes.csv")
    # A checkpoint taken while the evaluation after episode 2 was still out: the resumed run does it.
    run(resumed, 2, background=True)
    agent, buffer = DDPG(TINY), ReplayBuffer(TINY.buffer_size, TINY.state_size, 2)
    episode, best, _ = load_checkpoint(resumed / "checkpoint.pt", agent, buffer)
    actor = torch.load(resumed / "actors" / "episode_00002.pt", weights_only=False)["actor"]
    rows = (resumed / "evaluations.csv").read_text().splitlines()
    (resumed / "evaluations.csv").write_text("\n".join(rows[:-1]) + "\n")
    save_checkpoint(resumed / "checkpoint.pt", agent, buffer, episode, best, pending=[(2, actor)])
    run(resumed, 3, background=True, resume=True)
    assert _rows(resumed / "evaluations.csv") == _rows(inline / "evaluations.csv")
    assert load_checkpoint(resumed / "checkpoint.pt", agent, buffer)[2] == []


@pytest.mark.slow
def test_bench_ddpg_and_training_cli(tmp_path, capsys):
    import json

    from sinav_core.cli import main

    assert main(["bench", "ddpg", "--json", "--updates", "5", "--env-steps", "2"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["updates_per_s"] > 0 and figures["episode_steps_per_s"] > 0 and figures["torch_threads"] >= 1
    config = tmp_path / "tiny.yaml"
    config.write_text("name: tiny\nactor_hidden: [16]\ncritic_hidden: [16]\nmax_actions: 3\nwarmup_steps: 2\n"
                      "batch_size: 2\nworld: static_1\n")
    out = tmp_path / "run"
    assert main(["train", "--config", str(config), "--episodes", "2", "--out", str(out), "--eval-every", "1",
                 "--eval-episodes", "1"]) == 0
    assert (out / "checkpoint.pt").is_file() and (out / "tensorboard").is_dir()
    evaluations = list(csv.DictReader((out / "evaluations.csv").open()))
    assert [int(r["episode"]) for r in evaluations] == [1, 2] and (out / "best_actor.pt").is_file()
    assert main(["plot", "training", str(out)]) == 0
    from sinav_core.ddpg.policy import load_agent

    assert main(["export", str(out), "--out", str(tmp_path / "policy.pt")]) == 0
    state = np.linspace(-1, 1, 14).astype(np.float32)
    exported, trained = load_agent(tmp_path / "policy.pt"), load_agent(out / "checkpoint.pt")
    assert np.array_equal(exported.act(state, explore=False), trained.act(state, explore=False))
    assert main(["export", str(out), "--best", "--out", str(tmp_path / "best.pt")]) == 0
    # Every evaluated actor is kept as a policy file; the best one equals its episode's file.
    assert sorted(p.name for p in (out / "actors").iterdir()) == ["episode_00001.pt", "episode_00002.pt"]
    best_episode = torch.load(tmp_path / "best.pt", weights_only=False)["episodes"]
    assert main(["export", str(out), "--episode", str(best_episode), "--out", str(tmp_path / "ep.pt")]) == 0
    assert np.array_equal(load_agent(tmp_path / "ep.pt").act(state, explore=False),
                          load_agent(tmp_path / "best.pt").act(state, explore=False))
    capsys.readouterr()
    assert main(["export", str(out), "--episode", "7", "--out", str(tmp_path / "none.pt")]) == 2
    assert "episode_00007.pt" in capsys.readouterr().err and not (tmp_path / "none.pt").exists()
    assert main(["eval-policy", str(tmp_path / "best.pt"), "--episodes", "2"]) == 0
    scores = json.loads(capsys.readouterr().out)
    assert scores["episodes"] == 2 and 0 <= scores["goal_rate"] <= 1 and scores["world"] == "static_1"
    demo = tmp_path / "demo"
    # The two-episode policy does not reach the goal in its three actions (deterministic): exit 1.
    assert main(["demo", "--goal-driven", "--policy", str(tmp_path / "policy.pt"), "--goals", "1",
                 "--out", str(demo)]) == 1
    rows = list(csv.DictReader((demo / "demo.csv").open()))
    assert len(rows) == 1 and rows[0]["result"] == "action limit" and (demo / "trajectory.png").is_file()
    assert all((out / name).read_bytes().startswith(b"\x89PNG") for name in ("reward.png", "q.png", "ratios.png"))


@pytest.mark.slow
def test_short_training_beats_random_policy(tmp_path):
    """A short TD3 training with small networks in an easy world (an empty room) reaches clearly
    more goals than uniform random subgoals on the same evaluation episodes."""
    from sinav_core.ddpg.env import SubgoalEnv
    from sinav_core.ddpg.policy import load_agent
    from sinav_core.ddpg.rollout import RandomPolicy, run_episodes

    world = tmp_path / "empty_room.yaml"
    world.write_text("name: empty_room\nwalls:\n"
                     "  - {name: south, from: [-5, -5], to: [5, -5]}\n  - {name: north, from: [-5, 5], to: [5, 5]}\n"
                     "  - {name: west, from: [-5, -5], to: [-5, 5]}\n  - {name: east, from: [5, -5], to: [5, 5]}\n"
                     "start: {center: [0, 0], size: [1, 1]}\ngoal: {center: [0, 0], size: [5, 5]}\n")
    config = dataclasses.replace(load_config("sinav_agent4"), name="easy", actor_hidden=(64, 64),
                                 critic_hidden=(64, 64), actor_lr=1e-3, max_actions=20, world=str(world),
                                 noise_decay=0.95, warmup_steps=64, updates_per_step=4)
    out = tmp_path / "easy"
    train(config, TrainArgs(out=out, seed=0, episodes=EASY_EPISODES, eval_every=0, tensorboard=False,
                            progress=False))
    env = SubgoalEnv(config, seed=0)
    trained = run_episodes(load_agent(out / "checkpoint.pt"), env, 10)
    random = run_episodes(RandomPolicy(config, seed=0), env, 10)
    assert trained.goal_rate >= random.goal_rate + 0.5, (trained, random)


def test_sigterm_saves_the_checkpoint_and_resume_continues(tmp_path):
    """A training stopped by SIGTERM (or a SIGINT the shell made it ignore) saves before exiting."""
    import signal
    import subprocess
    import sys
    import time

    config = tmp_path / "tiny.yaml"
    config.write_text("name: tiny\nactor_hidden: [16]\ncritic_hidden: [16]\nmax_actions: 3\nwarmup_steps: 2\n"
                      "batch_size: 2\nworld: static_1\n")
    out = tmp_path / "run"
    command = [sys.executable, "-m", "sinav_core.cli", "train", "--config", str(config), "--episodes", "1000",
               "--out", str(out), "--no-tensorboard", "--checkpoint-every", "1000", "--eval-every", "0"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    csv_path = out / "episodes.csv"
    deadline = time.monotonic() + 120
    while not (csv_path.is_file() and len(csv_path.read_text().splitlines()) >= 3):
        assert process.poll() is None and time.monotonic() < deadline, process.stdout.read().decode()[-2000:]
        time.sleep(0.2)
    process.send_signal(signal.SIGTERM)
    assert process.wait(timeout=60) == 130
    saved = torch.load(out / "checkpoint.pt", weights_only=False)["episode"]
    # The episode in progress is dropped (its row, if written, is dropped on resume).
    assert 2 <= saved <= len(csv_path.read_text().splitlines()) - 1
    train(load_config(config), TrainArgs(out=out, episodes=saved + 1, resume=True, tensorboard=False, progress=False))
    assert len(csv_path.read_text().splitlines()) - 1 == saved + 1


def test_eval_policy_lists_the_collisions_with_what_was_hit_how_fast_and_from_where(capsys):
    """Among office_dynamic's walking people the shipped policy's first held-out episodes end in
    contacts; --collisions lists each with the obstacle, the robot's speed and the bearing."""
    import json

    from sinav_core.cli import main
    from sinav_core.ddpg.policy import SHIPPED_POLICY

    assert main(["eval-policy", str(SHIPPED_POLICY), "--world", "office_dynamic", "--episodes", "3",
                 "--collisions"]) == 0
    result = json.loads(capsys.readouterr().out)
    collisions = result["collisions"]
    assert len(collisions) == round(3 * (1 - result["collision_free_rate"])) > 0
    for collision in collisions:
        assert collision["reason"] == f"hit '{collision['obstacle']}'" and collision["obstacle"].startswith("person")
        assert abs(collision["speed"]) <= 1.0 and -180.0 <= collision["bearing"] <= 180.0
        assert "mover_in_state" not in collision          # the shipped state has no mover features


def test_the_shipped_policy_for_moving_obstacles_loads_with_its_options_and_reaches_goals_among_people():
    """models/sinav_agent4_movers_give_way.pt: motion in the state, trained with the planner giving
    way; on held-out office_dynamic episodes it reaches most goals (6 of the first 8 here; a torch
    thread count of its own may flip one)."""
    from sinav_core.ddpg.policy import SHIPPED_POLICY, load_agent
    from sinav_core.ddpg.rollout import held_out_episodes

    agent = load_agent(SHIPPED_POLICY.with_name("sinav_agent4_movers_give_way.pt"))
    config = agent.config
    assert (config.movers, config.give_way, config.state_size, config.world) == (2, True, 26, "office_dynamic")
    stats = held_out_episodes(agent, config, 8)
    assert stats.goal_rate >= 0.5
