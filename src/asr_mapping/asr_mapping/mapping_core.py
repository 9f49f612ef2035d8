"""The mapping node's work per message and per request, without ROS: the one copy the node and the headless runner call.

Frame intake (pairing by stamp, decoding, the reasons a frame is dropped), integration
with its map messages, the score_viewpoints answer with its guards and save_map, and a
fresh map when the bridge's status names a new episode. Message classes in and out, no Node.
"""

from __future__ import annotations

import time
from collections import deque
from pathlib import Path
from typing import NamedTuple

import numpy as np
from asr_msgs.msg import EpisodeStatus, MapUpdated
from asr_msgs.srv import SaveMap, ScoreViewpoints
from sensor_msgs.msg import PointCloud2

from asr_common import logs
from asr_common.episodes import EpisodeWatch, Recent
from asr_common.geometry import rotation_angle
from asr_common.logs import LogLine
from asr_common.rgbd_frames import Frame, FrameAssembler, FrameError, part_value
from asr_common.ros_convert import pose_from_msg, stamp_ns, time_of_ns
from asr_mapping import map_messages
from asr_mapping.mapper import Mapper
from asr_mapping.params import MappingConfig

# Frames kept after integration, for a new episode whose first frames came before its status
# (a few at most: the status is published with the first frame).
REPLAYED_FRAMES = 8
# More candidates than any decision scores (ActiveGS: 100) in one request: refused, not rendered for minutes.
MAX_CANDIDATES = 10_000


class MapOutput(NamedTuple):
    """What one map update publishes: the clouds (the Gaussians only every few frames) and map_updated."""

    clouds: dict[str, PointCloud2]
    updated: MapUpdated


def publish_gaussians(frames: int, every: int) -> bool:
    """Whether the update after ``frames`` frames carries the (large) Gaussians cloud."""
    return (frames - 1) % max(every, 1) == 0


def is_keyframe(frame: Frame, last: Frame | None, *, step: float) -> bool:
    """Whether ``frame`` is taken: always with ``step`` 0, else once the camera moved ``step`` metres or turned
    ``step`` radians since the ``last`` frame taken."""
    if step <= 0 or last is None:
        return True
    turned = rotation_angle(last.rotation, frame.rotation)
    step -= 1e-6  # a simulated robot's 0.3 m step must count as 0.3 m
    return bool(np.linalg.norm(frame.position - last.position) >= step or turned >= step)


class MappingCore:
    """Holds the mapper, the frames waiting for their parts or for integration, and the drop count."""

    def __init__(self, config: MappingConfig) -> None:
        self.config = config
        self._assembler = FrameAssembler(max_pose_age_ns=int(config.max_pose_age * 1e9),
                                         slop_ns=int(config.sync_slop * 1e9), hold_ns=int(config.sync_timeout * 1e9))
        self.episodes = EpisodeWatch()
        self._start_map()

    def _start_map(self) -> None:
        """An empty map with nothing queued, as a fresh node has (the parts waiting in the assembler stay)."""
        self.mapper = Mapper(self.config.mapper)
        self._queue: deque[Frame] = deque()
        self._recent: Recent[Frame] = Recent(REPLAYED_FRAMES)
        self.dropped = 0
        self.skipped = 0  # complete frames too near the last one taken (keyframe_step)
        self._last_taken: Frame | None = None
        self._first_stamp: int | None = None
        self._stamp: int | None = None
        self._updated: MapUpdated | None = None
        self._seen = 0  # the newest frame taken in with none before it queued (newest_frame)
        self._skipped_queued = 0  # a frame skipped while keyframes before it wait: seen once they are integrated
        self._seen_published = 0
        self._idle_left = 0  # idle steps still allowed since the last keyframe integrated
        self.idle_steps = 0  # idle steps taken in this episode

    @property
    def frames(self) -> int:
        return self.mapper.frames

    @property
    def waiting(self) -> int:
        """Frames still waiting for a part."""
        return self._assembler.pending

    @property
    def ready(self) -> int:
        """Complete frames waiting to be integrated."""
        return len(self._queue)

    def add(self, kind: str, msg, *, now_ns: int) -> list[str]:
        """One message of a frame (colour, depth, info, pose); the reasons of the frames it drops.

        Raises ValueError for a pose message that cannot be a pose (its frame waits for another) or a camera info
        whose lens cannot be undone.
        """
        value = part_value(kind, msg)
        self.episodes.note(stamp_ns(msg.header))
        return self._take(self._assembler.add(kind, stamp_ns(msg.header), value, now_ns=now_ns))

    def expire(self, *, now_ns: int) -> list[str]:
        """Frames that waited ``sync_timeout`` for a part: kept if complete, else their reasons."""
        return self._take(self._assembler.expire(now_ns=now_ns))

    def on_status(self, msg: EpisodeStatus) -> list[LogLine]:
        """A status of the bridge: one naming a new episode starts an empty map, taking the new episode's frames
        that came before it again and leaving out the old episode's frames still queued."""
        start, refused = self.episodes.take(msg)
        if start is None:
            return refused
        if not start.follows or self._first_stamp is None or self._first_stamp >= start.stamp_ns:
            return [logs.info(f"Mapping episode '{start.episode_id}'")]  # the map holds only its frames
        again = self._recent.since(start.stamp_ns)
        lost = not self._recent.covers(start.stamp_ns)
        queued = [frame for frame in self._queue if frame.stamp_ns >= start.stamp_ns]
        left_out, old_frames = len(self._queue) - len(queued), self.frames
        self._start_map()
        self._take([*again, *queued])
        log = [logs.info(f"Episode '{start.episode_id}': a new map (the last held {old_frames} frames; "
                         f'{len(again)} frames of the new episode taken again, {left_out} queued frames of the old '
                         'one left out)')]
        if lost:
            log.append(logs.error(f'More than {REPLAYED_FRAMES} frames of the new episode came before its status; '
                                  'the earliest are not in its map'))
        return log

    def _take(self, results: list[Frame | FrameError]) -> list[str]:
        reasons = []
        for result in results:
            if not isinstance(result, FrameError) and self.episodes.is_over(result.stamp_ns):
                reasons.append(f"it belongs to an episode before '{self.episodes.episode_id}'")
            elif isinstance(result, FrameError):
                self.dropped += 1
                reasons.append(str(result))
            elif is_keyframe(result, self._last_taken, step=self.config.keyframe_step):
                self._last_taken = result
                self._queue.append(result)
            else:
                self.skipped += 1
                if self._queue:
                    self._skipped_queued = max(self._skipped_queued, result.stamp_ns)
                else:
                    self._seen = max(self._seen, result.stamp_ns)
        return reasons

    def skip_update(self) -> MapUpdated | None:
        """map_updated once a skipped frame is the newest taken in, so that whoever waits for the frames up to a
        moment (nav_monitor, for the view where the base stopped) knows the map has them; None when nothing new."""
        if self._updated is None or self._seen <= self._seen_published:
            return None
        return self._stamped(self._updated)

    def _stamped(self, updated: MapUpdated) -> MapUpdated:
        updated.frames_skipped = self.skipped
        updated.frames_waiting = len(self._queue)
        updated.newest_frame = time_of_ns(self._seen)
        self._seen_published = self._seen
        return updated

    def drop_update(self) -> MapUpdated:
        """map_updated with the drops counted, at once, so that whoever waits for a frame count is not kept waiting."""
        if self._updated is None:
            self._updated = MapUpdated(header=map_messages.map_header(None, self.config.map_frame))
        self._updated.frames_dropped = self.dropped
        self._updated.episode_id = self.episodes.episode_id
        return self._stamped(self._updated)

    def integrate_next(self) -> MapOutput:
        """Integrate the oldest complete frame; the update to publish."""
        frame = self._queue.popleft()
        start = time.perf_counter()
        self.mapper.integrate(frame)
        self._recent.add(frame.stamp_ns, frame)
        self._stamp = frame.stamp_ns
        self._seen = max(self._seen, frame.stamp_ns, 0 if self._queue else self._skipped_queued)
        self._first_stamp = frame.stamp_ns if self._first_stamp is None else self._first_stamp
        self._idle_left = self.config.idle_steps
        return self._output(time.perf_counter() - start,
                            with_gaussians=publish_gaussians(self.frames, self.config.gaussians_every))

    def idle_step(self) -> bool:
        """One step of refinement on past keyframes if no frame is queued and ``idle_steps`` allow one since the
        last keyframe; whether it ran. The clouds are not published again: the next keyframe's update has it."""
        if self._idle_left <= 0 or self._queue:
            return False
        self.mapper.refine(steps=1)
        self._idle_left -= 1
        self.idle_steps += 1
        return True

    def _output(self, seconds: float, *, with_gaussians: bool) -> MapOutput:
        clouds, self._updated = map_messages.map_messages(
            self.mapper.clouds(), header=map_messages.map_header(self._stamp, self.config.map_frame),
            frames=self.frames, dropped=self.dropped, seconds=seconds, with_gaussians=with_gaussians)
        self._updated.episode_id = self.episodes.episode_id
        return MapOutput(clouds, self._stamped(self._updated))

    def score(self, request: ScoreViewpoints.Request) -> ScoreViewpoints.Response:
        """The score_viewpoints answer: refused (with the reason) until the map holds the frames asked for,
        and for a candidate pose that is not finite."""
        response = ScoreViewpoints.Response(frames_integrated=self.frames)
        if self.frames + self.dropped < request.frames_required or self.mapper.camera is None:
            response.message = (f'the map holds {self.frames} frames ({self.dropped} dropped), '
                                 f'{max(request.frames_required, 1)} required')
            return response
        count = len(request.candidate_poses)
        if count > MAX_CANDIDATES:
            response.message = f'{count} candidates, more than the {MAX_CANDIDATES} scored at once'
            return response
        try:
            poses = [pose_from_msg(m) for m in request.candidate_poses]
            if not all(np.all(np.isfinite(p.position)) for p in poses):
                raise ValueError('NaN or infinite position')
        except ValueError as exc:
            response.message = f'a candidate pose is invalid: {exc}'
            return response
        start = time.perf_counter()
        scores = self.mapper.score(poses, information_gain=request.information_gain)
        scoring = self.mapper.config.scoring
        return map_messages.fill_scores(response, scores, pixels=scoring.width * scoring.height,
                                        seconds=time.perf_counter() - start)

    def save(self, directory: str) -> tuple[SaveMap.Response, MapOutput | None]:
        """save_map: map.ply and voxels.npz (an empty map too); the saved map is also the last one to publish."""
        response, folder = SaveMap.Response(), Path(directory or '.')
        try:
            files = self.mapper.save(folder)
        except OSError as exc:
            response.success, response.message = False, f'Cannot save the map in {folder}: {exc.strerror}'
            return response, None
        response.success, response.message = True, f'saved {self.frames} frames'
        response.files = [str(f) for f in files]
        last = self._updated.update_time if self._updated else 0.0
        return response, self._output(last, with_gaussians=True) if self.frames else None
