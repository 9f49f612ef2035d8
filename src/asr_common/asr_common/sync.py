"""Pairing messages of several topics by stamp, as message_filters' ApproximateTime policy does, with a bounded wait.

Each topic has its own DDS reader, so the parts of one frame (colour, depth, camera
info, pose) or of one map update arrive in any order, and a reliable stream that lost
a sample on the wire stalls until the writer repairs it (seconds under load). A set is
built around each message of the pivot topic. For an event topic (depth, pose) the
part is the message nearest in stamp within that topic's tolerance, settled when its
stamp is exact or a later message of that topic has come (one topic arrives in order,
so nothing nearer can follow). For a state topic (camera info) the part is the latest
message at or before the pivot's stamp plus the tolerance, settled as soon as there is
one. A set is decided once every part is settled, or once it has waited ``hold_ns``;
it is then complete, or dropped with the reason. Nothing that arrived is discarded
before its set is decided, and sets are decided in stamp order.

No rclpy: callers pass stamps and arrival times in nanoseconds, so tests drive it
with any order and timing.
"""

from __future__ import annotations

from typing import Any, NamedTuple


class Matched(NamedTuple):
    """A complete set: the pivot's stamp and every topic's message (the pivot's included)."""

    stamp_ns: int
    parts: dict[str, Any]


class Dropped(NamedTuple):
    """A set, or a message of a frame part, that stayed incomplete: what had arrived and why it is dropped."""

    stamp_ns: int
    reason: str
    parts: dict[str, Any]


class _Pending(NamedTuple):
    value: Any
    arrived_ns: int


class _Part(NamedTuple):
    stamp_ns: int | None  # the message this set takes, if any
    settled: bool
    nearest_ns: int | None  # the nearest message at any distance, for the reason


class StampSync:
    """Sets of one message per topic around each message of ``pivot``; see the module's docstring.

    ``tolerances`` gives each other topic's largest stamp distance from the pivot's, in
    nanoseconds; ``states`` names the state topics among them. ``labels`` names topics in
    reasons. ``unmatched`` lists topics whose messages are frame parts: each goes to one set
    only, and one that no pivot message ever took is reported as dropped when it is discarded. With ``latest_only``
    only the newest complete set matters (maps published with a history of one): a newer
    complete set, or newer messages of its parts, silently supersede an older one.
    """

    def __init__(self, *, pivot: str, tolerances: dict[str, int], hold_ns: int, states: tuple[str, ...] = (),
                 labels: dict[str, str] | None = None, unmatched: tuple[str, ...] = (), latest_only: bool = False,
                 keep: int = 64) -> None:
        if pivot in tolerances:
            raise ValueError(f'the pivot {pivot!r} cannot also be a matched topic')
        if not set(states) <= set(tolerances):
            raise ValueError(f'state topics {sorted(set(states) - set(tolerances))} have no tolerance')
        self.pivot, self.tolerances, self.hold_ns, self.states = pivot, dict(tolerances), hold_ns, set(states)
        self.labels = {name: name for name in (pivot, *tolerances)} | (labels or {})
        self.unmatched, self.latest_only, self.keep = set(unmatched), latest_only, keep
        self._pending: dict[int, _Pending] = {}
        self._items: dict[str, dict[int, Any]] = {name: {} for name in tolerances}
        self._taken: dict[str, set[int]] = {name: set() for name in tolerances}
        self._decided_ns: int | None = None

    @property
    def pending(self) -> int:
        """Pivot messages whose set is not decided yet."""
        return len(self._pending)

    def add(self, topic: str, stamp_ns: int, value: Any, *, now_ns: int) -> list[Matched | Dropped]:
        """Store one message; return the sets (and dropped parts) it decides, oldest first."""
        if topic == self.pivot:
            self._pending[stamp_ns] = _Pending(value, now_ns)
        elif topic in self._items:
            self._items[topic][stamp_ns] = value
        else:
            raise KeyError(f'{topic!r} is not one of the synchronised topics')
        return self._decide(now_ns)

    def expire(self, *, now_ns: int) -> list[Matched | Dropped]:
        """The sets that have waited ``hold_ns`` by ``now_ns`` (call it from a timer)."""
        return self._decide(now_ns)

    def _part(self, topic: str, stamp_ns: int) -> _Part:
        stamps, tolerance = self._items[topic], self.tolerances[topic]
        if not stamps:
            return _Part(None, False, None)
        nearest = min(stamps, key=lambda s: (abs(s - stamp_ns), s))
        if topic in self.states:
            before = [s for s in stamps if s <= stamp_ns + tolerance]
            return _Part(max(before) if before else None, bool(before) or min(stamps) > stamp_ns + tolerance, nearest)
        # A frame part belongs to one set: two pivots closer than the tolerance (a simulated robot's
        # last step of a few millimetres) took the same depth image, and the other was left over.
        offered = [s for s in stamps if topic not in self.unmatched or s not in self._taken[topic]]
        closest = min(offered, key=lambda s: (abs(s - stamp_ns), s)) if offered else None
        within = closest if closest is not None and abs(closest - stamp_ns) <= tolerance else None
        return _Part(within, bool(offered) and max(offered) >= stamp_ns, nearest)

    def _decide(self, now_ns: int) -> list[Matched | Dropped]:
        results: list[Matched | Dropped] = []
        for stamp_ns in sorted(self._pending):
            pending = self._pending[stamp_ns]
            parts = {topic: self._part(topic, stamp_ns) for topic in self._items}
            settled = all(p.settled for p in parts.values())
            complete = all(p.stamp_ns is not None for p in parts.values())
            waited = now_ns - pending.arrived_ns >= self.hold_ns
            if complete and (settled or waited):
                results.append(self._matched(stamp_ns, pending.value, parts))
            elif self.latest_only and self._superseded(stamp_ns):
                del self._pending[stamp_ns]  # newer maps stand for it: with a history of one, not a loss
            elif settled or waited:
                results.append(self._dropped(stamp_ns, pending.value, parts, waited=waited))
            elif not self.latest_only:
                break  # in stamp order: a later set waits for this one
        if self.latest_only and any(isinstance(r, Matched) for r in results):
            newest = max(r.stamp_ns for r in results if isinstance(r, Matched))
            self._pending = {s: p for s, p in self._pending.items() if s > newest}
            results = [r for r in results if r.stamp_ns >= newest]
        return results + self._prune()

    def _superseded(self, stamp_ns: int) -> bool:
        return any(s > stamp_ns for s in self._pending) or any(s > stamp_ns for i in self._items.values() for s in i)

    def _matched(self, stamp_ns: int, value: Any, parts: dict[str, _Part]) -> Matched:
        del self._pending[stamp_ns]
        self._decided_ns = max(stamp_ns, self._decided_ns or stamp_ns)
        for topic, part in parts.items():
            self._taken[topic].add(part.stamp_ns)
        return Matched(stamp_ns, {self.pivot: value, **{t: self._items[t][p.stamp_ns] for t, p in parts.items()}})

    def _dropped(self, stamp_ns: int, value: Any, parts: dict[str, _Part], *, waited: bool) -> Dropped:
        del self._pending[stamp_ns]
        self._decided_ns = max(stamp_ns, self._decided_ns or stamp_ns)
        reasons = []
        for topic, part in parts.items():
            if part.stamp_ns is not None:
                continue
            label, tolerance = self.labels[topic], self.tolerances[topic] / 1e9
            if part.nearest_ns is None:
                reasons.append(f'no {label} has arrived' + (f' within {self.hold_ns / 1e9:g} s' if waited else ''))
            elif topic in self.states:
                reasons.append(f'no {label} at or before the {self.labels[self.pivot]} has arrived'
                               + (f' within {self.hold_ns / 1e9:g} s' if waited else ''))
            else:
                reasons.append(f'the nearest {label} is {abs(part.nearest_ns - stamp_ns) / 1e9:.3g} s away from the '
                               f'{self.labels[self.pivot]} (at most {tolerance:g} s)')
        found = {t: p.stamp_ns for t, p in parts.items() if p.stamp_ns is not None}
        for topic, stamp in found.items():
            self._taken[topic].add(stamp)  # dropped with this set, not again on their own
        have = {self.pivot: value, **{t: self._items[t][s] for t, s in found.items()}}
        return Dropped(stamp_ns, '; '.join(reasons), have)

    def _prune(self) -> list[Dropped]:
        """Forget messages no future set can take (older than every pending and the last decided stamp), and excess.

        A state topic keeps its latest message before that floor: later sets may still take it.
        """
        floors = [*self._pending, *([self._decided_ns] if self._decided_ns is not None else [])]
        dropped = []
        for topic, stamps in self._items.items():
            old = {s for s in stamps if floors and s < min(floors) - self.tolerances[topic]}
            if topic in self.states and old:
                old.discard(max(old))
            old.update(sorted(stamps)[:max(len(stamps) - self.keep, 0)])
            for stamp in sorted(old):
                value = stamps.pop(stamp)
                if topic in self.unmatched and stamp not in self._taken[topic]:
                    dropped.append(Dropped(stamp, f'a {self.labels[topic]} that no {self.labels[self.pivot]} '
                                                  f'within {self.tolerances[topic] / 1e9:g} s came for',
                                           {topic: value}))
                self._taken[topic].discard(stamp)
        return dropped
