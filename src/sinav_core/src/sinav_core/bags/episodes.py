"""One ROS1 bag per DDPG episode: names, the check before anything runs, and the recording context.

``sinav train``, ``sinav eval-policy`` and ``sinav bag collect`` with ``--bag-dir DIR`` write
``DIR/episode_NNNNN.bag`` for episode N (``sinav eval``: ``DIR/AGENT_WORLD_trialNNN.bag``), each a
:class:`~sinav_core.bags.recorder.BagRecorder` bag (``.partial`` until the episode ends; never
overwritten). :func:`check_bag_dir` runs before the first episode, so an existing bag stops the
command before it has done anything.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from sinav_core.bags.recorder import BagRecorder

if TYPE_CHECKING:
    from sinav_core.ddpg.env import SubgoalEnv

__all__ = ["EpisodeBags", "check_bag_dir", "episode_bag_name", "maybe_recording", "trial_bag_name"]


def episode_bag_name(episode: int) -> str:
    """``episode_NNNNN.bag``."""
    return f"episode_{episode:05d}.bag"


def trial_bag_name(agent: str, world: str, trial: int) -> str:
    """``AGENT_WORLD_trialNNN.bag`` for an evaluation trial (a world file by its stem)."""
    return f"{agent}_{Path(world).stem}_trial{trial:03d}.bag"


def check_bag_dir(folder: str | Path, names: Iterable[str], flag: str = "--bag-dir") -> Path:
    """Before anything runs: ``folder`` is (or can become) a directory and none of the bags ``names``
    exists yet. Raises ValueError naming ``flag``, the folder and the first existing bag."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"{flag} {folder}: not a directory")
    existing = [name for name in names if (folder / name).exists()]
    if existing:
        more = f" (and {len(existing) - 1} more)" if len(existing) > 1 else ""
        raise ValueError(f"{flag} {folder}: {existing[0]} already exists{more}; bags are never overwritten")
    return folder


@dataclass(frozen=True)
class EpisodeBags:
    """Where and how to record episodes: ``folder``, BZ2 chunks or not."""

    folder: Path
    bz2: bool = False

    def path(self, episode: int) -> Path:
        return Path(self.folder) / episode_bag_name(episode)

    @contextlib.contextmanager
    def recording(self, env: SubgoalEnv, episode: int, name: str | None = None) -> Iterator[BagRecorder]:
        """Record what ``env`` does inside the block into one bag (``name`` or episode_NNNNN.bag):
        sets ``env.recorder`` and clears it afterwards; the bag keeps its ``.partial`` name if the
        block raises."""
        folder = Path(self.folder)
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / (name or episode_bag_name(episode))
        with BagRecorder(path, config=env.sim.config, bz2=self.bz2) as recorder:
            env.recorder = recorder
            try:
                yield recorder
            finally:
                env.recorder = None


def maybe_recording(bags: EpisodeBags | None, env: SubgoalEnv, episode: int, name: str | None = None):
    """:meth:`EpisodeBags.recording`, or a no-op context without bags."""
    return contextlib.nullcontext() if bags is None else bags.recording(env, episode, name)

