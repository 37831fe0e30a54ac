"""Planner-only navigation: costmap and planning speed, and point-to-point success in the test worlds.

Each trial resets the world with its own seed (random start pose in the start region), draws a
goal in the goal region that is reachable by ground truth (static geometry, footprint + 10 cm) and at
least 1 m away, and lets the navigator drive there (no RL, no fusion), with a 60 s limit. Each far
trip starts anywhere in the world's free space and goes to a goal 5-8 m away with an obstacle on
the straight line (``sample_far_trip``): beyond the local window, found by the global planner.

In a world with moving obstacles a goal counts as *feasible* when, within the trial's time limit,
it stays clear of every moving obstacle (by the robot's radius and ``_CLEAR_MARGIN``) for
``_FREE_WINDOW`` seconds on end: in dynamic_1 and dynamic_2 every goal lies in some obstacle's
path, and some lie where a slow trolley or table covers them nearly all the time. Success is
reported over all goals and over the feasible ones; contacts over all trials, and separately those
where a moving obstacle ran into the robot while it stood. Each rate comes with its 95 % Wilson
interval (``*_ci95``): over 60 trials a difference of a few trials is within it. Two runs of the
same trials (before and after a change) are compared trial by trial by :func:`compare_nav`.

Each trial's first contact gets a cause (:func:`contact_cause`), from what the tracker knew
``CONTACT_LEAD`` seconds before it, about what the robot needs to get out of the way: a
``static`` obstacle (a wall or a box: the costmap's business); a moving one ``untracked`` (no
known track within ``_TRACK_MATCH`` of its true centre), ``not_moving`` (tracked, not called
moving: not given way to), ``mispredicted`` (moving, but its constant-velocity prediction for the
time of the contact was more than ``_PREDICTION_ERROR`` off: it turned, or the track was poor) or
``predicted`` (foreseen: the robot did not get out of the way). The counts say where the contacts
come from: tracking, prediction or the guard.
"""

from __future__ import annotations

import logging
import math
from collections import Counter, deque
from collections.abc import Iterable

import numpy as np
from tqdm import tqdm

from sinav_core.evaluation.metrics import wilson_interval, won_and_lost
from sinav_core.stack import NavOutcome, NavStack
from sinav_sim.reachability import sample_far_trip, sample_reachable_goal
from sinav_sim.se2 import compose
from sinav_sim.seeding import far_trip_seed, nav_benchmark_seed
from sinav_sim.robot import SimConfig
from sinav_sim.simulator import CollisionEvent, Simulator, SimulatorError, Tick
from sinav_sim.world import World

__all__ = ["CONTACT_CAUSES", "CONTACT_LEAD", "STATIC_WORLDS", "DYNAMIC_WORLDS", "NavCompareError", "TrackWitness",
           "bench_nav", "compare_nav", "comparison_table", "contact_cause"]

_log = logging.getLogger(__name__)

STATIC_WORLDS = ("static_1", "static_2", "static_3")
DYNAMIC_WORLDS = ("dynamic_1", "dynamic_2")


#: [m] room beyond the robot's radius a free goal keeps from every moving obstacle
_CLEAR_MARGIN = 0.05
#: [s] how long a feasible goal stays free on end (a robot waiting nearby has time to get there)
_FREE_WINDOW = 5.0


#: why a trial's first contact came (see the module), in the order of the stack's stages
CONTACT_CAUSES = ("static", "untracked", "not_moving", "mispredicted", "predicted")
#: [s] how long before a contact the tracks are judged
CONTACT_LEAD = 1.0
#: [m] a known track this far from a moving obstacle's true centre is not its track
_TRACK_MATCH = 0.5
#: [m] a prediction this far from the obstacle's true centre at the contact was wrong
_PREDICTION_ERROR = 0.2
#: [s] scan times are multiples of the physics tick: 1.2 - 1.0 is a little less than 0.2
_TIME_TOLERANCE = 1e-9


class TrackWitness:
    """Keeps, scan by scan until the first contact, the known tracks of a stack's tracker in the
    map frame (x, y, vx, vy, moving): those of the last ``CONTACT_LEAD`` seconds and the newest
    one older than that. Pass :meth:`observe` to ``NavStack.navigate``."""

    def __init__(self, stack: NavStack) -> None:
        self.stack = stack
        self.snapshots: deque[tuple[float, np.ndarray]] = deque()
        self.touched = False

    def observe(self, tick: Tick) -> None:
        if self.touched:
            return
        self.touched = bool(tick.collisions)
        tracker = self.stack.tracker
        if tick.scan is None or tracker is None:
            return
        origin = self.stack.sim.odom_origin         # (the stack's map -> odom: its goals go through it)
        c, s = math.cos(origin[2]), math.sin(origin[2])
        rows = []
        for track in tracker.known:
            x, y, _ = compose(origin, (*track.position, 0.0))
            vx, vy = track.velocity
            rows.append((x, y, c * vx - s * vy, s * vx + c * vy, float(track.moving)))
        self.snapshots.append((tick.time, np.array(rows, dtype=float).reshape(-1, 5)))
        while len(self.snapshots) > 1 and self.snapshots[1][0] <= tick.time - CONTACT_LEAD + _TIME_TOLERANCE:
            self.snapshots.popleft()


def contact_cause(world: World, contact: CollisionEvent, snapshots: Iterable[tuple[float, np.ndarray]]) -> str:
    """Why ``contact`` came (one of ``CONTACT_CAUSES``, see the module), from ``snapshots``
    ((time, tracks (N, 5) in the map frame: x, y, vx, vy, moving), oldest first, as
    :class:`TrackWitness` keeps them): the newest one at least ``CONTACT_LEAD`` before the
    contact, or the oldest for a contact sooner after the start. Without any (no tracker, or a
    contact before the first scan) a moving obstacle counts as untracked. The obstacle's track is
    the known one nearest its true centre."""
    obstacle = next((o for o in world.moving if o.name == contact.obstacle), None)
    if obstacle is None:
        return "static"
    snapshots = list(snapshots)
    if not snapshots:
        return "untracked"
    then, tracks = next((s for s in reversed(snapshots) if s[0] <= contact.time - CONTACT_LEAD + _TIME_TOLERANCE),
                        snapshots[0])
    if not len(tracks):
        return "untracked"
    distances = np.hypot(*(tracks[:, :2] - np.array(obstacle.position(then))).T)
    if distances.min() > _TRACK_MATCH:
        return "untracked"
    x, y, vx, vy, moving = tracks[int(np.argmin(distances))]
    if not moving:
        return "not_moving"
    ahead = contact.time - then
    error = math.dist((x + vx * ahead, y + vy * ahead), obstacle.position(contact.time))
    return "mispredicted" if error > _PREDICTION_ERROR else "predicted"


class _Trials:
    """One world's trials (region trials or far trips) as they are run, and their summary."""

    def __init__(self) -> None:
        self.outcomes: list[NavOutcome] = []
        self.feasible: list[bool] = []
        self.causes: list[str | None] = []
        self.recoveries: list[int] = []

    def run(self, sim: Simulator, stack: NavStack, goal, timeout: float) -> None:
        """``stack`` drives to ``goal``; keeps the outcome, whether the goal was feasible, the first
        contact's cause (None: no contact) and how many recovery behaviours ran."""
        self.feasible.append(goal_feasible(sim, goal, timeout))
        witness = TrackWitness(stack)
        outcome = stack.navigate(goal, timeout=timeout, observe=witness.observe)
        self.outcomes.append(outcome)
        self.causes.append(contact_cause(sim.world, outcome.collisions[0], witness.snapshots)
                           if outcome.collisions else None)
        self.recoveries.append(len(stack.navigator.recovery_log))

    def summary(self) -> dict:
        return _summary(self.outcomes, self.recoveries, self.feasible, self.causes)


def goal_feasible(sim: Simulator, goal, timeout: float) -> bool:
    """Whether ``goal`` (map frame) stays free for ``_FREE_WINDOW`` s on end within ``timeout`` s
    from now (see above); always true without moving obstacles."""
    if not sim.world.moving:
        return True
    times = sim.time + np.arange(0.0, timeout, 0.1)
    free = np.all([o.distance((goal[0], goal[1]), times) >= sim.config.robot.radius + _CLEAR_MARGIN
                   for o in sim.world.moving], axis=0)
    run, needed = 0, int(round(_FREE_WINDOW / 0.1))
    for ok in free:
        run = run + 1 if ok else 0
        if run >= needed:
            return True
    return False


def _ms(values: list[float], q: float) -> float:
    return round(float(np.percentile(values, q)) * 1000, 3) if values else float("nan")


def _hit_while_standing(outcome) -> bool:
    """Whether the trial's first contact came while the robot stood (under 5 cm/s over the 0.2 s
    before it): a moving obstacle ran into it, rather than it into something."""
    if not outcome.collisions:
        return False
    t, xy = outcome.trajectory[:, 0], outcome.trajectory[:, 1:]
    at = outcome.collisions[0].time
    before = (t >= at - 0.2) & (t <= at)
    if before.sum() < 2:
        return False
    path = xy[before]
    return float(np.hypot(*(path[-1] - path[0]))) / max(float(np.ptp(t[before])), 1e-9) < 0.05


def _interval(count: int, trials: int) -> list[float] | None:
    return [round(bound, 3) for bound in wilson_interval(count, trials)] if trials else None


def _summary(outcomes: list, recoveries: list[int], feasible: list[bool], causes: list[str | None]) -> dict:
    successes = [o for o in outcomes if o.succeeded]
    feasible_outcomes = [o for o, ok in zip(outcomes, feasible) if ok]
    feasible_successes = sum(o.succeeded for o in feasible_outcomes)
    collided = sum(bool(o.collisions) for o in outcomes)
    return {
        "trials": len(outcomes),
        "success_rate": round(len(successes) / len(outcomes), 4),
        "success_rate_ci95": _interval(len(successes), len(outcomes)),
        "feasible_trials": len(feasible_outcomes),
        "feasible_success_rate": round(feasible_successes / len(feasible_outcomes), 4)
        if feasible_outcomes else None,
        "feasible_success_rate_ci95": _interval(feasible_successes, len(feasible_outcomes)),
        "trials_with_collision": collided,
        "collision_rate": round(collided / len(outcomes), 4),
        "collision_rate_ci95": _interval(collided, len(outcomes)),
        "trials_hit_while_standing": sum(_hit_while_standing(o) for o in outcomes),
        "contact_causes": {cause: causes.count(cause) for cause in CONTACT_CAUSES},
        "trials_with_recovery": sum(count > 0 for count in recoveries),
        # trial by trial, for ``compare_nav``: two runs of the same seed have the same trials
        "outcomes": [{"feasible": bool(ok), "succeeded": o.succeeded, "contact": bool(o.collisions), "cause": cause}
                     for o, ok, cause in zip(outcomes, feasible, causes, strict=True)],
        "mean_time_s": round(float(np.mean([o.duration for o in successes])), 2) if successes else None,
        "mean_path_m": round(float(np.mean([o.path_length for o in successes])), 2) if successes else None,
        "failures": dict(Counter(o.reason.split(" (")[0].split(" for ")[0] for o in outcomes if not o.succeeded)),
    }


def _far_trips(sim: Simulator, stack: NavStack, seed: int, trials: int, timeout: float, bar) -> dict:
    """``trials`` far trips (5-8 m behind an obstacle) in ``sim``'s world."""
    trips = _Trials()
    for trial in range(trials):
        rng = np.random.default_rng(far_trip_seed(seed, sim.world.name, trial))
        while True:
            start, goal = sample_far_trip(sim.world, rng)
            try:
                sim.reset(seed=int(rng.integers(2**31)), pose=start)
                break
            except SimulatorError:   # a moving obstacle stands on the start: draw another trip
                continue
        stack.reset_perception()
        trips.run(sim, stack, goal, timeout)
        bar.update()
    return trips.summary()


def bench_nav(worlds: tuple[str, ...] = STATIC_WORLDS + DYNAMIC_WORLDS, trials: int = 20, seed: int = 0,
              timeout: float = 60.0, progress: bool = True, far_trials: int = 0, far_timeout: float = 90.0,
              command_latency: float = 0.0) -> dict:
    timings: dict[str, list[float]] = {"costmap_update": [], "global_costmap_update": [], "plan": [], "tracking": []}
    per_world: dict[str, dict] = {}
    far: dict[str, dict] = {}
    bar = tqdm(total=len(worlds) * (trials + far_trials), desc="bench nav", unit="trial", disable=not progress)
    for name in worlds:
        sim = Simulator(name, SimConfig(command_latency=command_latency), seed=seed)
        stack = NavStack(sim, profile=True)
        region = _Trials()
        for trial in range(trials):
            start = sim.reset(seed=nav_benchmark_seed(seed, name, trial))
            stack.reset_perception()
            region.run(sim, stack, sample_reachable_goal(sim.world, start, sim.rng, min_distance=1.0), timeout)
            bar.update()
        if trials:
            per_world[name] = region.summary()
        if far_trials:
            far[name] = _far_trips(sim, stack, seed, far_trials, far_timeout, bar)
        for key in timings:
            timings[key].extend(stack.timings[key])
    bar.close()

    def pooled(group: tuple[str, ...], results: dict) -> tuple[float | None, int, int]:
        names = [w for w in worlds if w in group and w in results]
        count = sum(results[w]["trials"] for w in names)
        if not count:
            return None, 0, 0
        rate = sum(results[w]["success_rate"] * results[w]["trials"] for w in names) / count
        return round(rate, 4), sum(results[w]["trials_with_collision"] for w in names), count

    def pooled_feasible(group: tuple[str, ...], results: dict) -> float | None:
        names = [w for w in worlds if w in group and w in results and results[w]["feasible_trials"]]
        count = sum(results[w]["feasible_trials"] for w in names)
        return round(sum(results[w]["feasible_success_rate"] * results[w]["feasible_trials"] for w in names)
                     / count, 4) if count else None

    static_rate, static_collisions, static_trials = pooled(STATIC_WORLDS, per_world)
    dynamic_rate, dynamic_collisions, dynamic_trials = pooled(DYNAMIC_WORLDS, per_world)
    others = tuple(w for w in worlds if w not in STATIC_WORLDS + DYNAMIC_WORLDS)
    other_rate, other_collisions, other_trials = pooled(others, per_world)
    far_static_rate, far_static_collisions, far_static_trials = pooled(STATIC_WORLDS + others, far)
    far_dynamic_rate, far_dynamic_collisions, far_dynamic_trials = pooled(DYNAMIC_WORLDS, far)
    return {
        "seed": seed,
        "timeout_s": timeout,
        "far_timeout_s": far_timeout,
        "costmap_update_ms_median": _ms(timings["costmap_update"], 50),
        "costmap_update_ms_p95": _ms(timings["costmap_update"], 95),
        "global_costmap_update_ms_median": _ms(timings["global_costmap_update"], 50),
        "global_costmap_update_ms_p95": _ms(timings["global_costmap_update"], 95),
        "global_plan_ms_median": _ms(timings["plan"], 50),
        "global_plan_ms_p95": _ms(timings["plan"], 95),
        "tracking_ms_median": _ms(timings["tracking"], 50),
        "success_rate": static_rate if static_trials else other_rate,
        "collisions": static_collisions if static_trials else other_collisions,
        "trials": static_trials if static_trials else other_trials,
        "success_rate_dynamic": dynamic_rate,
        "feasible_success_rate_dynamic": pooled_feasible(DYNAMIC_WORLDS, per_world),
        "collisions_dynamic": dynamic_collisions,
        "collisions_dynamic_hit_while_standing": sum(per_world[w]["trials_hit_while_standing"]
                                                     for w in DYNAMIC_WORLDS if w in per_world),
        "trials_dynamic": dynamic_trials,
        "far_success_rate": far_static_rate,
        "far_collisions": far_static_collisions,
        "far_trials": far_static_trials,
        "far_success_rate_dynamic": far_dynamic_rate,
        "far_collisions_dynamic": far_dynamic_collisions,
        "far_trials_dynamic": far_dynamic_trials,
        "collisions_counted_as": "trials with at least one contact",
        "command_latency_s": command_latency,
        "worlds": per_world,
        "far_worlds": far,
    }


class NavCompareError(ValueError):
    """Two ``bench nav`` results that cannot be compared trial by trial."""


def _outcomes(result: dict, section: str, world: str, source: str) -> list[dict]:
    worlds = result.get(section)
    entry = worlds.get(world) if isinstance(worlds, dict) else None
    outcomes = entry.get("outcomes") if isinstance(entry, dict) else None
    if not isinstance(outcomes, list) or not all(
            isinstance(o, dict) and {"feasible", "succeeded", "contact"} <= set(o) for o in outcomes):
        raise NavCompareError(f"{source}: no per-trial outcomes (feasible, succeeded, contact) for {world} in "
                              f"'{section}' (a `sinav bench nav --json` result of this version is needed)")
    return outcomes


def compare_nav(base: dict, new: dict, sources: tuple[str, str] = ("base", "new")) -> dict:
    """Trial by trial, the worlds (and far trips) two ``bench_nav`` results of the same seed share:
    per world and measure (success of the feasible goals, trials without a contact), the trials
    of each and the successes of ``base`` and ``new``, the trials (0-based, in the run's order)
    where ``new`` did better and worse, and the sign test's p-value of that split. ``sources``
    name the two results in errors (their files); worlds only one of them ran are logged and left
    out."""
    for key in ("seed", "timeout_s", "far_timeout_s"):
        for result, source in zip((base, new), sources):
            if key not in result:
                raise NavCompareError(f"{source}: no '{key}' (a `sinav bench nav --json` result of this version "
                                      f"is needed)")
        if base[key] != new[key]:
            raise NavCompareError(f"{sources[0]} and {sources[1]} ran different trials: {key} {base[key]} against "
                                  f"{new[key]}")
    comparison: dict[str, dict] = {}
    for section in ("worlds", "far_worlds"):
        first, second = (r.get(section) or {} for r in (base, new))
        alone = sorted(set(first) ^ set(second))
        if alone:
            _log.warning("%s only in one of %s and %s, not compared: %s", section, *sources, ", ".join(alone))
        for world in [w for w in first if w in second]:
            before, after = (_outcomes(r, section, world, n) for r, n in zip((base, new), sources))
            if len(before) != len(after):
                raise NavCompareError(f"{world} ({section}): {sources[0]} has {len(before)} trials, {sources[1]} "
                                      f"{len(after)}")
            other = next((i for i, (a, b) in enumerate(zip(before, after)) if a["feasible"] != b["feasible"]), None)
            if other is not None:
                raise NavCompareError(f"{world} ({section}): trial {other}'s goal is feasible in one run and not in "
                                      f"the other (other goals: other trials)")
            measures = {}
            for measure, good in (("success_feasible", lambda o: o["succeeded"]),
                                  ("contact_free", lambda o: not o["contact"])):
                trials = [i for i, o in enumerate(before) if o["feasible"] or measure == "contact_free"]
                first, second = ([good(run[i]) for i in trials] for run in (before, after))
                split = won_and_lost(first, second, trials)
                measures[measure] = {"trials": len(trials), "base": sum(first), "new": sum(second),
                                     **split, "p_value": round(split["p_value"], 4)}
            comparison[f"{world} (far)" if section == "far_worlds" else world] = measures
    if not comparison:
        raise NavCompareError(f"{sources[0]} and {sources[1]} have no world in common")
    return comparison


def comparison_table(comparison: dict, names: tuple[str, str] = ("base", "new")) -> str:
    """:func:`compare_nav`'s result as a Markdown table, its two columns headed ``names``."""
    lines = [f"| world | measure | {names[0]} | {names[1]} | better (trials) | worse (trials) | sign test p |",
             "|---|---|---|---|---|---|---|"]
    for world, measures in comparison.items():
        for measure, m in measures.items():
            listed = [f"{len(m[k])} ({', '.join(map(str, m[k]))})" if m[k] else "0" for k in ("better", "worse")]
            lines.append(f"| {world} | {measure.replace('_', ' ')} | {m['base']}/{m['trials']} | "
                         f"{m['new']}/{m['trials']} | {listed[0]} | {listed[1]} | {m['p_value']:.2f} |")
    return "\n".join(lines)
