"""Subscription QoS matched to what the publishers offer, as ``ros2 bag record`` does."""

from __future__ import annotations

from typing import TYPE_CHECKING

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

if TYPE_CHECKING:
    from collections.abc import Sequence

_INFINITE = QosTime(0x7FFFFFFF, 0xFFFFFFFF)


def matched_subscription_qos(offered: Sequence[Qos], *, depth: int) -> Qos:
    """Return the QoS that receives from every offered publisher and loses as little as possible.

    Reliable only when every publisher is reliable (a reliable reader cannot match a
    best-effort writer); transient local only when every publisher is, so that latched
    maps arrive even when the recorder joins late.
    """
    if not offered:
        raise ValueError('no publisher QoS to match')
    reliable = all(q.reliability == QosReliability.RELIABLE for q in offered)
    latched = all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered)
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=depth,
        reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        durability=QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
        deadline=_INFINITE,
        lifespan=_INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_INFINITE,
        avoid_ros_namespace_conventions=False,
    )

