"""Live DDPG node: the training loop of ``sinav train`` (sinav_core.ddpg.train) or the evaluation
of a policy (sinav_core.ddpg.rollout), run against the ROS graph through
:class:`~sinav_core.ros.subgoal_env.RosSubgoalEnv` (simulator, costmap, pre-processing and a
move_base with ``~profile subgoal``).

Parameters (private): every field of :class:`LiveParams` under its own name. ``~mode train``
writes the run directory ``~out`` exactly as ``sinav train`` does (episodes.csv, evaluations.csv,
checkpoint.pt every ``~checkpoint_every`` episodes and on Ctrl-C / SIGTERM, best_actor.pt,
actors/, TensorBoard) and continues it with ``~resume true``; ``~mode infer`` runs the policy of
``~checkpoint`` without exploration and writes episodes.csv. Episodes are seeded by (``~seed``,
episode) as in fast mode. An agent runs on the navigation it was trained on: one whose config has
``give_way`` needs move_base giving way to moving obstacles (``ddpg_sim.launch give_way:=true``),
one without it needs move_base not to; the node checks ``/move_base/moving_obstacles`` at start.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import rospy

from sinav_core.ddpg.env import STEP_TIME_LIMIT
from sinav_core.ddpg.train import TrainArgs
from sinav_core.params import ParamsError, param
from sinav_core.planner import SUBGOAL_NAV
from sinav_core.ros.params import private_params

__all__ = ["LiveParams", "main", "run"]

@dataclass(frozen=True)
class LiveParams:
    mode: str = param("infer", "infer (run ~checkpoint's policy) or train (the `sinav train` loop)")
    config: str = param("table5_2_agent4", "agent config name or YAML path (train; infer takes the policy's)")
    checkpoint: str = param("", "infer: the policy or training checkpoint to run")
    episodes: int = param(10, "episodes to run (train: in total, counting those of a resumed run)")
    seed: int = param(0, "seeds the agent, the noise, the buffer and every episode")
    world: str = param("", "the simulator's world, for goal sampling (empty: the config's)")
    max_actions: int = param(0, "actions per episode (0: the config's)")
    out: str = param("", "run directory (train: required; infer: episodes.csv there, if given)")
    resume: bool = param(False, "train: continue the run in ~out from its checkpoint")
    checkpoint_every: int = param(TrainArgs.checkpoint_every, "train: episodes between checkpoints")
    eval_every: int = param(0, "train: episodes between noise-free evaluations through the graph (0: none)")
    eval_episodes: int = param(10, "train: episodes per evaluation")
    step_time_limit: float = param(STEP_TIME_LIMIT, "simulated seconds a subgoal may take (fast mode's limit)")

    def __post_init__(self) -> None:
        if self.mode not in ("infer", "train"):
            raise ValueError(f"parameter 'mode' must be 'infer' or 'train', got {self.mode!r}")
        if self.mode == "train" and not self.out:
            raise ValueError("parameter 'out' is required with mode train (the run directory)")
        if self.mode == "train" and self.checkpoint:
            raise ValueError("parameter 'checkpoint' is for mode infer; continue a training with ~resume and ~out")
        if self.mode == "infer" and not self.checkpoint:
            raise ValueError("parameter 'checkpoint' is required with mode infer (a policy or checkpoint file)")
        if self.episodes < 1:
            raise ValueError(f"parameter 'episodes' must be >= 1, got {self.episodes}")


def run(params: LiveParams) -> None:
    from sinav_core.ddpg.config import load_config
    from sinav_core.ddpg.policy import load_agent
    from sinav_core.ddpg.rollout import run_episodes
    from sinav_core.ddpg.train import CSV_FIELDS, train
    from sinav_core.ros.subgoal_env import RosSubgoalEnv
    from sinav_sim.seeding import episode_seed

    overrides = {"max_actions": params.max_actions or None}
    agent = load_agent(params.checkpoint, **overrides) if params.mode == "infer" else None
    config = agent.config if agent is not None else load_config(params.config, **overrides)
    giving_way = bool(rospy.get_param("/move_base/moving_obstacles", SUBGOAL_NAV.moving_obstacles))
    if giving_way != config.give_way:     # the agent runs on the navigation it was trained on
        raise ValueError(f"agent {config.name} has give_way {config.give_way}, but move_base's moving_obstacles is "
                         f"{giving_way}: launch ddpg_sim.launch with give_way:={str(config.give_way).lower()}")
    env = RosSubgoalEnv(config, world=params.world or None, step_time_limit=params.step_time_limit)
    env.wait_for_graph()
    if params.mode == "train":
        train(config, TrainArgs(out=Path(params.out), seed=params.seed, episodes=params.episodes, resume=params.resume,
                                checkpoint_every=params.checkpoint_every, eval_every=params.eval_every,
                                eval_episodes=params.eval_episodes, progress=False),
              env=env, eval_env=env)
        return
    rows = []

    def log_episode(episode: int, reward: float, info: dict) -> None:
        rows.append({"episode": episode, "reward": round(reward, 4), "mean_q": "", "collision": int(info["collision"]),
                     "goal": int(info["goal_reached"]), "critic_loss": "", "actor_loss": "", "steps": info["steps"],
                     "sim_time": round(info["sim_time"], 2), "wall_time": ""})
        rospy.loginfo("ddpg infer: episode %d: reward %.2f, %d actions, goal %d, collision %d", episode, reward,
                      info["steps"], info["goal_reached"], info["collision"])

    stats = run_episodes(agent, env, params.episodes, seed_of=lambda i: episode_seed(params.seed, i),
                         on_episode=log_episode)
    rospy.loginfo("ddpg infer: %s", stats.as_dict())
    if params.out:
        out = Path(params.out)
        out.mkdir(parents=True, exist_ok=True)
        with (out / "episodes.csv").open("w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=CSV_FIELDS)
            writer.writeheader()
            writer.writerows(rows)


def main() -> None:
    # rospy's own SIGINT handler is off: the training loop turns SIGINT / SIGTERM into a saved
    # checkpoint and a clean exit.
    rospy.init_node("sinav_ddpg", disable_signals=True)
    try:
        run(private_params(LiveParams))
    except (ParamsError, ValueError, FileNotFoundError, TimeoutError) as exc:
        rospy.logfatal(f"ddpg: {exc}")
        raise SystemExit(1) from exc
    except KeyboardInterrupt:
        rospy.loginfo("ddpg: interrupted")
    finally:
        rospy.signal_shutdown("done")
