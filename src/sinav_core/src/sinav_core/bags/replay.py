"""Replay regression: recompute a bag's outputs from its recorded inputs with the library, and
compare them with the recorded outputs (docs/bags.md).

Each node's output is recomputed from the inputs that node had, stage by stage, so a difference
points at one stage:

- the local costmap (``/move_base/local_costmap/costmap``) from the scans, sonar ranges and
  odometry, posed through ``/tf_static`` as the costmap node does; chained from the bag's start (a
  costmap accumulates) and cleared at each RESET event;
- the clusters (``/sinav/clusters``) from the *recorded* costmap of the same stamp, the odometry
  and the goal (``/sinav/goal``), and with mover features (``preprocessing.movers``) the recorded
  tracked obstacles (``/sinav/tracks``);
- the shared-intelligence decisions (``/sinav/decision`` source si and ``/sinav/policy_grids``)
  from the recorded costmap, odometry, user commands and (with ``moving_horizon``, or a policy
  with mover features) the tracked obstacles;
- the DDPG decisions (source rl, with a policy) from the state the decision was made from.

Every recorded output message is recomputed at its own stamp, from the latest inputs at or before
it, so that outputs of a ROS graph (timers at any phase) and of fast mode replay alike. Messages of
equal stamp are taken inputs first, then down the pipeline, events last (bag readers order equal
stamps by topic, not by the order they were written).

The parameters come from the bag's ``/sinav/run_config`` when it has one (fast mode records it),
else the defaults; a YAML file can override them (sections ``costmap``, ``si``, ``clusters``,
``preprocessing``, ``tolerances``).
"""

from __future__ import annotations

import bisect
import copy
import hashlib
import json
import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import yaml

from sinav_core.bags.typestore import sinav_typestore
from sinav_core.costgrid import CostGrid
from sinav_core.costmap import Costmap, CostmapParams, Observation, sonar_reading
from sinav_core.params import ParamsError, from_mapping, param
from sinav_core.paths import WORKSPACE_ROOT
from sinav_core.preprocessing import ClusterParams, PreprocessingError, StateParams, find_clusters, rl_state
from sinav_core.preprocessing.state import L_MAX
from sinav_core.si.params import SIParams
from sinav_core.si.system import POLICY_NAMES, RLProposal, SharedIntelligence
from sinav_core.tracking import TrackReport, Tracks
from sinav_sim.robot import BASE_FRAME
from sinav_sim.se2 import compose, quaternion_to_yaw, relative

__all__ = ["OUTPUT_TOPICS", "PLAYED_TOPICS", "ROS_TOLERANCES", "ReplayError", "ReplayReport", "ReplaySetup", "Tolerances", "TopicReport", "compare_bags", "read_run",
           "replay_bag", "setup_for"]

RUN_CONFIG = "/sinav/run_config"
TF = "/tf"
TF_STATIC = "/tf_static"
ODOM = "/mobile_base_controller/odom"
SCAN = "/scan"
SONAR = "/sonar_base"
GOAL = "/sinav/goal"
COMMAND = "/sinav/user_command"
TRACKS = "/sinav/tracks"
COSTMAP = "/move_base/local_costmap/costmap"
CLUSTERS = "/sinav/clusters"
GRIDS = "/sinav/policy_grids"
DECISION = "/sinav/decision"
EVENT = "/sinav/event"

#: The inputs a ROS-mode replay plays into the nodes (replay.launch): everything the costmap,
#: pre-processing and shared-intelligence nodes subscribe to, except /clock (rosbag play --clock makes it).
PLAYED_TOPICS = (SCAN, SONAR, ODOM, TF, TF_STATIC, EVENT, GOAL, COMMAND, TRACKS)
#: The outputs a replay recomputes, in pipeline order.
OUTPUT_TOPICS = (COSTMAP, CLUSTERS, GRIDS, DECISION)
#: Processing order of messages with equal stamps.
_ORDER = {topic: i for i, topic in enumerate(
    (RUN_CONFIG, TF_STATIC, TF, ODOM, SCAN, SONAR, TRACKS, GOAL, COMMAND, COSTMAP, CLUSTERS, GRIDS, DECISION, EVENT))}
_RESET = 6          # sinav_msgs/Event RESET
#: Odometry messages (50 Hz) a busy ROS node may lag behind by when it takes a user command or
#: decides: 0.1 s.
_ODOM_CANDIDATES = 5
#: User-intent hypotheses a ROS replay keeps between two decisions.
_MOST_HYPOTHESES = 32
#: How far a ROS node's clock may lag the stamps of the messages it has: rosbag play --clock
#: publishes /clock at 100 Hz, and publishes each message when its bag time comes, between ticks.
_CLOCK_LAG_NS = 10_000_000


class ReplayError(ValueError):
    """A bag that cannot be replayed; names the file (and the topic and message where it applies)."""


@dataclass(frozen=True)
class Tolerances:
    """How far a recomputed output may be from the recorded one before ``--check`` fails."""

    costmap: float = param(0.0, "share of the costmap's cells whose value may differ")
    clusters: float = param(1e-5, "largest state difference [m] of /sinav/clusters")
    policy_grids: float = param(1e-5, "largest difference of any policy grid's value")
    decision: float = param(1e-4, "largest subgoal distance [m] / fused-max / state / action difference")

    def of(self, topic: str) -> float:
        return {COSTMAP: self.costmap, CLUSTERS: self.clusters, GRIDS: self.policy_grids,
                DECISION: self.decision}[topic]


#: A ROS recording's costmap node integrated the scans it had received when its timer fired, which
#: the bag does not say exactly (measured on the reference bags: median 0-0.1 %, at most 3.4 % of
#: the cells differ, docs/bags.md); the other stages are exact there too.
ROS_TOLERANCES = Tolerances(costmap=0.05)

#: What each topic's difference measures (for the reports).
MEASURES = {COSTMAP: "share of cells that differ", CLUSTERS: "max |state difference| [m]",
            GRIDS: "max |grid value difference|", DECISION: "max subgoal [m] / fused max / state / action difference"}


# --- reading -------------------------------------------------------------------------------------------

class Message(NamedTuple):
    stamp: int            # bag time [ns]
    topic: str
    msg: Any


def read_run(path: str | Path, topics: Iterable[str] = tuple(_ORDER)) -> list[Message]:
    """The bag's messages on ``topics``, in replay order (by stamp, then pipeline order)."""
    from rosbags.rosbag1 import Reader, ReaderError

    path, wanted, store = Path(path), set(topics), sinav_typestore()
    messages: list[Message] = []
    try:
        with Reader(path) as reader:
            connections = [c for c in reader.connections if c.topic in wanted]
            for connection in connections:
                if connection.msgtype not in store.types:
                    raise ReplayError(f"{path}: topic {connection.topic} has type {connection.msgtype}, which "
                                      f"sinav does not know")
            for index, (connection, stamp, raw) in enumerate(reader.messages(connections=connections)):
                try:
                    msg = store.deserialize_ros1(raw, connection.msgtype)
                except Exception as exc:   # rosbags raises plain errors on a corrupt payload
                    raise ReplayError(f"{path}: topic {connection.topic}, message {index} (t={stamp / 1e9:.3f} s): "
                                      f"cannot deserialize {connection.msgtype}: {exc}") from exc
                messages.append(Message(stamp, connection.topic, msg))
    except ReaderError as exc:
        raise ReplayError(f"{path}: cannot read bag: {exc}") from exc
    except OSError as exc:
        raise ReplayError(f"{path}: {exc.strerror or exc}") from exc
    messages.sort(key=lambda m: (m.stamp, _ORDER[m.topic]))      # stable: each topic keeps its order
    return messages


def _stamp_ns(header) -> int:
    return header.stamp.sec * 10**9 + header.stamp.nanosec


def _xyyaw(position, orientation) -> tuple[float, float, float]:
    return position.x, position.y, quaternion_to_yaw(orientation.x, orientation.y, orientation.z, orientation.w)


# --- comparable forms of each output -----------------------------------------------------------------

@dataclass(frozen=True)
class ClustersItem:
    state: np.ndarray                 # float32
    distances: np.ndarray             # float32, nearest first


@dataclass(frozen=True)
class GridsItem:
    grids: dict[str, np.ndarray]      # float32 (height, width)


@dataclass(frozen=True)
class DecisionItem:
    subgoal: tuple[float, float] | None
    fused_max: float
    policies: tuple[str, ...]
    state: np.ndarray
    action: np.ndarray


def _costmap_item(msg) -> CostGrid:
    info = msg.info
    return CostGrid.from_occupancy(msg.data, info.width, info.height, info.resolution,
                                   (info.origin.position.x, info.origin.position.y))


def _clusters_item(msg) -> ClustersItem:
    return ClustersItem(np.asarray(msg.state, np.float32), np.array([c.distance for c in msg.clusters], np.float32))


def _grids_item(msg) -> GridsItem:
    shape = (msg.info.height, msg.info.width)
    return GridsItem({n: np.asarray(g.data, np.float32).reshape(shape) for n, g in zip(msg.names, msg.grids)})


def _decision_item(msg) -> DecisionItem:
    q = msg.subgoal.orientation
    has_subgoal = (q.x, q.y, q.z, q.w) != (0.0, 0.0, 0.0, 0.0)     # the all-zero pose means "no subgoal"
    return DecisionItem((msg.subgoal.position.x, msg.subgoal.position.y) if has_subgoal else None,
                        float(np.float32(msg.fused_max)), tuple(msg.policies), np.array(msg.state, np.float32),
                        np.array(msg.action, np.float32))      # copies: rosbags' arrays are read-only views


RECORDED_ITEM = {COSTMAP: _costmap_item, CLUSTERS: _clusters_item, GRIDS: _grids_item, DECISION: _decision_item}


def _array_difference(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape:
        return math.inf
    return float(np.max(np.abs(a.astype(float) - b.astype(float)))) if a.size else 0.0


def _costmap_difference(recorded: CostGrid, recomputed: CostGrid) -> tuple[float, np.ndarray, np.ndarray | None]:
    """Share of cells whose published values differ where the windows overlap (a window rolled by
    whole cells, as a ROS node that rolled at another instant has, is compared on the common cells;
    cells outside the overlap count as differing)."""
    values = recorded.occupancy()
    if recorded.shape != recomputed.shape or np.float32(recorded.resolution) != np.float32(recomputed.resolution):
        return 1.0, values, None
    shift = np.subtract(recomputed.origin, recorded.origin) / np.float32(recorded.resolution)
    dx, dy = (int(round(v)) for v in shift)
    height, width = recorded.shape
    if not np.allclose(shift, (dx, dy), atol=1e-3) or abs(dx) >= width or abs(dy) >= height:
        return 1.0, values, None
    aligned = np.full_like(values, -2)          # -2: not in the recomputed window
    aligned[max(dy, 0):height + min(dy, 0), max(dx, 0):width + min(dx, 0)] = \
        recomputed.occupancy()[max(-dy, 0):height + min(-dy, 0), max(-dx, 0):width + min(-dx, 0)]
    return float(np.mean(values != aligned)), values, aligned


def difference(topic: str, recorded, recomputed) -> tuple[float, np.ndarray | None, np.ndarray | None]:
    """The topic's difference measure (MEASURES) and, for grids, the two grids it came from."""
    if topic == COSTMAP:
        return _costmap_difference(recorded, recomputed)
    if topic == CLUSTERS:
        return max(_array_difference(recorded.state, recomputed.state),
                   _array_difference(recorded.distances, recomputed.distances)), None, None
    if topic == GRIDS:
        if recorded.grids.keys() != recomputed.grids.keys():
            return math.inf, None, None
        worst = max(recorded.grids, key=lambda n: _array_difference(recorded.grids[n], recomputed.grids[n]))
        return (_array_difference(recorded.grids[worst], recomputed.grids[worst]), recorded.grids[worst],
                recomputed.grids[worst])
    if (recorded.subgoal is None) != (recomputed.subgoal is None) or recorded.policies != recomputed.policies:
        return math.inf, None, None
    subgoal = 0.0 if recorded.subgoal is None else math.dist(recorded.subgoal, recomputed.subgoal)
    return max(subgoal, abs(recorded.fused_max - recomputed.fused_max),
               _array_difference(recorded.state, recomputed.state),
               _array_difference(recorded.action, recomputed.action)), None, None


# --- reports -------------------------------------------------------------------------------------------

@dataclass
class TopicReport:
    topic: str
    measure: str
    tolerance: float
    recorded: int = 0
    compared: int = 0
    skipped: int = 0
    skip_reason: str = ""
    max_difference: float = 0.0
    beyond_tolerance: int = 0
    first_divergence: float | None = None      # seconds after the bag's first message
    worst_time: float | None = None
    differences: list[tuple[float, float]] = field(default_factory=list, repr=False)   # (time, difference)
    worst: tuple[np.ndarray, np.ndarray | None] | None = field(default=None, repr=False)

    @property
    def passed(self) -> bool:
        return self.beyond_tolerance == 0 and self.compared > 0

    def add(self, time: float, value: float, recorded: np.ndarray | None, recomputed: np.ndarray | None) -> None:
        self.compared += 1
        self.differences.append((time, value))
        if value > self.tolerance:
            self.beyond_tolerance += 1
            if self.first_divergence is None:
                self.first_divergence = time
        if value > self.max_difference or self.worst_time is None:
            self.max_difference, self.worst_time = value, time
            if recorded is not None:
                self.worst = (recorded, recomputed)

    def percentile(self, q: float) -> float | None:
        values = [v for _, v in self.differences]
        return float(np.percentile(values, q, method="nearest")) if values else None   # inf-safe

    def summary(self) -> dict:
        return {"topic": self.topic, "measure": self.measure, "recorded": self.recorded, "compared": self.compared,
                "skipped": self.skipped, "skip_reason": self.skip_reason, "max_difference": self.max_difference,
                "median_difference": self.percentile(50), "p95_difference": self.percentile(95),
                "tolerance": self.tolerance, "beyond_tolerance": self.beyond_tolerance,
                "first_divergence_s": self.first_divergence, "worst_time_s": self.worst_time, "passed": self.passed}


@dataclass
class ReplayReport:
    bag: str
    candidate: str                    # "fast-mode replay" or the bag compared against
    params_source: str
    topics: list[TopicReport]
    notes: list[str] = field(default_factory=list)

    @property
    def compared(self) -> list[TopicReport]:
        return [t for t in self.topics if t.compared]

    @property
    def passed(self) -> bool:
        """Every topic that could be compared is within tolerance, and there was something to compare."""
        return bool(self.compared) and all(t.passed for t in self.compared)

    def failing(self) -> list[str]:
        return [t.topic for t in self.compared if not t.passed]

    def to_dict(self) -> dict:
        return {"bag": self.bag, "against": self.candidate, "params": self.params_source, "passed": self.passed,
                "notes": self.notes, "topics": [t.summary() for t in self.topics]}

    def to_markdown(self) -> str:
        lines = [f"Replay of `{self.bag}` against {self.candidate} (parameters: {self.params_source}): "
                 f"**{'passed' if self.passed else 'FAILED'}**", "",
                 "| topic | recorded | compared | median | 95 % | max difference | tolerance | beyond | "
                 "first divergence [s] | measure |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
        for t in self.topics:
            if not t.compared:
                lines.append(f"| {t.topic} | {t.recorded} | 0 | – | – | – | {t.tolerance:g} | – | – | skipped: "
                             f"{t.skip_reason or 'not in the bag'} |")
                continue
            first = "–" if t.first_divergence is None else f"{t.first_divergence:.2f}"
            lines.append(f"| {t.topic} | {t.recorded} | {t.compared} | {t.percentile(50):.3g} | "
                         f"{t.percentile(95):.3g} | {t.max_difference:.3g} | {t.tolerance:g} | "
                         f"{t.beyond_tolerance} | {first} | {t.measure} |")
        lines += [f"- {note}" for note in self.notes]
        return "\n".join(lines) + "\n"

    def write(self, folder: str | Path) -> list[Path]:
        """report.json, report.md and one picture per compared topic (its worst difference)."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        written = [folder / "report.json", folder / "report.md"]
        written[0].write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        written[1].write_text(self.to_markdown())
        for topic in self.compared:
            written.append(_plot_topic(topic, folder / f"worst_{topic.topic.strip('/').replace('/', '_')}.png"))
        return written


def _plot_topic(report: TopicReport, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if report.worst is not None and report.worst[1] is not None:
        recorded, recomputed = report.worst
        fig, axes = plt.subplots(1, 3, figsize=(10, 3.4))
        diff = np.abs(recorded.astype(float) - recomputed.astype(float))
        for ax, image, title in zip(axes, (recorded, recomputed, diff),
                                    ("recorded", "recomputed", f"|difference| (max {diff.max():.3g})")):
            shown = ax.imshow(image, origin="lower", cmap="magma" if ax is axes[2] else "viridis")
            ax.set_title(title, fontsize=9)
            ax.set_xticks([]), ax.set_yticks([])
            fig.colorbar(shown, ax=ax, fraction=0.046)
        fig.suptitle(f"{report.topic} at t = {report.worst_time:.2f} s", fontsize=10)
    else:
        fig, ax = plt.subplots(figsize=(7, 3))
        times, values = zip(*report.differences) if report.differences else ((), ())
        ax.plot(times, np.minimum(values, 1e3), ".-", ms=3, lw=0.6)
        ax.axhline(report.tolerance, color="r", lw=0.8, ls="--", label=f"tolerance {report.tolerance:g}")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(report.measure, fontsize=8)
        ax.set_title(report.topic, fontsize=10)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


# --- parameters ----------------------------------------------------------------------------------------

_SECTIONS = {"costmap": CostmapParams, "si": SIParams, "clusters": ClusterParams, "preprocessing": StateParams,
             "tolerances": Tolerances}
_SETUP_FIELD = {"preprocessing": "state"}


@dataclass
class ReplaySetup:
    """What the recomputation runs with, and where it came from."""

    costmap: CostmapParams = field(default_factory=CostmapParams)
    si: SIParams = field(default_factory=SIParams)
    clusters: ClusterParams = field(default_factory=ClusterParams)
    tolerances: Tolerances = field(default_factory=Tolerances)
    state: StateParams = field(default_factory=StateParams)
    dt: float | None = None              # a fast-mode run's simulator tick [s] (None: a ROS recording)
    rl: RLProposal | None = None
    source: str = "defaults"
    notes: list[str] = field(default_factory=list)


def _policy_path(text: str) -> Path:
    path = Path(text)
    return path if path.is_absolute() else WORKSPACE_ROOT / path


def setup_for(messages: list[Message], bag: Path, overrides: Path | None = None,
              policy: str | None = None) -> ReplaySetup:
    """The bag's recorded parameters (or the defaults), then the YAML ``overrides``, then ``policy``."""
    from sinav_core.ddpg.policy import PolicyFileError, load_agent

    setup = ReplaySetup()
    sections: dict[str, dict] = {}
    recorded = next((m.msg for m in messages if m.topic == RUN_CONFIG), None)
    if recorded is None:
        setup.tolerances = ROS_TOLERANCES
    if recorded is not None:
        config = yaml.safe_load(recorded.data) or {}
        sections = {k: config[k] for k in ("costmap", "si", "clusters", "preprocessing") if config.get(k)}
        setup.dt = config.get("dt")
        setup.source = f"{RUN_CONFIG} of the bag"
        rl_policy = config.get("rl_policy")
        if rl_policy and policy is None:
            path = _policy_path(rl_policy["path"])
            if not path.is_file():
                raise ReplayError(f"{bag}: {RUN_CONFIG} names policy {rl_policy['path']}, which is not here "
                                  f"(give --policy)")
            if hashlib.sha256(path.read_bytes()).hexdigest() != rl_policy.get("sha256"):
                setup.notes.append(f"policy {rl_policy['path']} differs from the one recorded (sha256)")
            policy = str(path)
    if overrides is not None:
        try:
            extra = yaml.safe_load(Path(overrides).read_text()) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise ReplayError(f"{overrides}: cannot read parameters: {exc}") from exc
        unknown = set(extra) - set(_SECTIONS)
        if unknown:
            raise ReplayError(f"{overrides}: unknown section(s) {sorted(unknown)}; valid: {', '.join(_SECTIONS)}")
        for name, values in extra.items():
            sections[name] = {**sections.get(name, {}), **(values or {})}
        setup.source += f" + {overrides}"
    try:
        for name, values in sections.items():
            base = asdict(setup.tolerances) if name == "tolerances" else {}
            setattr(setup, _SETUP_FIELD.get(name, name), from_mapping(_SECTIONS[name], {**base, **values},
                                                                      f"{overrides or bag} [{name}]"))
    except (ParamsError, TypeError, ValueError) as exc:
        raise ReplayError(str(exc)) from exc
    if policy not in (None, "", "none"):
        try:
            setup.rl = RLProposal(load_agent(policy), setup.clusters, source=policy)
        except (FileNotFoundError, PolicyFileError) as exc:
            raise ReplayError(str(exc)) from exc
    return setup


# --- the recomputation ---------------------------------------------------------------------------------

class _Pipeline:
    """The library stages of the ROS graph, fed message by message in replay order."""

    def __init__(self, setup: ReplaySetup, messages: list[Message], ambiguous: bool) -> None:
        self.setup, self.ambiguous = setup, ambiguous
        # The pre-processing node looks the goal and map -> odom up when a costmap arrives, which may
        # be well after the costmap's stamp when it lags: both by bag time (when they arrived).
        self.goals = [(m.stamp, m.msg.header.frame_id, _xyyaw(m.msg.pose.position, m.msg.pose.orientation))
                      for m in messages if m.topic == GOAL]
        self.map_to_odom = [(m.stamp, _xyyaw(t.transform.translation, t.transform.rotation))
                            for m in messages if m.topic == TF for t in m.msg.transforms
                            if t.header.frame_id == "map" and t.child_frame_id == "odom"]
        self.costmap = Costmap(setup.costmap)
        self.si = SharedIntelligence(setup.si, setup.rl)
        self.intents = [self.si.intent]               # the user-intent hypotheses (one in fast mode)
        self.mounts: dict[str, tuple[str, tuple[float, float, float]]] = {}   # child: (parent, pose on it)
        self.odom: tuple[float, float, float] | None = None
        self.odoms: list[tuple[float, float, float]] = []     # the last few, newest last
        self.lasers: list[Observation] = []        # the last two scans, newest last
        self.sonars: dict[str, list[Observation]] = {}
        self.tracks: list[Tracks] = []             # the last two /sinav/tracks, newest last
        self.latest_costmap: CostGrid | None = None
        self.costmaps: dict[int, CostGrid] = {}     # the last few recorded, by header stamp
        self._decisions: dict[int, Any] = {}

    # inputs
    def on_input(self, message: Message) -> None:
        topic, msg = message.topic, message.msg
        if topic == TF_STATIC:
            for t in msg.transforms:
                self.mounts[t.child_frame_id] = (t.header.frame_id, _xyyaw(t.transform.translation, t.transform.rotation))
        elif topic == ODOM:
            self.odom = _xyyaw(msg.pose.pose.position, msg.pose.pose.orientation)
            self.odoms = [*self.odoms[-(_ODOM_CANDIDATES - 1):], self.odom]
        elif topic == SCAN:
            pose = self._sensor_pose(msg.header.frame_id)
            if pose is not None:
                self.lasers = [*self.lasers[-1:], Observation(pose[:2], pose[2] + msg.angle_min, msg.angle_increment,
                                                              np.asarray(msg.ranges, dtype=float), msg.range_min,
                                                              msg.range_max)]
        elif topic == SONAR:
            pose = self._sensor_pose(msg.header.frame_id)
            if pose is not None:
                self.sonars[msg.header.frame_id] = sonar_reading(pose[:2], pose[2], msg.range, msg.field_of_view,
                                                                 msg.min_range, msg.max_range)
        elif topic == TRACKS:
            if msg.header.frame_id in ("", "odom"):
                tracks = (self.seconds(_stamp_ns(msg.header)), [TrackReport.of_message(o) for o in msg.obstacles])
                self.tracks = [*self.tracks[-1:], tracks]
        elif topic == COMMAND:
            # A ROS node took the command at its own clock's now (near the bag time or the stamp:
            # which decides whether the previous command was still live) with the odometry it had
            # (one of the last few: a busy node lags); each is kept as a hypothesis until the next
            # decision shows which.
            odoms = self.odoms[-_ODOM_CANDIDATES:] if self.ambiguous else self.odoms[-1:]
            times = sorted({self.seconds(message.stamp), self.seconds(_stamp_ns(msg.header))}) if self.ambiguous \
                else [self.seconds(message.stamp)]
            branches = []
            for intent in self.intents:
                for now in times:
                    for odom in odoms:
                        branch = copy.deepcopy(intent) if self.ambiguous else intent
                        branch.on_command(msg.command, now, odom)
                        branches.append(branch)
            self.intents = branches[:_MOST_HYPOTHESES] or self.intents
        elif topic == EVENT and msg.type == _RESET:
            # what the costmap node and the shared-intelligence node do on a RESET (the tracks
            # stay until the tracker's next message, as in the node)
            self.costmap.reset()
            self.lasers, self.sonars = [], {}
            self.si.reset()
            self.intents = [self.si.intent]

    def seconds(self, ns: int) -> float:
        """A stamp as the float seconds the recording node had: a fast-mode bag's stamps are
        simulator ticks, whose time is ``tick * dt`` (not the nearest float to ns / 1e9), so that
        time comparisons (a command's age against its lifetime) agree to the bit."""
        if self.setup.dt is None:
            return ns / 1e9
        return round(ns / (self.setup.dt * 1e9)) * self.setup.dt

    def _sensor_pose(self, frame: str) -> tuple[float, float, float] | None:
        """The sensor frame's pose in odom: the odometry composed with the static frames from the
        robot's base frame down to it (base_link between them in newer bags; None if unknown)."""
        chain = []
        while frame != BASE_FRAME:
            if frame not in self.mounts or len(chain) > len(self.mounts):
                return None
            frame, mount = self.mounts[frame]
            chain.append(mount)
        if self.odom is None:
            return None
        pose = self.odom
        for mount in reversed(chain):
            pose = compose(pose, mount)
        return pose

    # outputs
    def recorded_costmap(self, message: Message) -> None:
        self.latest_costmap = _costmap_item(message.msg)
        self.costmaps[_stamp_ns(message.msg.header)] = self.latest_costmap
        while len(self.costmaps) > 10:
            del self.costmaps[next(iter(self.costmaps))]

    def seed(self, msg) -> None:
        self.costmap.restore(_costmap_item(msg))

    def costmap_update(self, recorded: CostGrid) -> CostGrid | str:
        """The costmap node's update. In a ROS recording (``ambiguous``: the node's timer takes the
        latest scan it has *received*, which may be the one before the latest in the bag) both are
        tried and the one that explains the recorded costmap better is kept."""
        if self.odom is None:
            return "no odometry before it"
        sonars = [o for pair in self.sonars.values() for o in pair]
        candidates = self.lasers[-2:] if self.ambiguous and len(self.lasers) > 1 else self.lasers[-1:] or [None]
        best: tuple[float, Costmap, CostGrid] | None = None
        for laser in reversed(candidates):
            costmap = copy.deepcopy(self.costmap) if len(candidates) > 1 else self.costmap
            grid = costmap.update(self.odom[:2], ([laser] if laser else []) + sonars)
            value = _costmap_difference(recorded, grid)[0]
            if best is None or value < best[0]:
                best = (value, costmap, grid)
        self.costmap = best[1]
        return best[2]

    @staticmethod
    def _latest(history: list[tuple], at: int):
        index = bisect.bisect_right([entry[0] for entry in history], at)
        return history[index - 1] if index else None

    def _goal_in_odom(self, at: int) -> tuple[float, float] | None | str:
        """The goal the pre-processing node had at bag time ``at``, in the odom frame (None: no goal yet)."""
        goal = self._latest(self.goals, at)
        if goal is None:
            return None
        _, frame, pose = goal
        if frame in ("", "odom"):
            return pose[:2]
        transform = self._latest(self.map_to_odom, at)
        if frame != "map" or transform is None:
            return f"no transform {frame} -> odom for the goal"
        return relative(transform[1], pose)[:2]

    def _track_candidates(self) -> list[Tracks | None]:
        """The tracks a node deciding now had: the last recorded; in a ROS recording also the one
        before it (the latest may not have reached the node yet), or at first none."""
        if not self.tracks:
            return [None]
        if self.ambiguous:
            return self.tracks[-2:] if len(self.tracks) > 1 else [*self.tracks, None]
        return self.tracks[-1:]

    def clusters(self, message: Message) -> ClustersItem | str:
        """What the pre-processing node made of the costmap of the message's stamp, from the robot
        position the message names (the odometry it had then) and the goal it had."""
        msg = message.msg
        grid = self.costmaps.get(_stamp_ns(msg.header))
        if grid is None:
            return "its costmap is not in the bag"
        robot = (msg.robot.x, msg.robot.y)
        clusters = find_clusters(grid, robot, self.setup.clusters)
        goal = self._goal_in_odom(message.stamp)
        if isinstance(goal, str):
            return goal
        state = np.zeros(0, np.float32)
        if goal is not None:
            setup, now = self.setup.state, self.seconds(_stamp_ns(msg.header))
            # With mover features, the tracks the node most likely had: the candidate whose state
            # is nearest the recorded one (fast mode: the one candidate).
            states = [rl_state(grid, robot, goal, clusters, setup.state_size, setup.sectors, setup.movers, tracks, now)
                      for tracks in (self._track_candidates() if setup.movers else [None])]
            recorded = np.asarray(msg.state, np.float32)
            state = min(reversed(states), key=lambda s: float(np.abs(s - recorded).sum()) if s.shape == recorded.shape
                        else math.inf)
        return ClustersItem(np.asarray(state, np.float32),
                            np.array([min(c.distance, L_MAX) for c in clusters], np.float32))

    def si_decision(self, stamp: int, recorded: DecisionItem | None, recorded_grids: GridsItem | None):
        """The shared intelligence's decision at ``stamp`` (computed once for its grids and decision).

        In a ROS recording (``ambiguous``: a costmap or odometry stamped just before the decision
        may not have reached the node yet, or a busy node may not have taken the last few) the
        costmap, odometry and user-intent hypothesis are,
        of the candidates, those that explain the recorded decision and policy grids best."""
        if stamp in self._decisions:
            return self._decisions[stamp]
        if self.latest_costmap is None or self.odom is None:
            self._decisions[stamp] = "no costmap or odometry before it"
            return self._decisions[stamp]
        grids = list(self.costmaps.values())[-2:] if self.ambiguous else [self.latest_costmap]
        odoms = self.odoms[-_ODOM_CANDIDATES:] if self.ambiguous else [self.odom]
        tracks = self._track_candidates() if self.si.uses_tracks() else [None]
        decisions = []
        for intent in self.intents:
            self.si.intent = intent
            decisions += [(self.si.decide(grid, odom, self.seconds(stamp), tracked), intent)
                          for grid in reversed(grids) for odom in reversed(odoms) for tracked in reversed(tracks)]
        if len(decisions) > 1:
            def mismatch(candidate) -> tuple[float, float]:
                grids, item = _si_items(candidate[0])
                return (difference(DECISION, recorded, item)[0] if recorded is not None else 0.0,
                        difference(GRIDS, recorded_grids, grids)[0] if recorded_grids is not None else 0.0)
            decisions.sort(key=mismatch)
        decision, intent = decisions[0]
        self.si.intent, self.intents = intent, [intent]
        self._decisions[stamp] = decision
        return decision

    def rl_action(self, msg) -> DecisionItem | str:
        if self.setup.rl is None:
            return "a DDPG decision needs the policy (--policy)"
        recorded = _decision_item(msg)      # the recorded decision, its action recomputed
        action = self.setup.rl.agent.act(recorded.state, explore=False)
        return replace(recorded, action=np.asarray(action, np.float32))


def _si_items(decision) -> tuple[GridsItem, DecisionItem]:
    names = (*POLICY_NAMES, "fused")
    grids = GridsItem({n: np.asarray(decision.grids[n], np.float32) for n in names})
    item = DecisionItem(None if decision.subgoal is None else tuple(decision.subgoal[:2]),
                        float(np.float32(decision.fused_max)), tuple(decision.active),
                        np.asarray(decision.state, np.float32), np.asarray(decision.action, np.float32))
    return grids, item


def _message_time(m: Message) -> int:
    """When a message was made: its header stamp (the simulator's tick, the moment a node's timer
    fired). Bag times are when ``rosbag record`` got it, which under sim time lags by a tick or two
    as its clock catches up; messages without a header keep their bag time. Static transforms and
    the run's parameters hold for the whole bag (rosbag may store a latched message late)."""
    if m.topic in (TF_STATIC, RUN_CONFIG):
        return -1
    header = getattr(m.msg, "header", None)
    if header is None and m.topic == TF and m.msg.transforms:
        header = m.msg.transforms[-1].header
    return _stamp_ns(header) if header is not None else m.stamp


def _schedule(messages: list[Message], input_lead: int = 0) -> list[tuple[int, float, int, str, Message]]:
    """(time, order, sequence, what, message) in the order the ROS graph met them, by
    :func:`_message_time`: a recorded costmap is first the costmap node's update, then (right after)
    its arrival at the pre-processing and shared-intelligence nodes. Inputs come ``input_lead`` ns
    early: a node whose clock lags may have had them before an output it stamped earlier."""
    events = []
    for sequence, m in enumerate(messages):
        order, time = _ORDER[m.topic], _message_time(m)
        if m.topic == COSTMAP:
            events.append((time, order, sequence, "costmap_update", m))
            events.append((time, order + 0.5, sequence, "costmap_arrival", m))
        elif m.topic in OUTPUT_TOPICS:
            events.append((time, order, sequence, "output", m))
        else:
            events.append((time - input_lead if time >= 0 else time, order, sequence, "input", m))
    events.sort(key=lambda e: e[:3])
    return events


_NO_RL = DecisionItem(None, 0.0, (), np.zeros(0), np.zeros(0))


def replay_bag(path: str | Path, overrides: Path | None = None, policy: str | None = None,
               topics: Iterable[str] = OUTPUT_TOPICS) -> ReplayReport:
    """Recompute the outputs on ``topics`` from the bag's inputs and compare (module docstring).

    A fast-mode bag (it has /sinav/run_config) holds every input since the costmap was empty. A
    ROS recording starts whenever ``rosbag record`` subscribed, with the costmap node's history
    before it missing: its first costmap seeds the replay's (:meth:`Costmap.restore`) and is not
    compared."""
    path = Path(path)
    messages = read_run(path)
    if not messages:
        raise ReplayError(f"{path}: no sinav topics in the bag")
    setup = setup_for(messages, path, overrides, policy)
    wanted = [t for t in OUTPUT_TOPICS if t in set(topics)]
    reports = {t: TopicReport(t, MEASURES[t], setup.tolerances.of(t)) for t in wanted}
    present = {m.topic for m in messages}
    if not present & set(OUTPUT_TOPICS):
        raise ReplayError(f"{path}: nothing to compare: none of the output topics {', '.join(OUTPUT_TOPICS)}")
    recompute_costmap = SCAN in present
    if COSTMAP in reports and not recompute_costmap:
        reports[COSTMAP].skip_reason = f"no {SCAN} in the bag"
    from_ros = seed_costmap = RUN_CONFIG not in present
    if seed_costmap and COSTMAP in present:
        setup.notes.append("recorded by ROS: the first costmap seeds the replay's costmap and is not compared")
    pipeline = _Pipeline(setup, messages, ambiguous=from_ros)
    recorded_decisions = {_stamp_ns(m.msg.header): _decision_item(m.msg) for m in messages
                          if m.topic == DECISION and m.msg.source == "si"}
    recorded_grids = {_stamp_ns(m.msg.header): _grids_item(m.msg) for m in messages if m.topic == GRIDS}
    start = messages[0].stamp

    def compare(topic: str, stamp: int, recorded_msg, recomputed) -> None:
        report = reports.get(topic)
        if report is None:
            return
        report.recorded += 1
        if isinstance(recomputed, str):
            report.skipped += 1
            report.skip_reason = report.skip_reason or recomputed
            return
        value, a, b = difference(topic, RECORDED_ITEM[topic](recorded_msg), recomputed)
        report.add((stamp - start) / 1e9, value, a, b)

    for stamp, _, _, what, message in _schedule(messages, _CLOCK_LAG_NS if from_ros else 0):
        topic, msg = message.topic, message.msg
        try:
            if what == "input":
                pipeline.on_input(message)
            elif what == "costmap_update":
                if seed_costmap:
                    seed_costmap = False
                    pipeline.seed(msg)
                    if COSTMAP in reports:
                        reports[COSTMAP].recorded += 1
                elif recompute_costmap:
                    compare(COSTMAP, stamp, msg, pipeline.costmap_update(_costmap_item(msg)))
                elif COSTMAP in reports:
                    reports[COSTMAP].recorded += 1
            elif what == "costmap_arrival":
                pipeline.recorded_costmap(message)
            elif topic == CLUSTERS:
                compare(CLUSTERS, stamp, msg, pipeline.clusters(message))
            elif topic == DECISION and msg.source != "si":
                compare(DECISION, stamp, msg, pipeline.rl_action(msg))
            elif setup.rl is None and "rl" in recorded_decisions.get(_stamp_ns(msg.header), _NO_RL).policies:
                compare(topic, stamp, msg, "the decisions used an RL policy the bag does not name (give --policy)")
            else:
                decision = pipeline.si_decision(stamp, recorded_decisions.get(stamp), recorded_grids.get(stamp))
                compare(topic, stamp, msg, decision if isinstance(decision, str) else
                        _si_items(decision)[0 if topic == GRIDS else 1])
        except (PreprocessingError, ValueError) as exc:
            raise ReplayError(f"{path}: topic {topic} at t={(message.stamp - start) / 1e9:.3f} s: {exc}") from exc
    return ReplayReport(str(path), "fast-mode replay", setup.source, list(reports.values()), setup.notes)


def compare_bags(reference: str | Path, candidate: str | Path, tolerances: Tolerances | None = None,
                 window: float = 0.1, topics: Iterable[str] = OUTPUT_TOPICS) -> ReplayReport:
    """Compare two recordings of the same inputs (e.g. fast mode and the ROS nodes): each output of
    ``candidate`` with the ``reference`` message of the same topic nearest in stamp, within
    ``window`` seconds (ROS timers run at their own phase)."""
    tolerances = tolerances or Tolerances()
    wanted = [t for t in OUTPUT_TOPICS if t in set(topics)]
    streams = []
    for path in (reference, candidate):
        by_topic: dict[str, list[tuple[int, Any]]] = {t: [] for t in wanted}
        for m in read_run(path, wanted):
            if m.topic != DECISION or m.msg.source == "si":
                by_topic[m.topic].append((_stamp_ns(m.msg.header), RECORDED_ITEM[m.topic](m.msg)))
        streams.append(by_topic)
    reports = []
    start = min((s[0][0] for s in streams[0].values() if s), default=0)
    for topic in wanted:
        report = TopicReport(topic, MEASURES[topic], tolerances.of(topic))
        ref = streams[0][topic]
        report.recorded = len(streams[1][topic])
        ref_stamps = np.array([s for s, _ in ref], dtype=np.int64)
        for stamp, item in streams[1][topic]:
            if not ref:
                break
            nearest = int(np.argmin(np.abs(ref_stamps - stamp)))
            if abs(ref_stamps[nearest] - stamp) > window * 1e9:
                report.skipped += 1
                report.skip_reason = f"no {Path(reference).name} message within {window:g} s"
                continue
            value, a, b = difference(topic, ref[nearest][1], item)
            report.add((stamp - start) / 1e9, value, a, b)
        if not ref:
            report.skip_reason = f"not in {Path(reference).name}"
        reports.append(report)
    return ReplayReport(str(reference), str(candidate), "as recorded", reports)
