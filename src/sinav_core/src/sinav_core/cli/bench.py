"""``sinav bench``: speed and quality figures, printed (``--json``: one JSON object)."""

from __future__ import annotations

import argparse
import json

from sinav_core.cli.types import count, non_negative_float, positive_float

__all__ = ["register"]


def _print(result: dict, as_json: bool) -> int:
    print(json.dumps(result, indent=None if as_json else 2))
    return 0


def _bench(bench_sub, name: str, handler, help: str, description: str, json_help: str = "one JSON object on one line"):
    """A benchmark's parser with the --json flag every benchmark has."""
    parser = bench_sub.add_parser(name, help=help, description=description)
    parser.add_argument("--json", action="store_true", help=json_help)
    parser.set_defaults(handler=handler)
    return parser


def _sim(args: argparse.Namespace) -> int:
    from sinav_sim.bench import bench_sim

    return _print(bench_sim(tuple(args.worlds.split(",")), args.seconds, args.seed), args.json)


def _nav(args: argparse.Namespace) -> int:
    from sinav_core.benchmarks.nav import bench_nav

    result = bench_nav(tuple(args.worlds.split(",")), args.trials, args.seed, args.timeout,
                       progress=not args.json, far_trials=args.far_trials or 0, command_latency=args.command_latency)
    if not args.json:       # (the trial-by-trial outcomes are for nav-compare, which reads --json results)
        for section in ("worlds", "far_worlds"):
            for world in result[section].values():
                world.pop("outcomes")
    return _print(result, args.json)


def _nav_compare(args: argparse.Namespace) -> int:
    from pathlib import Path

    from sinav_core.benchmarks.nav import NavCompareError, compare_nav, comparison_table

    results = []
    for path in (args.base, args.new):
        try:
            results.append(json.loads(Path(path).read_text()))
        except (OSError, UnicodeDecodeError) as exc:
            raise NavCompareError(f"{path}: cannot be read ({exc.strerror if isinstance(exc, OSError) else exc})") \
                from None
        except json.JSONDecodeError as exc:
            raise NavCompareError(f"{path}: not JSON ({exc.msg} at line {exc.lineno}); expected the output of "
                                  f"`sinav bench nav --json`") from None
        if not isinstance(results[-1], dict):
            raise NavCompareError(f"{path}: expected the JSON object `sinav bench nav --json` prints")
    comparison = compare_nav(*results, sources=(args.base, args.new))
    if args.json:
        return _print(comparison, True)
    # the files' names head the columns, unless they are alike
    names = (Path(args.base).stem, Path(args.new).stem)
    print(comparison_table(comparison, names if names[0] != names[1] else ("base", "new")))
    return 0


def _nav_ros(args: argparse.Namespace) -> int:
    from sinav_core.benchmarks.nav_ros import bench_nav_ros

    return _print(bench_nav_ros(args.world, args.trips, args.rate, args.seed, progress=not args.json), args.json)


def _clusters(args: argparse.Namespace) -> int:
    from pathlib import Path

    from sinav_core.benchmarks.clusters import DATASET, bench_clusters, make_dataset

    if args.make_dataset or not DATASET.is_file():
        make_dataset()
    result = bench_clusters(Path(args.out), args.repeats, progress=not args.json)
    if not args.json:
        print(Path(result["table"]).read_text())
        print("pictures: " + ", ".join(result["pictures"]))
        return 0
    return _print(result, True)


def _preprocess(args: argparse.Namespace) -> int:
    from sinav_core.benchmarks.clusters import bench_preprocess

    return _print(bench_preprocess(args.repeats), args.json)


def _ddpg(args: argparse.Namespace) -> int:
    from sinav_core.benchmarks.ddpg import bench_ddpg

    return _print(bench_ddpg(args.config, args.updates, args.env_steps, args.seed), args.json)


def _bags(args: argparse.Namespace) -> int:
    from sinav_core.benchmarks.bags import bench_bags

    return _print(bench_bags(args.bags, args.episodes, args.config, args.updates, args.seed, args.repeats), args.json)


def _fusion(args: argparse.Namespace) -> int:
    from sinav_core.benchmarks.fusion import bench_fusion

    return _print(bench_fusion(args.policy, args.repeats, args.seed), args.json)


def _tracking(args: argparse.Namespace) -> int:
    from sinav_core.benchmarks.tracking import bench_tracking

    return _print(bench_tracking(tuple(args.worlds.split(",")), args.seconds, args.seed, not args.no_sonars),
                  args.json)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("bench", help="benchmarks that print their figures (JSON)",
                                   description="Benchmarks. Each prints its figures; --json prints one JSON "
                                               "object on one line for scripts.")
    bench_sub = parser.add_subparsers(title="benchmarks", metavar="BENCH", required=True)
    sim = _bench(
        bench_sub, "sim", _sim,
        help="simulator real-time factor (physics only; physics + laser + sonars)",
        description="Real-time factor of the simulator in one process: simulated seconds per wall second, "
                    "with physics only (rtf_physics) and with the laser and sonars at their rates "
                    "(rtf_sensors). Top-level figures are the minimum over the worlds.")
    sim.add_argument("--worlds", default="office,dynamic_1", help="comma-separated world names or paths")
    sim.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per run")
    sim.add_argument("--seed", type=int, default=0)
    nav = _bench(
        bench_sub, "nav", _nav, json_help="one JSON object on one line (no progress bar)",
        help="costmap/planner speed and planner-only success in the test worlds",
        description="Local and global costmap update and global planning times (median, p95; the global "
                    "plans are on the 10 x 10 m global costmap), and point-to-point "
                    "navigation with random reachable goals (planner only, no RL): success rate and trials "
                    "with a collision (and those where the robot stood when hit: a moving obstacle ran into it; "
                    "each first contact's cause from the tracks a second before it: static, untracked, "
                    "not_moving, mispredicted or predicted, counted in contact_causes), "
                    "pooled over the static worlds (success_rate, collisions) and the "
                    "dynamic ones (*_dynamic; feasible_success_rate_dynamic over the goals that stay clear of "
                    "the moving obstacles for 5 s on end within the trial), and per world, with the tracker's "
                    "time per scan and each rate's 95 % Wilson interval (*_ci95). With --far-trials, far trips too: from anywhere "
                    "in the free space to a goal 5-8 m away behind an obstacle (far_*, far_worlds).")
    nav.add_argument("--worlds", default="static_1,static_2,static_3,dynamic_1,dynamic_2",
                     help="comma-separated world names or paths")
    nav.add_argument("--trials", type=count, default=20, help="trials per world")
    nav.add_argument("--seed", type=int, default=0)
    nav.add_argument("--timeout", type=float, default=60.0, help="simulated seconds per trial")
    nav.add_argument("--far-trials", type=count, default=None,
                     help="far trips per world (5-8 m behind an obstacle, 90 s each); none by default")
    nav.add_argument("--command-latency", type=non_negative_float, default=0.0,
                     help="seconds from a command to the motors (SimConfig.command_latency: the delay a ROS graph "
                          "adds, which fast mode has not; docs/benchmarks.md: what 0.04 and 0.1 cost); 0 by default")
    nav_compare = _bench(
        bench_sub, "nav-compare", _nav_compare,
        help="two bench nav results of the same trials, compared trial by trial",
        description="Read two `sinav bench nav --json` results of the same seed and trials (before and after a "
                    "change) and list, per world and for the far trips, the trials where the second did better "
                    "and worse: success over the feasible goals, and trials without a contact, with the exact "
                    "sign test's p-value of that split (the chance of one at least as uneven from a change that "
                    "made no difference; a change in one early decision reshuffles a few trials either way). "
                    "Trials are numbered from 0 in the run's order. Results of another seed or other time limits, "
                    "or whose goals differ, are refused (the command latency is not checked: comparing two "
                    "latencies is one use); worlds only one of them ran are left out, with a warning. A Markdown table, or --json.")
    nav_compare.add_argument("base", help="the first result (before the change), a JSON file")
    nav_compare.add_argument("new", help="the second result (after it)")
    nav_ros = _bench(
        bench_sub, "nav-ros", _nav_ros,
        help="far trips through the ROS graph with an ordinary actionlib client",
        description="sim_navigation.launch on a private roscore and a MoveBaseAction client: the far trips of "
                    "bench nav (start teleported anywhere in the free space, goal 5-8 m away behind an obstacle, "
                    "map frame); success rate, trips with a contact (and which), mean time, the failures' result texts, "
                    "and how far behind the laser move_base's commands come (command_after_tracks_ms).")
    nav_ros.add_argument("--world", default="static_1", help="world name or path")
    nav_ros.add_argument("--trips", type=count, default=20)
    nav_ros.add_argument("--rate", type=positive_float, default=1.0,
                         help="simulator real-time factor: 1 (the launch file's) by default; faster needs the CPU "
                              "to keep up (on 2 cores the dynamic worlds' graph falls behind at 3: docs/benchmarks.md)")
    nav_ros.add_argument("--seed", type=int, default=0)
    clusters = _bench(
        bench_sub, "clusters", _clusters,
        help="the thesis' clustering pilot: DBSCAN / Mean Shift / BIRCH x thresholds x boundary",
        description="Redo the thesis' pilot (§5.1) on 18 simulator costmaps (bags/pilot_costmaps.npz): "
                    "thresholds 0.30 and 0.95, DBSCAN vs Mean Shift vs BIRCH, closest point vs alpha shape. "
                    "Writes clusters.md/.csv/.json (median and p95 time, clusters, and quality against the "
                    "simulator's ground truth: merged, split, closest-point error), bar charts of the times "
                    "and cluster pictures into --out.")
    clusters.add_argument("--out", default="runs/bench_clusters", help="output directory")
    clusters.add_argument("--repeats", type=count, default=3, help="timed runs per costmap and combination")
    clusters.add_argument("--make-dataset", action="store_true", help="regenerate the 18 costmaps first")
    preprocess = _bench(
        bench_sub, "preprocess", _preprocess,
        help="default pre-processing pipeline speed vs sklearn's BIRCH",
        description="Time the default pipeline (threshold 0.30 -> BIRCH on pooled cells -> closest points -> "
                    "14-element state) over the 18 pilot costmaps (median_ms, p95_ms), in alternating "
                    "rounds beside the same pipeline with scikit-learn's BIRCH (sklearn_birch_median_ms, "
                    "speedup_vs_sklearn_birch), and plain sklearn BIRCH + single linkage on every occupied "
                    "cell (naive_birch_median_ms), with the quality figures of all three.")
    preprocess.add_argument("--repeats", type=count, default=5)
    ddpg = _bench(
        bench_sub, "ddpg", _ddpg,
        help="DDPG updates per second and training-environment steps per second",
        description="Gradient updates per second for an agent's network sizes at its batch size "
                    "(updates_per_s), and subgoal actions per second of the fast-mode training environment "
                    "(episode_steps_per_s, with simulated seconds per step and the real-time factor), and the "
                    "torch thread count they ran with (OMP_NUM_THREADS sets it; the figures depend on it and on "
                    "whatever else runs on the machine).")
    ddpg.add_argument("--config", default="table5_2_agent4", help="agent config name or YAML path")
    ddpg.add_argument("--updates", type=count, default=300, help="timed gradient updates (after 10 untimed)")
    ddpg.add_argument("--env-steps", type=count, default=60,
                      help="timed environment steps (an untrained agent acting with exploration noise)")
    ddpg.add_argument("--seed", type=int, default=0, help="seeds the networks, the synthetic buffer and the episodes")
    fusion = _bench(
        bench_sub, "fusion", _fusion,
        help="shared-intelligence fusion and whole-decision time on the 160 x 160 window",
        description="Time the five policy grids + fusion + argmax (fusion_ms_median, with a live user command "
                    "and an RL subgoal) and a whole decision including the pre-processing state and the RL "
                    "actor (decision_ms_median), on costmaps recorded from a fast-mode run of the "
                    "shared-intelligence experiment.")
    fusion.add_argument("--policy", default=None, help="DDPG policy for the RL proposal (default: the shipped one)")
    fusion.add_argument("--repeats", type=count, default=5, help="timed passes over the recorded costmaps")
    fusion.add_argument("--seed", type=int, default=0)
    tracking = _bench(
        bench_sub, "tracking", _tracking,
        help="moving-obstacle tracking against ground truth (position / velocity RMSE, identity switches, time)",
        description="Drive the planner through random goals in each world while every laser scan (with the "
                    "sonars of its tick) goes through the detection and the Kalman tracker; match the confirmed "
                    "tracks to the moving obstacles' true centres and velocities and report position_rmse_m, "
                    "velocity_rmse_mps (all confirmed tracks and those at least 1 s old), velocity_rmse_steady_mps "
                    "(at least 1 s after the obstacle's true velocity changed: its back-and-forth paths turn at once) "
                    "and velocity_rmse_truth_late_mps (the true velocity 0.3 s late, on the same matches: what the "
                    "instant turns cost an estimator that needs three scans to see one), matched_moving (the share "
                    "of matches called moving), identity_switches, behind_tracked (the share of scans with an "
                    "obstacle behind the robot within 1.5 m, outside the laser's view, that a track matched), the "
                    "per-scan update time, and the tracker's update time with 10 synthetic tracks.")
    tracking.add_argument("--worlds", default="dynamic_1,dynamic_2", help="comma-separated worlds with moving obstacles")
    tracking.add_argument("--seconds", type=positive_float, default=60.0, help="simulated seconds per world")
    tracking.add_argument("--seed", type=int, default=0)
    tracking.add_argument("--no-sonars", action="store_true",
                          help="feed the tracker the laser alone (behind_tracked: what the sonars add)")
    bags = _bench(
        bench_sub, "bags", _bags,
        help="offline training speed: reading episode bags into transitions, TD3+BC updates per second",
        description="Read DDPG episode bags into training transitions (read_mb_per_s: bag bytes per second, "
                    "best of --repeats; transitions_per_s) and time TD3+BC gradient updates on them "
                    "(updates_per_s). Without --bags it first records --episodes noisy-planner office episodes "
                    "into a temporary directory (write_mb_per_s, simulation included); those files are in "
                    "the page cache, so the read figure is a warm-cache one.")
    bags.add_argument("--bags", nargs="+", help="bag files or directories to read (default: record --episodes)")
    bags.add_argument("--episodes", type=count, default=20, help="episodes to record when no --bags are given")
    bags.add_argument("--config", default="sinav_offline", help="agent config (state size, networks, batch size)")
    bags.add_argument("--updates", type=count, default=300, help="timed TD3+BC updates (after 10 untimed)")
    bags.add_argument("--repeats", type=count, default=3, help="timed reading passes")
    bags.add_argument("--seed", type=int, default=0)
