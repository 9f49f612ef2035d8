"""/tf and /tf_static into a TransformBuffer, as tf2_ros's TransformListener fills its buffer.

The subscriptions use tf2_ros's QoS: /tf reliable and volatile (depth 100), /tf_static reliable
and transient local (depth 100), so a late node still gets the static transforms a
StaticTransformBroadcaster latched. A transform with an empty or equal frame name, a non-finite
value or a degenerate quaternion is dropped with its reason; the others of its message are kept.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage

from asr_common.geometry import rotation_from_quaternion
from asr_common.ros_convert import stamp_ns
from asr_common.tf_buffer import Transform, TransformBuffer

if TYPE_CHECKING:
    from geometry_msgs.msg import TransformStamped
    from rclpy.node import Node

TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
TF_STATIC_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)


def transform_of(msg: TransformStamped) -> Transform:
    """The transform of one TransformStamped; ValueError when it is no rigid transform."""
    t, q = msg.transform.translation, msg.transform.rotation
    translation = np.array([t.x, t.y, t.z])
    if not np.all(np.isfinite(translation)):
        raise ValueError('its translation is not finite')
    return Transform(rotation_from_quaternion(np.array([q.x, q.y, q.z, q.w])), translation)


class TfListener:
    """Keeps ``buffer`` filled from ``tf_topic`` and ``tf_static_topic`` on ``node``."""

    def __init__(self, node: Node, *, buffer: TransformBuffer | None = None, tf_topic: str = '/tf',
                 tf_static_topic: str = '/tf_static') -> None:
        self.buffer = buffer if buffer is not None else TransformBuffer()
        self._logger = node.get_logger()
        node.create_subscription(TFMessage, tf_topic, lambda m: self._on_message(m, static=False), TF_QOS)
        node.create_subscription(TFMessage, tf_static_topic, lambda m: self._on_message(m, static=True),
                                 TF_STATIC_QOS)

    def _on_message(self, message: TFMessage, *, static: bool) -> None:
        for msg in message.transforms:
            parent, child = msg.header.frame_id.lstrip('/'), msg.child_frame_id.lstrip('/')
            try:
                self.buffer.set_transform(parent=parent, child=child, stamp=stamp_ns(msg.header),
                                          transform=transform_of(msg), static=static)
            except ValueError as exc:
                self._logger.error(f"Dropped the transform '{parent[:80]}' -> '{child[:80]}': {exc}",
                                   throttle_duration_sec=5.0)  # a broken broadcaster repeats it at its rate
