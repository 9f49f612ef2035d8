"""A recorded bag's messages, decoded, by topic (from the bag's own definitions)."""

from __future__ import annotations

from pathlib import Path

from rosbags.highlevel import AnyReader


def decoded(bag: Path) -> dict[str, list]:
    """Every message of ``bag`` decoded, in log time order per topic."""
    with AnyReader([bag]) as reader:
        out: dict[str, list] = {}
        for connection, _, raw in reader.messages():
            out.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
        return out
