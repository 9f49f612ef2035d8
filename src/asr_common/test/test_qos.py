"""QoS matching: the recorder must hear every publisher and keep latched maps."""

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from asr_common.bag.qos import matched_subscription_qos

T = QosTime(0, 0)


def offered(reliability: QosReliability, durability: QosDurability) -> Qos:
    return Qos(QosHistory.KEEP_LAST, 1, reliability, durability, T, T, QosLiveliness.AUTOMATIC, T, False)


def test_all_reliable_latched_publishers_give_a_reliable_latched_subscription() -> None:
    qos = matched_subscription_qos([offered(QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL)] * 2, depth=5)
    assert (qos.reliability, qos.durability, qos.depth) == (QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, 5)


def test_one_best_effort_or_volatile_publisher_relaxes_the_subscription() -> None:
    mixed = [
        offered(QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL),
        offered(QosReliability.BEST_EFFORT, QosDurability.VOLATILE),
    ]
    qos = matched_subscription_qos(mixed, depth=5)
    assert (qos.reliability, qos.durability) == (QosReliability.BEST_EFFORT, QosDurability.VOLATILE)
