"""A transform tree in time, kept as tf2's buffer keeps it (tf2_ros cannot be installed here).

Each frame has one parent. A static edge (``/tf_static``) holds at every time; a dynamic edge
(``/tf``) holds between its oldest and newest sample, interpolated between the two samples
around the asked time: translation linearly, rotation by slerp. ``lookup`` composes the edges
from ``source`` up to the frames' common ancestor and down to ``target``. Time 0 asks for the
latest time at which every dynamic edge of the chain is known, as tf2's ``TimePointZero`` does.
A dynamic edge keeps ``cache_ns`` of history before its newest sample (tf2: 10 s), so memory stays bounded.

Stamps are integer nanoseconds (builtin_interfaces/Time as ``sec * 10**9 + nanosec``).
"""

from __future__ import annotations

import bisect
from typing import NamedTuple

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from asr_common.geometry import Pose

LATEST = 0
DEFAULT_CACHE_NS = 10 * 10**9


class TransformError(LookupError):
    """A transform that the buffer cannot give; the message says which frames and why."""


class ConnectivityError(TransformError):
    """The two frames are not in one tree, or a frame was never heard of."""


class ExtrapolationError(TransformError):
    """The asked time lies outside what a dynamic edge of the chain holds."""


class Transform(NamedTuple):
    """parent <- child: a point ``p`` in the child frame is ``rotation @ p + translation`` in the parent."""

    rotation: np.ndarray
    translation: np.ndarray

    def then(self, inner: Transform) -> Transform:
        """``self * inner``: first ``inner``, then ``self``."""
        return Transform(self.rotation @ inner.rotation, self.rotation @ inner.translation + self.translation)

    def inverse(self) -> Transform:
        return Transform(self.rotation.T, -self.rotation.T @ self.translation)

    def as_pose(self) -> Pose:
        """The child frame's pose in the parent frame."""
        return Pose(self.rotation, self.translation)


IDENTITY = Transform(np.eye(3), np.zeros(3))


class _Samples:
    """One dynamic edge: its parent and its samples in time order."""

    def __init__(self, parent: str) -> None:
        self.parent = parent
        self.stamps: list[int] = []
        self.transforms: list[Transform] = []

    def add(self, stamp: int, transform: Transform, *, cache_ns: int) -> None:
        index = bisect.bisect_left(self.stamps, stamp)
        if index < len(self.stamps) and self.stamps[index] == stamp:
            self.transforms[index] = transform  # a repeated stamp replaces, as tf2 keeps one sample per time
        else:
            self.stamps.insert(index, stamp)
            self.transforms.insert(index, transform)
        keep_from = bisect.bisect_left(self.stamps, self.stamps[-1] - cache_ns)
        del self.stamps[:keep_from], self.transforms[:keep_from]

    def at(self, stamp: int, *, child: str) -> Transform:
        first, last = self.stamps[0], self.stamps[-1]
        if stamp == LATEST:
            return self.transforms[-1]
        if not first <= stamp <= last:
            raise ExtrapolationError(
                f"'{self.parent}' -> '{child}' is known from {first / 1e9:.3f} s to {last / 1e9:.3f} s, "
                f'not at {stamp / 1e9:.3f} s')
        index = bisect.bisect_left(self.stamps, stamp)
        if self.stamps[index] == stamp:
            return self.transforms[index]
        a, b = self.transforms[index - 1], self.transforms[index]
        u = (stamp - self.stamps[index - 1]) / (self.stamps[index] - self.stamps[index - 1])
        rotation = Slerp([0.0, 1.0], Rotation.from_matrix([a.rotation, b.rotation]))([u]).as_matrix()[0]
        return Transform(rotation, (1.0 - u) * a.translation + u * b.translation)


class TransformBuffer:
    """Static and dynamic edges of one frame tree; ``lookup`` answers target <- source at a time."""

    def __init__(self, *, cache_ns: int = DEFAULT_CACHE_NS) -> None:
        self._cache_ns = cache_ns
        self._static: dict[str, tuple[str, Transform]] = {}
        self._dynamic: dict[str, _Samples] = {}

    def set_transform(self, *, parent: str, child: str, stamp: int, transform: Transform, static: bool) -> None:
        """Add one edge sample; a frame that changes parent (or between static and dynamic) starts afresh."""
        if not parent or not child or parent == child:
            raise ValueError(f"a transform needs two different frame names, not '{parent}' -> '{child}'")
        if static:
            self._dynamic.pop(child, None)
            self._static[child] = (parent, transform)
            return
        self._static.pop(child, None)
        samples = self._dynamic.get(child)
        if samples is None or samples.parent != parent:
            samples = self._dynamic[child] = _Samples(parent)
        samples.add(stamp, transform, cache_ns=self._cache_ns)

    def frames(self) -> set[str]:
        """Every frame named so far, as parent or child."""
        children = set(self._static) | set(self._dynamic)
        return children | {self._parent_of(child) for child in children}

    def newest_stamp(self, *, parent: str, child: str) -> int | None:
        """The newest sample of the dynamic edge parent -> child, or None when there is none."""
        samples = self._dynamic.get(child)
        return samples.stamps[-1] if samples is not None and samples.parent == parent else None

    def lookup(self, *, target: str, source: str, stamp: int = LATEST) -> Transform:
        """target <- source at ``stamp`` (LATEST: the newest time the whole chain holds)."""
        up_from_source, up_from_target = self._chain(source), self._chain(target)
        common = next((frame for frame in up_from_source if frame in set(up_from_target)), None)
        if common is None:
            raise ConnectivityError(f"'{source}' and '{target}' are not connected: "
                                    f"'{up_from_source[-1]}' and '{up_from_target[-1]}' are the roots of their trees")
        source_edges = up_from_source[:up_from_source.index(common)]
        target_edges = up_from_target[:up_from_target.index(common)]
        if stamp == LATEST:
            stamp = self._latest_common(source_edges + target_edges)
        common_from_source = self._up(source_edges, stamp)
        common_from_target = self._up(target_edges, stamp)
        return common_from_target.inverse().then(common_from_source)

    def _parent_of(self, child: str) -> str:
        return self._static[child][0] if child in self._static else self._dynamic[child].parent

    def _chain(self, frame: str) -> list[str]:
        """``frame`` and its ancestors up to the root."""
        if frame not in self.frames():
            known = ', '.join(sorted(self.frames())) or 'none'
            raise ConnectivityError(f"frame '{frame}' does not exist (known: {known})")
        chain = [frame]
        while chain[-1] in self._static or chain[-1] in self._dynamic:
            parent = self._parent_of(chain[-1])
            if parent in chain:
                raise ConnectivityError(f"the frames {' -> '.join([*chain, parent])} form a loop")
            chain.append(parent)
        return chain

    def _latest_common(self, children: list[str]) -> int:
        newest = [self._dynamic[child].stamps[-1] for child in children if child in self._dynamic]
        return min(newest) if newest else LATEST

    def _up(self, children: list[str], stamp: int) -> Transform:
        """ancestor <- children[0], composed edge by edge up the chain."""
        result = IDENTITY
        for child in children:
            if child in self._static:
                edge = self._static[child][1]
            else:
                edge = self._dynamic[child].at(stamp, child=child)
            result = edge.then(result)
        return result
