"""How the package's nodes start and stop: SIGINT and SIGTERM end the spin without an exception.

With rclpy's own handlers a signal shuts the context down at once, so a node can no
longer drain its subscriptions or wait until its reliable subscribers have what it
published. Here a signal only sets a flag; the node finishes its work, then exits.
"""

from __future__ import annotations

import signal
import sys
import threading
from typing import TYPE_CHECKING

import rclpy
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

if TYPE_CHECKING:
    from collections.abc import Callable, Iterable

    from rclpy.node import Node
    from rclpy.publisher import Publisher


def init(args: list[str] | None) -> threading.Event:
    """rclpy.init without its signal handlers; the returned event is set by SIGINT or SIGTERM."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda _number, _frame: stop.set())
    return stop


def spin(node: Node, stop: threading.Event, *, until: Callable[[], bool] = lambda: False) -> SingleThreadedExecutor:
    """Spin ``node`` until a stop signal or ``until()``; returns the executor for any draining."""
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while not stop.is_set() and rclpy.ok() and not until():
        executor.spin_once(timeout_sec=0.1)
    return executor


def reliable_latched(depth: int) -> QoSProfile:
    """Reliable, transient-local QoS keeping ``depth`` samples: maps at 1, sensor and event streams deeper."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def flush(publishers: Iterable[Publisher], *, timeout_s: float = 10.0) -> bool:
    """Wait until every reliable subscriber has acknowledged what was published."""
    return all(p.wait_for_all_acked(Duration(seconds=timeout_s)) for p in publishers)


def run_node(args: list[str] | None, *, executable: str, summary: str, params: dict, factory: Callable[[], Node]) -> int:
    """The ``main`` of every node of the package: ``--help``, start, spin, stop, exit status.

    The node may define ``finished()`` (end the spin by itself), ``on_stop(executor)``
    (drain or flush after the spin), ``close()`` (always, also after an error) and
    ``exit_code()``. A ConfigError or BagError while starting is one FATAL line and exit 2.
    """
    from asr_sim_bridge.bag.errors import BagError, ConfigError
    from asr_sim_bridge.node_params import help_text, wants_help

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
    except (ConfigError, BagError) as exc:
        rclpy.logging.get_logger(executable).fatal(str(exc))
        return 2
    finally:
        if node is not None:
            if hasattr(node, 'close'):
                node.close()
            node.destroy_node()
        rclpy.try_shutdown()
