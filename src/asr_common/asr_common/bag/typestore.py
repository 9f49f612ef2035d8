"""A rosbags type store that knows Jazzy's types plus every installed .msg file.

Bags embed the definitions of what they hold, so readers (rosbags' AnyReader,
Foxglove, ``ros2 bag``) need none of this workspace to decode asr_msgs.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype

from asr_common.bag.topics import canonical_msgtype
from asr_common.errors import ConfigError

if TYPE_CHECKING:
    from collections.abc import Iterable, Sequence

    from rosbags.typesys.store import Typestore


def ament_prefixes() -> list[Path]:
    """Install prefixes of the ament index, as ``ros2 run`` would search them."""
    return [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]


def find_msg_file(msgtype: str, prefixes: Sequence[Path]) -> Path | None:
    """Locate ``share/<pkg>/msg/<Type>.msg`` of an installed package."""
    package, _, name = msgtype.split('/')
    for prefix in prefixes:
        candidate = prefix / 'share' / package / 'msg' / f'{name}.msg'
        if candidate.is_file():
            return candidate
    return None


def _referenced_types(fields: list) -> Iterable[str]:
    for _, (nodetype, detail) in fields:
        if nodetype in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            nodetype, detail = detail[0]
        if nodetype == Nodetype.NAME:
            yield detail


def build_typestore(msgtypes: Iterable[str], *, prefixes: Sequence[Path] | None = None) -> Typestore:
    """Return Jazzy's type store extended by the installed definitions of ``msgtypes``.

    Raises ConfigError naming the first type whose definition cannot be found.
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    search = list(prefixes) if prefixes is not None else ament_prefixes()
    pending = [canonical_msgtype(t) for t in msgtypes]
    while pending:
        msgtype = pending.pop()
        if msgtype in store.fielddefs:
            continue
        path = find_msg_file(msgtype, search)
        if path is None:
            raise ConfigError(
                f"Message type '{msgtype}' is not installed: no definition "
                f"share/{msgtype.split('/')[0]}/msg/{msgtype.split('/')[2]}.msg under AMENT_PREFIX_PATH."
            )
        types = get_types_from_msg(path.read_text(encoding='utf-8'), msgtype)
        store.register(types)
        pending.extend(t for t in _referenced_types(types[msgtype][1]) if t not in store.fielddefs)
    return store


def definition_mismatch(msgtype: str, recorded: str, *, prefixes: Sequence[Path] | None = None) -> str:
    """The first type in a bag's recorded ``.msg`` definition of ``msgtype`` (its nested types included) whose
    fields differ from the installed definition; '' when they agree or the bag recorded none.

    A player sends the recorded bytes as they are, so such a topic would be misread by every subscriber.
    """
    if not recorded.strip():
        return ''
    try:
        types = get_types_from_msg(recorded, canonical_msgtype(msgtype))
    except Exception:  # noqa: BLE001 - rosbags raises its own parser errors: unreadable is not comparable
        return ''
    installed = build_typestore([msgtype], prefixes=prefixes).fielddefs
    return next((name for name, (_, fields) in types.items() if name in installed and installed[name][1] != fields),
                '')
