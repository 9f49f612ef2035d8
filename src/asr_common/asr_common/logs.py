"""Log lines that a core hands its node to write: the core decides what to say, the node says it (no rclpy)."""

from __future__ import annotations

from enum import Enum
from typing import NamedTuple


class Severity(Enum):
    INFO = 'info'
    WARNING = 'warning'
    ERROR = 'error'


class LogLine(NamedTuple):
    severity: Severity
    text: str


def info(text: str) -> LogLine:
    return LogLine(Severity.INFO, text)


def warning(text: str) -> LogLine:
    return LogLine(Severity.WARNING, text)


def error(text: str) -> LogLine:
    return LogLine(Severity.ERROR, text)
