"""How the package's nodes start and stop: SIGINT and SIGTERM end the spin without an exception.

With rclpy's own handlers a signal shuts the context down at once, so a node can no
longer drain its subscriptions or wait until its reliable subscribers have what it
published. Here a signal only sets a flag; the node finishes its work, then exits. A
SIGTERM after that first signal (asr_launch escalates so after its --stop-timeout) prints
every thread's stack before the node goes on stopping: where a node hangs on its way out.
"""

from __future__ import annotations

import faulthandler
import signal
import sys
import threading
import time
from typing import TYPE_CHECKING

import rclpy
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

from asr_common import teardown
from asr_common.logs import LogLine, Severity

if TYPE_CHECKING:
    from collections.abc import Callable, Iterable

    from rclpy.node import Node
    from rclpy.publisher import Publisher


def init(args: list[str] | None) -> threading.Event:
    """rclpy.init without its signal handlers; the returned event is set by SIGINT or SIGTERM."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()

    def on_signal(_number, _frame) -> None:
        if not stop.is_set():  # from now on a SIGTERM dumps the stacks, also while a thread is stuck in C code
            faulthandler.register(signal.SIGTERM, file=sys.stderr, all_threads=True, chain=True)
        stop.set()

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, on_signal)
    return stop


def spin(node: Node, stop: threading.Event, *, until: Callable[[], bool] = lambda: False) -> SingleThreadedExecutor:
    """Spin ``node`` until a stop signal or ``until()``; returns the executor for any draining."""
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while not stop.is_set() and rclpy.ok() and not until():
        executor.spin_once(timeout_sec=0.1)
    return executor


def write_log(node: Node, lines: Iterable[LogLine]) -> None:
    """Write a core's log lines with the node's logger (one call site per severity, as rclpy requires)."""
    logger = node.get_logger()
    for line in lines:
        if line.severity is Severity.ERROR:
            logger.error(line.text)
        elif line.severity is Severity.WARNING:
            logger.warning(line.text)
        else:
            logger.info(line.text)


def reliable_latched(depth: int) -> QoSProfile:
    """Reliable, transient-local QoS keeping ``depth`` samples: maps at 1, sensor and event streams deeper."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


_NS = 1_000_000_000


def _to_bag_time(duration) -> QosTime:
    sec, nsec = divmod(duration.nanoseconds, _NS)
    return QosTime(min(sec, 0x7FFFFFFF), nsec)


def to_bag_qos(profile: QoSProfile) -> Qos:
    """rclpy QoS -> the rosbags QoS stored in the bag's metadata."""
    return Qos(
        history=QosHistory(int(profile.history)),
        depth=profile.depth,
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=_to_bag_time(profile.deadline),
        lifespan=_to_bag_time(profile.lifespan),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=_to_bag_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions,
    )


def to_rclpy_qos(qos: Qos) -> QoSProfile:
    """The subscription profile for a matched rosbags QoS."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=qos.depth,
        reliability=ReliabilityPolicy(qos.reliability.value),
        durability=DurabilityPolicy(qos.durability.value),
    )


# A stopping node gives up on the acknowledgements before asr_launch escalates (SIGTERM after
# its --stop-timeout of 10 s): a subscriber stopped beside it may never acknowledge, and a
# node that waited 30 s for one was killed and the launch failed.
FLUSH_TIMEOUT_S = 8.0


def flush(publishers: Iterable[Publisher], *, timeout_s: float = FLUSH_TIMEOUT_S) -> bool:
    """Wait, ``timeout_s`` in all, until every reliable subscriber has acknowledged what was published."""
    deadline = time.monotonic() + timeout_s
    return all(p.wait_for_all_acked(Duration(seconds=max(deadline - time.monotonic(), 0.0))) for p in publishers)


def run_node(args: list[str] | None, *, executable: str, summary: str, params: dict,
             factory: Callable[[], Node]) -> int:
    """The ``main`` of every node of the package: ``--help``, start, spin, stop, exit status.

    The node may define ``finished()`` (end the spin by itself), ``on_stop(executor)``
    (drain or flush after the spin), ``close()`` (always, also after an error) and
    ``exit_code()``. An AsrError (bad configuration, bag, scene) while starting is one FATAL line and exit 2.
    """
    from asr_common.errors import AsrError  # noqa: PLC0415
    from asr_common.node_params import help_text, wants_help  # noqa: PLC0415

    if wants_help(sys.argv if args is None else args):
        print(help_text(executable=executable, summary=summary, params=params))
        return 0
    stop = init(args)
    node = None
    try:
        node = factory()
        finished = getattr(node, 'finished', lambda: False)
        executor = spin(node, stop, until=finished)
        if hasattr(node, 'on_stop'):
            node.on_stop(executor)
        executor.shutdown()
        return node.exit_code() if hasattr(node, 'exit_code') else 0
    except AsrError as exc:
        rclpy.logging.get_logger(executable).fatal(str(exc))
        return 2
    finally:
        if node is not None and hasattr(node, 'close'):
            node.close()
        destroy(node)


def destroy(node: Node | None) -> None:
    """Destroy ``node`` (if any) and shut rclpy down, in this machine's teardown turn (asr_common.teardown)."""
    with teardown.turn() as had:
        if node is not None:
            if not had:
                node.get_logger().warning(f'Another process held the DDS teardown turn for '
                                          f'{teardown.TURN_WAIT_S:.0f} s; destroying the node without it')
            node.destroy_node()
        rclpy.try_shutdown()
