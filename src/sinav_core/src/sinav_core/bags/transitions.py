"""Training transitions (state, action, reward, next state, terminated) from ROS1 bags of DDPG
episodes: fast-mode bags (``SubgoalEnv`` with a recorder, ``sinav bag collect``, ``sinav train
--bag-dir``) and bags recorded live (``rosbag record`` of RUN_TOPICS during a ddpg_sim.launch
run) are read by the same code.

Per /sinav/decision of source ``rl`` (grouped by its ``episode``, in step order):

- **state**: the ``state`` field of the /sinav/clusters message at or just before the decision (the
  pre-processing's output the agent acted on); if that message has no state of the config's size,
  the decision's own ``state`` (counted in the report's notes);
- **action**: the decision's ``action`` (the executed offset);
- **next state**: the state of the episode's next decision; for the episode's last decision the
  first /sinav/clusters after it at or after the episode's terminal event (else the last one after
  it in the episode);
- **terminal flags** from /sinav/event between the decision and the next one: GOAL_REACHED or
  COLLISION terminate (no bootstrap), TIMEOUT truncates (bootstrap, stored as not terminated). The
  live ROS graph publishes only the simulator's events (RESET, contacts as COLLISION); an episode
  whose last decision has no terminal event gets the training's own rule: goal reached if the
  goal distance is within the tolerance, else truncated (counted in the notes);
- **reward** recomputed with the training's own rules (``sinav_core.ddpg.episode.outcome`` and
  ``state_shaping``): the shaping of each state from the goal distance — the /sinav/goal pose
  brought into the odom frame with the map -> odom transform on /tf, against the robot position of
  the odometry at that clusters message — and the clusters' distances, the collision from the
  events, the config's step, goal and collision rewards.

Bad input raises :class:`BagReadError`, which names the file, the topic (if any) and the byte
offset (the chunk's position in the file, plus the record's offset inside it): a truncated or
unindexed bag, a corrupt chunk or message, a bag without a needed topic, a needed topic with an
unknown or different message type. :func:`load_transitions` reads a training set of several bags,
reports and skips the bad ones and uses the others; it never writes anything.
"""

from __future__ import annotations

import bisect
import math
import struct
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Reader, ReaderError
from rosbags.rosbag1.reader import Header, RecordType, read_bytes, read_uint32

from sinav_core.bags.recorder import PARTIAL_SUFFIX, RECORDED_TYPES
from sinav_core.bags.typestore import sinav_typestore
from sinav_core.ddpg.config import AgentConfig
from sinav_core.ddpg.episode import outcome, state_shaping
from sinav_sim.se2 import quaternion_to_yaw, relative

__all__ = ["BagReadError", "BagReport", "DatasetReport", "REQUIRED_TOPICS", "Transitions", "bag_files",
           "load_transitions", "read_transitions"]

#: The topics a bag of DDPG episodes must have, with their types.
REQUIRED_TOPICS = {topic: RECORDED_TYPES[topic] for topic in (
    "/sinav/decision", "/sinav/clusters", "/sinav/event", "/sinav/goal", "/mobile_base_controller/odom", "/tf")}

_GOAL, _COLLISION, _TIMEOUT = 2, 3, 4          # sinav_msgs/Event constants
_TERMINAL_EVENTS = (_GOAL, _COLLISION, _TIMEOUT)


class BagReadError(ValueError):
    """A bag that cannot be used; the message names the file, the topic (if any) and the offset."""

    def __init__(self, path: str | Path, problem: str, topic: str | None = None, offset: int | None = None) -> None:
        self.path, self.problem, self.topic, self.offset = Path(path), problem, topic, offset
        where = (f", topic {topic}" if topic else "") + (f", at byte offset {offset}" if offset is not None else "")
        super().__init__(f"{self.path}{where}: {problem}")


@dataclass
class BagReport:
    """What one bag gave: messages read per topic, decisions, transitions, and why some were not
    used (``skipped``: reason -> decisions) or were used with a remark (``notes``: remark -> count).
    ``error`` is set (and nothing used) when the whole bag was unusable."""

    path: str
    messages: dict[str, int] = field(default_factory=dict)
    episodes: int = 0
    decisions: int = 0
    transitions: int = 0
    skipped: Counter = field(default_factory=Counter)
    notes: Counter = field(default_factory=Counter)
    error: str | None = None

    def as_dict(self) -> dict:
        return {"path": self.path, "messages": dict(self.messages), "episodes": self.episodes,
                "decisions": self.decisions, "transitions": self.transitions, "skipped": dict(self.skipped),
                "notes": dict(self.notes), "error": self.error}


@dataclass
class Transitions:
    """Arrays of N transitions (float32; ``terminated``/``truncated`` 0/1) and the episode of each
    (``episodes``: index into ``bags`` and the decision's episode number)."""

    states: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_states: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    episode_ids: np.ndarray          # (N, 2): bag index, episode number
    bags: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.rewards)

    @staticmethod
    def empty(state_size: int) -> Transitions:
        return Transitions(np.zeros((0, state_size), np.float32), np.zeros((0, 2), np.float32), np.zeros(0, np.float32),
                           np.zeros((0, state_size), np.float32), np.zeros(0, np.float32), np.zeros(0, np.float32),
                           np.zeros((0, 2), np.int64))

    @staticmethod
    def concatenate(parts: Sequence[Transitions], state_size: int) -> Transitions:
        if not parts:
            return Transitions.empty(state_size)
        ids = []
        for index, part in enumerate(parts):
            part_ids = part.episode_ids.copy()
            part_ids[:, 0] = index
            ids.append(part_ids)
        return Transitions(*(np.concatenate([getattr(p, name) for p in parts]) for name in
                             ("states", "actions", "rewards", "next_states", "terminated", "truncated")),
                           np.concatenate(ids), [b for p in parts for b in p.bags])

    def discounted_returns(self, discount: float) -> np.ndarray:
        """Monte-Carlo return-to-go of every transition within its episode (transitions are stored in
        step order per episode; a truncated episode's return stops at its last transition)."""
        returns = np.zeros(len(self), np.float64)
        following = 0.0
        for i in range(len(self) - 1, -1, -1):
            last = i == len(self) - 1 or not np.array_equal(self.episode_ids[i], self.episode_ids[i + 1])
            following = self.rewards[i] + (0.0 if last else discount * following)
            returns[i] = following
        return returns


@dataclass
class DatasetReport:
    """A training set: each bag's report (bad bags with their error) and the totals."""

    bags: list[BagReport]

    @property
    def used(self) -> list[BagReport]:
        return [b for b in self.bags if b.error is None]

    @property
    def failed(self) -> list[BagReport]:
        return [b for b in self.bags if b.error is not None]

    def totals(self) -> dict:
        messages: Counter = Counter()
        skipped: Counter = Counter()
        notes: Counter = Counter()
        for bag in self.used:
            messages.update(bag.messages)
            skipped.update(bag.skipped)
            notes.update(bag.notes)
        return {"bags": len(self.bags), "bags_used": len(self.used), "bags_failed": len(self.failed),
                "messages": dict(messages), "episodes": sum(b.episodes for b in self.used),
                "decisions": sum(b.decisions for b in self.used),
                "transitions": sum(b.transitions for b in self.used), "skipped": dict(skipped), "notes": dict(notes)}

    def summary(self) -> str:
        """A few lines for a log: totals, what was skipped and why, and each failed bag's error."""
        t = self.totals()
        lines = [f"{t['bags_used']} of {t['bags']} bags used: {t['episodes']} episodes, {t['decisions']} decisions, "
                 f"{t['transitions']} transitions"]
        lines += [f"skipped {n} decisions: {why}" for why, n in sorted(t["skipped"].items())]
        lines += [f"note: {n} x {what}" for what, n in sorted(t["notes"].items())]
        lines += [f"bag skipped: {b.error}" for b in self.failed]
        return "\n".join(lines)


def bag_files(paths: Iterable[str | Path]) -> list[Path]:
    """Bags named by ``paths``: files as given, directories by their ``*.bag`` files (sorted; bags
    still being written, ``*.bag.partial``, are not bags yet). A path that does not exist is an error."""
    files: list[Path] = []
    for entry in map(Path, paths):
        if entry.is_dir():
            files.extend(sorted(entry.glob("*.bag")))
        elif entry.is_file():
            files.append(entry)
        else:
            raise FileNotFoundError(f"{entry}: no such bag or directory")
    return files


# --- reading ---------------------------------------------------------------------------------------------


@dataclass
class _Message:
    key: tuple[int, int]        # (bag time [ns], position in the bag's order)
    raw: bytes
    chunk: int                  # byte offset of its chunk in the file
    value: object = None


class _BagMessages:
    """The needed topics of one bag, in bag order, deserialized lazily (odometry and /tf are many
    and only a few are looked at)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.store = sinav_typestore()
        self.by_topic: dict[str, list[_Message]] = {topic: [] for topic in REQUIRED_TOPICS}
        self._types: dict[str, str] = {}
        self._read()

    def _read(self) -> None:
        path = self.path
        if path.name.endswith(PARTIAL_SUFFIX):
            raise BagReadError(path, "a bag still being written or interrupted (.partial), not a finished bag")
        try:
            reader = Reader(path)
            reader.open()
        except (ReaderError, AssertionError, struct.error, ValueError, KeyError, IndexError, OSError) as exc:
            size = path.stat().st_size if path.exists() else 0
            hint = " (truncated or unindexed: `rosbag reindex` may recover it)" if "index" in str(exc).lower() or \
                isinstance(exc, (AssertionError, struct.error)) else ""
            raise BagReadError(path, f"cannot open bag ({size} bytes): {exc or type(exc).__name__}{hint}") from exc
        try:
            self._read_open(reader)
        finally:
            reader.close()

    def _read_open(self, reader: Reader) -> None:
        path = self.path
        wanted: dict[int, str] = {}
        for topic, msgtype in REQUIRED_TOPICS.items():
            connections = [c for c in reader.connections if c.topic == topic]
            if not connections:
                raise BagReadError(path, "topic missing from the bag (needed for the transitions)", topic)
            for connection in connections:
                if connection.msgtype not in self.store.types:
                    raise BagReadError(path, f"unknown message type {connection.msgtype!r} (expected {msgtype})", topic)
                if connection.msgtype != msgtype:
                    raise BagReadError(path, f"message type {connection.msgtype} (expected {msgtype})", topic)
                _, md5sum = self.store.generate_msgdef(msgtype)
                if connection.digest and connection.digest != md5sum:
                    raise BagReadError(path, f"{msgtype} with md5 sum {connection.digest}, not the installed "
                                             f"definition's {md5sum}", topic)
                wanted[connection.id] = topic
        self._types = dict(REQUIRED_TOPICS)
        entries = sorted((entry.time, entry.chunk_pos, entry.offset, cid)
                         for cid in wanted for entry in reader.indexes.get(cid, []))
        chunk_pos, chunk = -1, b""
        assert reader.bio is not None
        for order, (time, pos, offset, cid) in enumerate(entries):
            topic = wanted[cid]
            if pos != chunk_pos:
                try:
                    header = reader.chunks[pos]
                    reader.bio.seek(header.datapos)
                    chunk = header.decompressor(read_bytes(reader.bio, header.datasize))
                except Exception as exc:   # noqa: BLE001 - any failure here is a corrupt chunk
                    raise BagReadError(path, f"corrupt chunk: {exc or type(exc).__name__}", topic, pos) from exc
                chunk_pos = pos
            try:
                raw = self._record(chunk, offset)
            except Exception as exc:   # noqa: BLE001
                raise BagReadError(path, f"corrupt message record at offset {offset} of its chunk: "
                                         f"{exc or type(exc).__name__}", topic, pos) from exc
            self.by_topic[topic].append(_Message((time, order), raw, pos))
        self._positions = {topic: [m.key for m in items] for topic, items in self.by_topic.items()}

    @staticmethod
    def _record(chunk: bytes, offset: int) -> bytes:
        from io import BytesIO

        stream = BytesIO(chunk)
        stream.seek(offset)
        while True:
            header = Header.read(stream)
            op = header.get_uint8("op")
            if op != RecordType.CONNECTION:
                break
            stream.seek(read_uint32(stream), 1)
        if op != RecordType.MSGDATA:
            raise ReaderError(f"expected message data, found record op {op}")
        return read_bytes(stream, read_uint32(stream))

    def value(self, topic: str, message: _Message):
        if message.value is None:
            try:
                message.value = self.store.deserialize_ros1(message.raw, self._types[topic])
            except Exception as exc:   # noqa: BLE001 - corrupt bytes fail in many ways
                raise BagReadError(self.path, f"cannot deserialize the {self._types[topic]} message at bag time "
                                              f"{message.key[0]} ns in the chunk there: {exc or type(exc).__name__}",
                                   topic, message.chunk) from exc
        return message.value

    def values(self, topic: str) -> list[tuple[tuple[int, int], object]]:
        return [(m.key, self.value(topic, m)) for m in self.by_topic[topic]]

    def latest(self, topic: str, key: tuple[int, int]):
        """The last message of ``topic`` at or before ``key`` (None if there is none)."""
        index = bisect.bisect_right(self._positions[topic], key) - 1
        return None if index < 0 else self.value(topic, self.by_topic[topic][index])

    def counts(self) -> dict[str, int]:
        return {topic: len(items) for topic, items in self.by_topic.items()}


def _ns(stamp) -> int:
    return stamp.sec * 10**9 + stamp.nanosec


def _yaw(q) -> float:
    return quaternion_to_yaw(q.x, q.y, q.z, q.w)


class _Episode:
    def __init__(self, number: int) -> None:
        self.number = number
        self.decisions: list[tuple[tuple[int, int], object]] = []


def _map_to_odom(bag: _BagMessages, key: tuple[int, int]):
    """The latest map -> odom transform at or before ``key`` as an (x, y, yaw) pose, or None."""
    positions = bag._positions["/tf"]
    index = bisect.bisect_right(positions, key) - 1
    while index >= 0:
        for transform in bag.value("/tf", bag.by_topic["/tf"][index]).transforms:
            if transform.header.frame_id == "map" and transform.child_frame_id == "odom":
                t = transform.transform
                return t.translation.x, t.translation.y, _yaw(t.rotation)
        index -= 1
    return None


def read_transitions(path: str | Path, config: AgentConfig) -> tuple[Transitions, BagReport]:
    """The transitions of one bag (module docstring) and its report; raises BagReadError."""
    path = Path(path)
    bag = _BagMessages(path)
    report = BagReport(str(path), messages=bag.counts())
    size = config.state_size
    clusters = bag.by_topic["/sinav/clusters"]
    cluster_keys = bag._positions["/sinav/clusters"]
    goals = bag.values("/sinav/goal")
    events = bag.values("/sinav/event")
    episodes: dict[int, _Episode] = {}
    for key, decision in bag.values("/sinav/decision"):
        if decision.source != "rl":
            report.skipped[f"decision of source {decision.source!r}, not rl"] += 1
            continue
        episodes.setdefault(decision.episode, _Episode(decision.episode)).decisions.append((key, decision))
    report.decisions = sum(len(e.decisions) for e in episodes.values()) + sum(report.skipped.values())
    ordered = sorted(episodes.values(), key=lambda e: e.decisions[0][0])
    columns: dict[str, list] = {name: [] for name in ("s", "a", "r", "s2", "term", "trunc", "ep")}

    def state_at(key, clusters_msg) -> np.ndarray | None:
        if clusters_msg is not None and len(clusters_msg.state) == size:
            return np.asarray(clusters_msg.state, np.float32)
        return None

    def goal_odom(goal_msg, key) -> tuple[float, float] | None:
        pose = goal_msg.pose
        frame = goal_msg.header.frame_id or "odom"
        if frame == "odom":
            return pose.position.x, pose.position.y
        if frame != "map":
            return None
        origin = _map_to_odom(bag, key)
        if origin is None:
            return None
        x, y, _ = relative(origin, (pose.position.x, pose.position.y, _yaw(pose.orientation)))
        return x, y

    def shaping_of(clusters_key, clusters_msg, goal_msg) -> tuple[float, float] | None:
        """(shaping, goal distance) of the state of a clusters message."""
        odom = bag.latest("/mobile_base_controller/odom", clusters_key)
        if odom is None:
            report.notes["no odometry before the state: the clusters' robot position used"] += 1
            robot = (clusters_msg.robot.x, clusters_msg.robot.y)
        else:
            robot = (odom.pose.pose.position.x, odom.pose.pose.position.y)
        goal = goal_odom(goal_msg, clusters_key)
        if goal is None:
            return None
        distance = math.hypot(goal[0] - robot[0], goal[1] - robot[1])
        return state_shaping(config, distance, [c.distance for c in clusters_msg.clusters]), distance

    for number, episode in enumerate(ordered):
        decisions = sorted(episode.decisions, key=lambda d: d[1].step)
        first_key = decisions[0][0]
        bound = ordered[number + 1].decisions[0][0] if number + 1 < len(ordered) else (math.inf, math.inf)
        goal_keys = [k for k, _ in goals]
        goal_index = bisect.bisect_right(goal_keys, first_key) - 1
        if goal_index + 1 < len(goals):
            # The next goal starts the next episode: the last state of this one comes before it.
            bound = min(bound, goal_keys[goal_index + 1])
        if goal_index < 0:
            report.skipped["episode without a /sinav/goal before its first decision"] += len(decisions)
            continue
        goal_msg = goals[goal_index][1]
        report.episodes += 1
        steps = [d.step for _, d in decisions]
        if steps != list(range(steps[0], steps[0] + len(steps))):
            report.notes["episode with missing or repeated steps"] += 1
        for i, (key, decision) in enumerate(decisions):
            rest = len(decisions) - i            # decisions a skip drops (this one and the episode's rest)
            last = rest == 1
            window_end = bound if last else decisions[i + 1][0]
            terminal = [(k, e) for k, e in events if key[0] <= k[0] and k < window_end and e.type in _TERMINAL_EVENTS]
            # the state the decision was made from
            ci = bisect.bisect_right(cluster_keys, key) - 1
            if ci < 0 or cluster_keys[ci] < goals[goal_index][0]:
                report.skipped["no /sinav/clusters of this goal at or before the decision"] += rest
                break
            state_msg = bag.value("/sinav/clusters", clusters[ci])
            state = state_at(cluster_keys[ci], state_msg)
            if state is None:
                if len(decision.state) != size:
                    report.skipped[f"state of size {len(state_msg.state)}/{len(decision.state)}, not {size}"] += rest
                    break
                state = np.asarray(decision.state, np.float32)
                report.notes["state taken from the decision (its clusters message has none of the right size)"] += 1
            # the state after it
            if not last and not terminal:
                ni = bisect.bisect_right(cluster_keys, decisions[i + 1][0]) - 1
            else:
                after = terminal[0][0][0] if terminal else None
                lo = max(ci + 1, bisect.bisect_right(cluster_keys, key))
                candidates = range(lo, bisect.bisect_left(cluster_keys, window_end))
                if after is not None:
                    at_event = bisect.bisect_left(cluster_keys, (after, -1), lo=candidates.start, hi=candidates.stop)
                    ni = at_event if at_event < candidates.stop else (candidates[-1] if candidates else -1)
                else:
                    ni = candidates[-1] if candidates else -1
            if ni <= ci:
                report.skipped["no /sinav/clusters after the decision"] += rest
                break
            next_msg = bag.value("/sinav/clusters", clusters[ni])
            next_state = state_at(cluster_keys[ni], next_msg)
            if next_state is None:
                report.skipped["next state of the wrong size"] += rest
                break
            before = shaping_of(cluster_keys[ci], state_msg, goal_msg)
            now = shaping_of(cluster_keys[ni], next_msg, goal_msg)
            if before is None or now is None:
                report.skipped["goal not in the odom or map frame, or no map -> odom transform on /tf"] += rest
                break
            types = {e.type for _, e in terminal}
            collided = _COLLISION in types
            result = outcome(config, before[0], now[0], now[1], collided, decision.step)
            reward = result.reward
            if terminal:
                goal_event = _GOAL in types and not collided
                if goal_event != result.goal_reached:
                    report.notes["GOAL_REACHED event and the goal distance disagree (the event counts)"] += 1
                    reward += config.goal_reward if goal_event else -config.goal_reward
                terminated = collided or goal_event
                truncated = not terminated
            elif last:
                # No event (the live graph publishes none for goals and timeouts): the training's rule.
                terminated, truncated = result.goal_reached, not result.goal_reached
                report.notes["episode ended without a terminal event: goal by the goal distance, else truncated"] += 1
            else:
                terminated = truncated = False
                if result.goal_reached:
                    report.notes["goal distance reached but the episode went on"] += 1
                    reward -= config.goal_reward
            columns["s"].append(state)
            columns["a"].append(np.asarray(decision.action, np.float32))
            columns["r"].append(reward)
            columns["s2"].append(next_state)
            columns["term"].append(float(terminated))
            columns["trunc"].append(float(truncated))
            columns["ep"].append((0, episode.number))
            if terminated or (truncated and not last):
                if not last:
                    report.skipped["decisions after the episode's terminal event"] += rest - 1
                break
    report.transitions = len(columns["r"])
    if report.transitions == 0:
        transitions = Transitions.empty(size)
    else:
        transitions = Transitions(np.stack(columns["s"]), np.stack(columns["a"]), np.asarray(columns["r"], np.float32),
                                  np.stack(columns["s2"]), np.asarray(columns["term"], np.float32),
                                  np.asarray(columns["trunc"], np.float32), np.asarray(columns["ep"], np.int64))
    transitions.bags = [str(path)]
    return transitions, report


def load_transitions(paths: Iterable[str | Path], config: AgentConfig,
                     progress: bool = False) -> tuple[Transitions, DatasetReport]:
    """Every usable bag's transitions, concatenated, and the report; a bad bag is reported
    (``DatasetReport.failed``, with its BagReadError's message) and skipped."""
    from tqdm import tqdm

    files = bag_files(paths)
    parts, reports = [], []
    for path in tqdm(files, desc="bags", unit="bag", disable=not progress):
        try:
            part, report = read_transitions(path, config)
        except BagReadError as exc:
            reports.append(BagReport(str(path), error=str(exc)))
            continue
        parts.append(part)
        reports.append(report)
    return Transitions.concatenate(parts, config.state_size), DatasetReport(reports)
