"""``sinav sweep``: agent configs x seeds trained and evaluated as Ray trials (docs/sweeps.md)."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from sinav_core.cli.types import count, ray_address, usage_error

__all__ = ["register"]

log = logging.getLogger("sinav.sweep")

#: ``--configs all``: the thesis' 13 agents (Tables 5.1 and 5.2).
THESIS_CONFIGS = tuple(f"table5_1_agent{i}" for i in range(1, 10)) + tuple(f"table5_2_agent{i}" for i in range(1, 5))


def _seeds(text: str) -> tuple[int, ...]:
    try:
        seeds = tuple(int(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated whole numbers, e.g. 0,1,2, got {text!r}") from None
    if len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise argparse.ArgumentTypeError(f"seeds must be distinct and >= 0, got {text!r}")
    return seeds


def _trials(args: argparse.Namespace):
    """The sweep's trials in table order (configs as given, then seeds); bad configs raise ConfigError."""
    from sinav_core.ddpg.config import load_config
    from sinav_core.sweep import SweepError, SweepTrial

    names = [part for item in args.configs.split(",") if item
             for part in (THESIS_CONFIGS if item == "all" else (item,))]
    if not names:
        raise SweepError("--configs: give `all` or comma-separated config names or YAML files")
    trials, seen = [], {}
    for source in dict.fromkeys(names):
        # A file is passed on as an absolute path: the trials may run in another working directory.
        source = str(Path(source).resolve()) if Path(source).is_file() else source
        config = load_config(source, world=args.world, max_actions=args.max_actions)
        if config.name in seen:
            raise SweepError(f"--configs: {seen[config.name]} and {source} are both named {config.name!r}; "
                             f"trials are named after their config's name field")
        seen[config.name] = source
        episodes = args.episodes or config.episodes
        if args.eval_every > episodes:
            raise SweepError(f"--eval-every {args.eval_every} is more than {config.name}'s {episodes} episodes: "
                             f"its trial would have no best actor to evaluate")
        trials += [SweepTrial(source, config.name, seed, episodes) for seed in args.seeds]
    return trials


def _handle(args: argparse.Namespace) -> int:
    from sinav_core.evaluation.report import resolve_worlds
    from sinav_core.raytasks import LOCAL, RayConnectError
    from sinav_core.sweep import SweepError, SweepSettings, run_sweep

    try:
        trials = _trials(args)
        settings = SweepSettings(episodes=args.episodes, eval_every=args.eval_every, eval_episodes=args.eval_episodes,
                                 checkpoint_every=args.checkpoint_every, policy_episodes=args.policy_episodes,
                                 eval_worlds=tuple(resolve_worlds(args.eval_worlds.split(","))[0]),
                                 eval_trials=args.eval_trials, world=args.world, max_actions=args.max_actions,
                                 cpus_per_trial=args.cpus_per_trial)
        summary = run_sweep(trials, settings, Path(args.out), address=args.address or LOCAL,
                            max_concurrent=args.max_concurrent)
    except (SweepError, RayConnectError) as exc:
        return usage_error(f"sinav sweep: {exc}")
    except KeyboardInterrupt:
        log.warning("interrupted: rerun the same command to resume (finished trials are kept, the others resume "
                    "from their checkpoints)")
        return 130
    print((Path(args.out) / "results.md").read_text())
    return 1 if summary["failed"] else 0


def register(subparsers: argparse._SubParsersAction) -> None:
    from sinav_core.params import field_help
    from sinav_core.sweep.trial import SweepSettings

    helps = field_help(SweepSettings)
    parser = subparsers.add_parser(
        "sweep", help="train and evaluate agent configs x seeds in parallel on Ray (Tables 5.1/5.2, RLP1-RLP4)",
        description="Every (config, seed) is a Ray trial: `sinav train` (with its periodic selection evaluations "
                    "and checkpoints), then its best actor on fresh training-world episodes (`sinav eval-policy`) "
                    "and in the test worlds (`sinav eval`). Without --address an embedded local Ray uses this "
                    "machine's cores; with --address the trials run on that Ray cluster (`ray start --head`; every "
                    "node needs this workspace and OUT at the same paths: docs/sweeps.md). Rerun with the same --out "
                    "to resume: finished trials are skipped, the others resume from their checkpoints; a failing "
                    "trial is reported and the others go on (exit code 1). Writes OUT/results.md/.csv/.json (the "
                    "thesis' Tables 5.1/5.2 layout, mean ± std over seeds, RLP1-RLP4 by the documented rule, the "
                    "sweep's core usage), OUT/curves/CONFIG.png, OUT/rlp/ and OUT/trials/NAME_seedS/.")
    parser.add_argument("--configs", required=True,
                        help="`all` (the thesis' 13: table5_1_agent1..9, table5_2_agent1..4) and/or comma-separated "
                             "shipped config names or YAML files, e.g. all,sinav_agent4")
    parser.add_argument("--seeds", type=_seeds, default=(0,), help="comma-separated training seeds (default 0)")
    parser.add_argument("--episodes", type=count, help=helps["episodes"])
    parser.add_argument("--eval-every", type=count, default=SweepSettings.eval_every, help=helps["eval_every"] + " (default %(default)s)")
    parser.add_argument("--eval-episodes", type=count, default=SweepSettings.eval_episodes,
                        help=helps["eval_episodes"] + " (default %(default)s)")
    parser.add_argument("--checkpoint-every", type=count, default=SweepSettings.checkpoint_every,
                        help=helps["checkpoint_every"] + " (default %(default)s)")
    parser.add_argument("--policy-episodes", type=count, default=SweepSettings.policy_episodes,
                        help=helps["policy_episodes"] + " (default %(default)s)")
    parser.add_argument("--eval-worlds", default=",".join(SweepSettings.eval_worlds),
                        help=f"comma-separated {helps['eval_worlds']} (default %(default)s)")
    parser.add_argument("--eval-trials", type=count, default=SweepSettings.eval_trials, help=helps["eval_trials"] + " (default %(default)s)")
    parser.add_argument("--world", help=helps["world"])
    parser.add_argument("--max-actions", type=count, help=helps["max_actions"])
    parser.add_argument("--address", type=ray_address,
                        help="HOST:PORT of a running Ray cluster's head (`ray start --head` prints it); default: an "
                             "embedded local Ray with this machine's cores")
    parser.add_argument("--cpus-per-trial", type=count, default=SweepSettings.cpus_per_trial,
                        help=helps["cpus_per_trial"] + " (default %(default)s)")
    parser.add_argument("--max-concurrent", type=count,
                        help="trials running at once (default: as many as the cluster's CPUs allow)")
    parser.add_argument("--out", required=True, help="sweep directory (results, trials; rerun with it to resume)")
    parser.set_defaults(handler=_handle)
