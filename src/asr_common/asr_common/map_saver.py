"""Has the mapping node save its map once it has taken every frame of an episode (by map_updated's count and id)."""

from __future__ import annotations

from typing import Callable

from asr_msgs.msg import MapUpdated
from asr_msgs.srv import SaveMap
from rclpy.node import Node

from asr_common import node_runtime


class MapSaver:
    """Part of a node: ``save_after(frames)``, then ``on_done(files)`` once saved or ``on_done(None)`` on failure;
    again for each episode of a long-lived node graph."""

    def __init__(self, node: Node, *, directory: str, updated_topic: str, service: str,
                 on_done: Callable[[list[str] | None], None]) -> None:
        self._node, self._directory, self._service, self._on_done = node, directory, service, on_done
        self._target = directory
        self._frames: int | None = None
        self._episode = ''  # the episode whose map is to be saved ('' for any)
        self._mapped: tuple[str, int] = ('', 0)  # the latest map update's episode and frames taken
        self._saving = False
        node.create_subscription(MapUpdated, updated_topic, self._on_update, node_runtime.reliable_latched(1))
        self._client = node.create_client(SaveMap, service)

    def save_after(self, frames: int, *, episode_id: str = '', directory: str | None = None) -> None:
        """Save once the map of ``episode_id`` has taken ``frames`` frames, into ``directory`` (default: the one
        given at construction)."""
        self._node.get_logger().info(f'Waiting for the mapping node to take all {frames} frames, then saving the map')
        self._frames, self._episode = frames, episode_id
        self._target = self._directory if directory is None else directory
        self._try()

    def _on_update(self, update: MapUpdated) -> None:
        self._mapped = (update.episode_id, update.frames_integrated + update.frames_dropped)
        self._try()

    def _try(self) -> None:
        episode, mapped = self._mapped
        wanted = not self._episode or episode in ('', self._episode)  # a map of the episode to save, or unnamed
        if self._saving or self._frames is None or mapped < self._frames or not wanted:
            return
        if not self._client.service_is_ready():
            self._node.get_logger().error(f"The mapping node's {self._service} service is not up; the map is not saved")
            return self._on_done(None)
        self._saving = True
        self._client.call_async(SaveMap.Request(directory=self._target)).add_done_callback(self._on_saved)

    def _on_saved(self, future) -> None:
        self._saving, self._frames = False, None
        response = future.result()
        if response is None or not response.success:
            self._node.get_logger().error(f"The map was not saved: {response.message if response else 'no answer'}")
            return self._on_done(None)
        self._node.get_logger().info(f"Map saved: {', '.join(response.files)}")
        self._on_done(list(response.files))
