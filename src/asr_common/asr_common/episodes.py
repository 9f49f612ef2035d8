"""Episode boundaries from the bridge's statuses: which episode a stamped message belongs to.

The bridge's ``reset_episode`` starts a new episode id with a /clock that never runs
backwards, and the new episode's first status carries its first frame's stamp. Statuses
and frames come on separate topics, so a node may see the new episode's first frames
before its status: everything stamped from that first status on belongs to the new
episode, everything before it to one that is over. No rclpy: callers pass ids and stamps.
"""

from __future__ import annotations

from collections import deque
from typing import Generic, NamedTuple, TypeVar

from asr_common import logs
from asr_common.logs import LogLine
from asr_common.ros_convert import stamp_ns

Item = TypeVar('Item')

# How far past the newest message taken a new episode's status may be stamped: the bridge stamps it
# with that episode's first frame, a second of sim time after the last one. A status stamped further
# ahead would make every frame until then count as the old episode's.
MAX_AHEAD_NS = 60 * 10**9


class EpisodeStart(NamedTuple):
    """An episode id, the stamp of the first status that named it, and whether it follows another episode."""

    episode_id: str
    stamp_ns: int
    follows: bool  # False for the first episode seen: what came before its status is its own (a driver up first)


class EpisodeWatch:
    """The current episode, by the statuses seen so far."""

    def __init__(self) -> None:
        self.current: EpisodeStart | None = None
        self._newest: int | None = None

    def note(self, stamp_ns: int) -> None:
        """A message taken (a frame part, a pose): statuses are checked against the newest."""
        self._newest = stamp_ns if self._newest is None else max(self._newest, stamp_ns)

    @property
    def episode_id(self) -> str:
        """The current episode's id; '' before the first status."""
        return self.current.episode_id if self.current else ''

    def on_status(self, *, episode_id: str, stamp_ns: int) -> EpisodeStart | None:
        """The start of the episode this status opens; None when it names the current one or is older than it.

        Raises ValueError for a status of a new episode stamped more than MAX_AHEAD_NS past the newest message.
        """
        if self.current is not None and (episode_id == self.current.episode_id or stamp_ns < self.current.stamp_ns):
            return None
        if self._newest is not None and stamp_ns > self._newest + MAX_AHEAD_NS:
            ahead = (stamp_ns - self._newest) / 1e9
            raise ValueError(f"a status of episode '{episode_id}' stamped {ahead:.0f} s after the newest message")
        self.current = EpisodeStart(episode_id, stamp_ns, follows=self.current is not None)
        return self.current

    def take(self, msg) -> tuple[EpisodeStart | None, list[LogLine]]:
        """An EpisodeStatus message: the start it opens (see on_status), or None with the error line that says why
        a status stamped too far ahead is ignored."""
        try:
            return self.on_status(episode_id=msg.episode_id, stamp_ns=stamp_ns(msg.header)), []
        except ValueError as exc:
            return None, [logs.error(f'Ignored {exc}')]

    def is_over(self, stamp_ns: int) -> bool:
        """Whether a message stamped ``stamp_ns`` belongs to an episode before the current one."""
        return self.current is not None and self.current.follows and stamp_ns < self.current.stamp_ns


class Recent(Generic[Item]):
    """The last ``size`` stamped items, oldest first: what to hand a fresh core when an episode's status comes late."""

    def __init__(self, size: int) -> None:
        self._items: deque[tuple[int, Item]] = deque(maxlen=size)

    def add(self, stamp_ns: int, item: Item) -> None:
        self._items.append((stamp_ns, item))

    def since(self, stamp_ns: int) -> list[Item]:
        """The items stamped at or after ``stamp_ns``, oldest first."""
        return [item for stamp, item in self._items if stamp >= stamp_ns]

    def covers(self, stamp_ns: int) -> bool:
        """Whether every item stamped at or after ``stamp_ns`` is still held (none fell out of the window)."""
        return len(self._items) < self._items.maxlen or self._items[0][0] < stamp_ns
