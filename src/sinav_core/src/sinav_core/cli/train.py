"""``sinav train`` and ``sinav plot training``."""

from __future__ import annotations

import argparse
import logging
from collections.abc import Callable
from pathlib import Path

from sinav_core.cli.types import count, usage_error

__all__ = ["register"]

log = logging.getLogger("sinav.train")



def _bag_dir_check(args: argparse.Namespace, names) -> None:
    """--bag-dir / --bag-bz2 checked before anything runs (ValueError naming the flag)."""
    from sinav_core.bags.episodes import check_bag_dir

    if args.bag_dir is None:
        if args.bag_bz2:
            raise ValueError("--bag-bz2 needs --bag-dir")
        return
    check_bag_dir(args.bag_dir, names)


def _supervised(start: Callable[[], Path], errors: tuple[type[Exception], ...], out: Path, done: str) -> int:
    """Run ``start`` (the checks, then a training returning its checkpoint): ``errors`` are one-line
    usage errors, Ctrl-C exits 130 (the training has saved), else ``done`` is logged with the
    checkpoint and ``out``."""
    try:
        checkpoint = start()
    except errors as exc:
        return usage_error(f"sinav train: {exc}")
    except KeyboardInterrupt:
        return 130
    log.info(done, checkpoint, out)
    return 0


def _train_offline(args: argparse.Namespace, config) -> int:
    from sinav_core.bags.transitions import bag_files
    from sinav_core.ddpg.offline import ALGORITHMS, OfflineArgs, OfflineDataError, train_offline

    out = Path(args.out or f"runs/{config.name}_{args.algorithm}_seed{args.seed}")

    def start() -> Path:
        for flag, value in (("--episodes", args.episodes), ("--bag-dir", args.bag_dir)):
            if value is not None:
                raise ValueError(f"{flag} has no meaning with --from-bags (offline training runs no episodes)")
        if args.algorithm not in ALGORITHMS:
            raise ValueError(f"--algorithm must be one of {', '.join(ALGORITHMS)}, got {args.algorithm!r}")
        if args.updates is None or args.updates < 1:
            raise ValueError("--from-bags needs --updates N (N >= 1)")
        if not (args.resume and (out / "checkpoint.pt").is_file()) and not bag_files(args.from_bags):
            raise ValueError(f"--from-bags {' '.join(args.from_bags)}: no .bag files there")
        return train_offline(config, OfflineArgs(
            out=out, bags=tuple(args.from_bags), updates=args.updates, algorithm=args.algorithm, seed=args.seed,
            resume=args.resume, checkpoint_every=args.checkpoint_every_updates, eval_every=args.eval_every or 0,
            eval_episodes=args.eval_episodes, tensorboard=not args.no_tensorboard))

    return _supervised(start, (ValueError, OfflineDataError, FileNotFoundError), out,
                       "done: %s (export with `sinav export %s --out POLICY.pt`)")


def _train(args: argparse.Namespace) -> int:
    from sinav_core.bags.episodes import episode_bag_name
    from sinav_core.ddpg.config import ConfigError, load_config
    from sinav_core.ddpg.train import TrainArgs, train

    try:
        config = load_config(args.config, world=args.world, max_actions=args.max_actions)
    except ConfigError as exc:
        return usage_error(f"sinav train: {exc}")
    if args.from_bags:
        return _train_offline(args, config)
    out = Path(args.out or f"runs/{config.name}_seed{args.seed}")

    def start() -> Path:
        if args.updates is not None or args.algorithm != "td3bc":
            raise ValueError("--updates and --algorithm are for offline training (--from-bags)")
        if not args.resume:
            _bag_dir_check(args, [episode_bag_name(e) for e in range(args.episodes or config.episodes)])
        elif args.bag_bz2 and args.bag_dir is None:
            raise ValueError("--bag-bz2 needs --bag-dir")
        return train(config, TrainArgs(out=out, seed=args.seed, episodes=args.episodes, resume=args.resume,
                                       checkpoint_every=args.checkpoint_every,
                                       eval_every=TrainArgs.eval_every if args.eval_every is None else args.eval_every,
                                       eval_episodes=args.eval_episodes, tensorboard=not args.no_tensorboard,
                                       bag_dir=Path(args.bag_dir) if args.bag_dir else None, bag_bz2=args.bag_bz2,
                                       background_eval=not args.inline_eval,
                                       synchronous_updates=args.synchronous_updates))

    return _supervised(start, (ValueError,), out, "done: %s (plot with `sinav plot training %s`)")


def _plot(args: argparse.Namespace) -> int:
    from sinav_core.ddpg.plots import plot_training

    for path in plot_training(args.run_dir):
        log.info("wrote %s", path)
    return 0


def _export(args: argparse.Namespace) -> int:
    from sinav_core.ddpg.policy import export_policy

    log.info("wrote %s", export_policy(args.run_dir, args.out, best=args.best, episode=args.episode))
    return 0


class _StateKeeping:
    """A policy that keeps the last state it acted on: the one a collision's action came from."""

    def __init__(self, agent) -> None:
        self.agent, self.state = agent, None

    def act(self, state, explore: bool):
        self.state = state
        return self.agent.act(state, explore)


def _movers_seen(state, movers: int) -> dict:
    """Whether any tracked mover was in ``state`` (agents with mover features only)."""
    if not movers:
        return {}
    from sinav_core.preprocessing.state import L_MAX, MOVER_FEATURES

    slots = state[-MOVER_FEATURES * movers:].reshape(movers, MOVER_FEATURES)
    return {"mover_in_state": bool((slots != (L_MAX, 0.0, 0.0, 0.0)).any(axis=1).any())}


def _eval_policy(args: argparse.Namespace) -> int:
    import json

    from tqdm import tqdm

    from sinav_core.bags.episodes import EpisodeBags, episode_bag_name
    from sinav_core.ddpg.policy import PolicyFileError, load_agent
    from sinav_core.ddpg.rollout import held_out_episodes

    try:
        _bag_dir_check(args, [episode_bag_name(e) for e in range(args.episodes)])
        agent = load_agent(args.policy)
    except (ValueError, FileNotFoundError, PolicyFileError) as exc:
        return usage_error(f"sinav eval-policy: {exc}")
    bags = EpisodeBags(Path(args.bag_dir), args.bag_bz2) if args.bag_dir else None
    policy, collisions = _StateKeeping(agent), []

    def note_collision(episode: int, _reward: float, info: dict) -> None:
        if args.collisions and info["collision"]:
            collisions.append({"episode": episode, "reason": info["reason"], **(info["contact"] or {}),
                               **_movers_seen(policy.state, agent.config.movers)})

    with tqdm(total=args.episodes, desc="episodes", unit="ep") as bar:
        stats = held_out_episodes(policy, agent.config, args.episodes, world=args.world, seed=args.seed, progress=bar,
                                  bags=bags, on_episode=note_collision)
    result = {"policy": str(args.policy), "world": args.world or agent.config.world, "seed": args.seed,
              **stats.as_dict()}
    if args.collisions:
        result["collisions"] = collisions
    print(json.dumps(result))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    from sinav_core.ddpg.config import CONFIG_DIR, AgentConfig

    train = subparsers.add_parser(
        "train", help="train a DDPG subgoal agent in fast mode",
        description="Train the DDPG subgoal policy in the fast-mode environment (simulator + costmap + "
                    "planner + pre-processing in one process). Writes episodes.csv (reward, mean Q, "
                    "collision, goal, losses, steps per episode), TensorBoard scalars, config.yaml and an "
                    "atomic checkpoint.pt (networks, optimizers, noise, replay buffer, counters). Ctrl-C "
                    f"(or SIGTERM) saves before exiting; --resume continues. Every --eval-every episodes a "
                    f"noise-free evaluation keeps the best actor (OUT/best_actor.pt, `sinav export --best`) and "
                    f"each evaluated one (OUT/actors/episode_NNNNN.pt; all three are policy files). "
                    f"Configs in {CONFIG_DIR}: the thesis' table5_1_agent1..9 and table5_2_agent1..4 (plain "
                    f"DDPG), and sinav_agent4 (the shipped policy's; docs/training.md).")
    train.add_argument("--config", required=True,
                       help="agent YAML file or a shipped name, e.g. sinav_agent4 or table5_2_agent4")
    train.add_argument("--episodes", type=count,
                       help=f"number of episodes (default: the config's, {AgentConfig.episodes})")
    train.add_argument("--seed", type=int, default=0, help="seeds the agent, noise, buffer and every episode")
    train.add_argument("--out", help="run directory (default runs/NAME_seedS)")
    train.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt")
    train.add_argument("--world", help=f"training world (default: the config's, {AgentConfig.world})")
    train.add_argument("--max-actions", type=count,
                       help=f"actions per episode (default: the config's, {AgentConfig.max_actions})")
    train.add_argument("--checkpoint-every", type=count, default=25, help="episodes between checkpoints")
    train.add_argument("--eval-every", type=int,
                       help="episodes (offline: updates) between noise-free evaluations that keep the best actor "
                            "in OUT/best_actor.pt, each evaluated one in OUT/actors/ and log OUT/evaluations.csv "
                            "(0: none; default 50 episodes online, none offline)")
    train.add_argument("--eval-episodes", type=count, default=20, help="episodes per evaluation")
    train.add_argument("--inline-eval", action="store_true",
                       help="run the evaluations in the training process, pausing the training (default: in a "
                            "worker process on the other core while training goes on; the results are the same)")
    train.add_argument("--synchronous-updates", action="store_true",
                       help="make a step's gradient updates after the step, on its transition too (the shipped "
                            "policy's run; slower) instead of on the earlier transitions while the step runs")
    train.add_argument("--no-tensorboard", action="store_true", help="do not write TensorBoard scalars")
    train.add_argument("--bag-dir", help="also record every training episode as a ROS1 bag DIR/episode_NNNNN.bag "
                                         "(the topics a ddpg_sim.launch run publishes); bags are never overwritten")
    train.add_argument("--bag-bz2", action="store_true", help="BZ2-compress those bags")
    offline = train.add_argument_group(
        "offline training", "Train from recorded episodes without a simulator (`sinav bag collect`, --bag-dir or "
                            "`rosbag record` bags). Same run directory (checkpoints, TensorBoard, best_actor.pt with "
                            "--eval-every, `sinav export`), updates.csv instead of episodes.csv, dataset.json with "
                            "what was read and skipped; --eval-every/--checkpoint-every count updates.")
    offline.add_argument("--from-bags", nargs="+", metavar="DIR_OR_BAG",
                         help="bag files or directories of bags; unusable bags are reported and skipped")
    offline.add_argument("--algorithm", default="td3bc",
                         help="ddpg | td3 | td3bc (TD3+BC, Fujimoto & Gu 2021; default)")
    offline.add_argument("--updates", type=count, help="gradient updates (required with --from-bags)")
    offline.add_argument("--checkpoint-every-updates", type=count, default=5000, help="updates between checkpoints")
    train.set_defaults(handler=_train)

    plot = subparsers.add_parser("plot", help="plots of runs", description="Plots of training runs.")
    plot_sub = plot.add_subparsers(title="plots", metavar="PLOT", required=True)
    training = plot_sub.add_parser(
        "training", help="reward / Q / collision and goal ratio curves of a training run",
        description="PNGs like the thesis' Figures 5.3-5.5 from RUN_DIR/episodes.csv: reward.png and q.png "
                    "(per episode with 200- and 40-episode moving averages) and ratios.png (collision and "
                    "goal ratios, 40-episode moving averages).")
    training.add_argument("run_dir", help="a `sinav train` output directory")
    training.set_defaults(handler=_plot)

    export = subparsers.add_parser(
        "export", help="export a trained policy (actor + config) from a training run",
        description="Write a small policy file (actor weights and agent config, no critic, optimizers or "
                    "replay buffer) from RUN_DIR/checkpoint.pt; `sinav eval --checkpoint` and the DDPG node "
                    "load it like a checkpoint.")
    export.add_argument("run_dir", help="a `sinav train` output directory")
    export.add_argument("--out", required=True, help="policy file to write (e.g. models/NAME.pt)")
    export.add_argument("--best", action="store_true",
                        help="export the best-evaluated actor (RUN_DIR/best_actor.pt) instead of the last one")
    export.add_argument("--episode", type=int,
                        help="export the actor evaluated after EPISODE episodes (RUN_DIR/actors/episode_NNNNN.pt)")
    export.set_defaults(handler=_export)

    score = subparsers.add_parser(
        "eval-policy", help="goal and collision rates of a policy over random-goal episodes",
        description="Run EPISODES noise-free training-style episodes (random start, random reachable goal "
                    "0.5-2 m away, up to the config's action limit) and print one JSON object: goal_rate, "
                    "collision_free_rate, mean_steps, mean_reward. The episodes depend only on --seed, "
                    "not on the policy, so policies compare on the same goals; they never coincide with "
                    "the evaluation episodes `sinav train` selects its best actor on.")
    score.add_argument("policy", help="policy file (sinav export) or training checkpoint")
    score.add_argument("--world", help="world name or file (default: the policy's training world)")
    score.add_argument("--episodes", type=count, default=100, help="number of episodes")
    score.add_argument("--seed", type=int, default=0, help="selects the episodes")
    score.add_argument("--bag-dir", help="also record every episode as a ROS1 bag DIR/episode_NNNNN.bag; bags are "
                                         "never overwritten")
    score.add_argument("--bag-bz2", action="store_true", help="BZ2-compress those bags")
    score.add_argument("--collisions", action="store_true",
                       help="also list each collision: episode, reason, and for a contact the obstacle, the robot's "
                            "forward speed [m/s] and the contact's bearing from its heading [deg] (a standing robot "
                            "hit from the side was walked into); with mover features, whether a mover was in the "
                            "state the last action came from")
    score.set_defaults(handler=_eval_policy)
