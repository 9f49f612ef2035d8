"""What ``asr_bag_play`` plays and when: topic selection, remapping, latched preambles, a pausable clock.

No rclpy here: the player node only turns these decisions into publishers, services
and a ``/clock``. Times are bag nanoseconds (the log time each message was recorded at).
"""

from __future__ import annotations

import re
import threading
import time
from collections import deque
from enum import Enum
from typing import TYPE_CHECKING, NamedTuple

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

from asr_common.bag.qos import matched_subscription_qos
from asr_common.errors import BagError, ConfigError

if TYPE_CHECKING:
    from collections.abc import Callable, Iterable, Sequence

_NS = 1_000_000_000


class TopicFilter(NamedTuple):
    """Which of a bag's topics to play, as ``ros2 bag play`` selects them."""

    topics: tuple[str, ...] = ()
    regex: str = ''
    exclude_topics: tuple[str, ...] = ()
    exclude_regex: str = ''


class PlayedTopic(NamedTuple):
    """A bag topic, the name it is published under and the QoS it is offered with."""

    bag_topic: str
    topic: str
    msgtype: str
    qos: Qos


def parse_remaps(entries: Iterable[str]) -> dict[str, str]:
    """``OLD:=NEW`` entries -> {old: new}; raise ConfigError on a malformed one."""
    remaps: dict[str, str] = {}
    for entry in entries:
        old, sep, new = entry.partition(':=')
        if not sep or not old.strip() or not new.strip():
            raise ConfigError(f"Remap '{entry}' must be 'OLD:=NEW', e.g. '/rgb/image_raw:=/camera/image'.")
        remaps[_absolute(old.strip())] = _absolute(new.strip())
    return remaps


def _absolute(topic: str) -> str:
    return topic if topic.startswith('/') else f'/{topic}'


def _compile(pattern: str, option: str) -> re.Pattern | None:
    if not pattern:
        return None
    try:
        return re.compile(pattern)
    except re.error as exc:
        raise ConfigError(f"{option} '{pattern}' is not a regular expression: {exc}.") from None


def select_topics(available: Sequence[str], selection: TopicFilter) -> list[str]:
    """The bag topics to play: the named ones and the regex's (all when neither is given), less the excluded.

    A named topic the bag lacks is an error, not an empty playback.
    """
    names = [_absolute(t) for t in selection.topics]
    missing = [t for t in names + [_absolute(t) for t in selection.exclude_topics] if t not in available]
    if missing:
        raise BagError(f"Topic '{missing[0]}' is not in the bag; it holds {', '.join(sorted(available))}.")
    include = _compile(selection.regex, '--regex')
    exclude = _compile(selection.exclude_regex, '--exclude-regex')
    excluded = {_absolute(t) for t in selection.exclude_topics}
    chosen = [t for t in available
              if ((not names and include is None) or t in names or (include is not None and include.search(t)))
              and t not in excluded and not (exclude is not None and exclude.search(t))]
    if not chosen:
        raise BagError('No topic of the bag is left to play after the topic selection.')
    return chosen


def playback_qos(offered: Sequence[Qos], *, depth: int) -> Qos:
    """The publisher QoS for a recorded topic, adapted to its recorded offers as ``ros2 bag play`` does.

    The rule is the recorder's: reliable and transient local only when every recorded
    publisher was. A topic recorded with no QoS (another tool's bag) is offered reliable, volatile.
    """
    return matched_subscription_qos(offered or [_DEFAULT_OFFER], depth=depth)


_DEFAULT_OFFER = Qos(
    history=QosHistory.KEEP_LAST, depth=0, reliability=QosReliability.RELIABLE, durability=QosDurability.VOLATILE,
    deadline=QosTime(0, 0), lifespan=QosTime(0, 0), liveliness=QosLiveliness.AUTOMATIC,
    liveliness_lease_duration=QosTime(0, 0), avoid_ros_namespace_conventions=False,
)


def is_latched(qos: Qos) -> bool:
    """A transient-local topic: late subscribers get its history, so its last messages are sent first."""
    return qos.durability == QosDurability.TRANSIENT_LOCAL


def latched_preamble(messages: Iterable[tuple[str, int, bytes]], *, depth: int) -> list[tuple[str, int, bytes]]:
    """The last ``depth`` messages per topic of ``messages`` (those before the start offset), in time order."""
    kept: dict[str, deque] = {}
    for message in messages:
        kept.setdefault(message[0], deque(maxlen=depth)).append(message)
    return sorted((m for queue in kept.values() for m in queue), key=lambda m: m[1])


class Wake(Enum):
    """Why a wait for a message's time ended."""

    REACHED = 'reached'
    STEPPED = 'stepped'
    STOPPED = 'stopped'


class PlaybackClock:
    """Bag time driven by a monotonic clock at ``rate``; it can pause, resume and jump.

    Waiters (``wait_until``) wake on every change, so a pause or stop takes effect at once.
    """

    def __init__(self, *, start_ns: int, rate: float, paused: bool = False, limit_ns: int | None = None,
                 now: Callable[[], float] = time.monotonic) -> None:
        """``limit_ns``: the bag time stops there (the end of what is played), so /clock never runs past it."""
        if not rate > 0:
            raise ConfigError(f'The rate must be above 0, not {rate}.')
        self._now = now
        self._rate = rate
        self._anchor_ns = start_ns
        self._limit_ns = limit_ns
        self._anchor_wall = now()
        self._paused = paused
        self._stopped = False
        self._step_requested = False
        self._changed = threading.Condition()

    @property
    def paused(self) -> bool:
        return self._paused

    def bag_ns(self) -> int:
        """The bag time now."""
        with self._changed:
            return self._bag_ns_locked()

    def _bag_ns_locked(self) -> int:
        if self._paused:
            return self._anchor_ns
        running = self._anchor_ns + int((self._now() - self._anchor_wall) * self._rate * _NS)
        return running if self._limit_ns is None else min(running, max(self._limit_ns, self._anchor_ns))

    def _reanchor(self, bag_ns: int, *, paused: bool) -> None:
        self._anchor_ns = bag_ns
        self._anchor_wall = self._now()
        self._paused = paused
        self._changed.notify_all()

    def pause(self) -> None:
        with self._changed:
            self._reanchor(self._bag_ns_locked(), paused=True)

    def resume(self) -> None:
        with self._changed:
            self._reanchor(self._bag_ns_locked(), paused=False)

    def jump(self, bag_ns: int) -> None:
        """Set the bag time, paused or not (play-next moves a paused clock to the message it sent)."""
        with self._changed:
            self._reanchor(bag_ns, paused=self._paused)

    def stop(self) -> None:
        with self._changed:
            self._stopped = True
            self._changed.notify_all()

    def step(self) -> bool:
        """Ask a paused clock to let the next message go now; False (nothing asked) while playing."""
        with self._changed:
            if not self._paused or self._stopped:
                return False
            self._step_requested = True
            self._changed.notify_all()
            return True

    def wait_until(self, bag_ns: int, *, poll_s: float = 0.5) -> Wake:
        """Block until the bag time reaches ``bag_ns``, a step is asked for while paused, or a stop."""
        with self._changed:
            while not self._stopped:
                if self._paused:
                    if self._step_requested:
                        self._step_requested = False
                        self._reanchor(max(bag_ns, self._anchor_ns), paused=True)
                        return Wake.STEPPED
                    self._changed.wait(poll_s)
                    continue
                remaining = (bag_ns - self._bag_ns_locked()) / (self._rate * _NS)
                if remaining <= 0:
                    return Wake.REACHED
                self._changed.wait(min(remaining, poll_s))
            return Wake.STOPPED


class PlayWindow(NamedTuple):
    """The bag time span one pass plays."""

    start_ns: int
    stop_ns: int


def play_window(*, bag_start_ns: int, bag_end_ns: int, start_offset_s: float, duration_s: float | None) -> PlayWindow:
    """[start + offset, start + offset + duration] within the bag; raise ConfigError when it is empty."""
    if start_offset_s < 0 or (duration_s is not None and duration_s <= 0):
        raise ConfigError('--start-offset must be at least 0 and --duration above 0.')
    start = bag_start_ns + int(start_offset_s * _NS)
    if start > bag_end_ns:
        raise ConfigError(
            f'--start-offset {start_offset_s} s lies after the bag\'s end ({(bag_end_ns - bag_start_ns) / _NS:.2f} s).'
        )
    stop = bag_end_ns if duration_s is None else min(bag_end_ns, start + int(duration_s * _NS))
    return PlayWindow(start, stop)
