"""``asr_bag_export``'s core: a bag's messages as files a person or another tool opens.

Images become PNGs or one MP4 per topic (depth colour-mapped), Gaussians clouds 3DGS PLYs
(other clouds PLYs of their float fields), graphs and paths JSON per message, every other type
one CSV per topic (nested fields dotted, arrays as JSON text). No rclpy: messages are decoded
from the bag's own definitions.
"""

from __future__ import annotations

import csv
import dataclasses
import json
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from asr_common.bag.export_images import ImageWriter
from asr_common.bag.playback import TopicFilter, select_topics
from asr_common.bag.reading import open_bag
from asr_common.errors import BagError
from asr_common.images import ImageError
from asr_common.splat_ply import write_point_ply, write_splat_ply

if TYPE_CHECKING:
    from collections.abc import Callable

FLOAT32 = 7  # sensor_msgs/PointField datatype
GAUSSIAN_FIELDS = ('x', 'y', 'z', 'opacity', 'r', 'g', 'b', 'scale_u', 'scale_v', 'qw', 'qx', 'qy', 'qz')
JSON_TYPES = {'asr_msgs/msg/TopoGraph', 'nav_msgs/msg/Path', 'visualization_msgs/msg/MarkerArray',
              'asr_msgs/msg/BevImage'}


class ImageFormat(Enum):
    """How image topics are written."""

    PNG = 'png'
    MP4 = 'mp4'


class ExportOptions(NamedTuple):
    """What to export and how."""

    output: Path
    topics: tuple[str, ...] = ()
    every: int = 1
    images: ImageFormat = ImageFormat.PNG
    fps: float | None = None  # MP4 frame rate; default each topic's recorded mean rate
    depth_max_m: float = 5.0


class ExportSummary(NamedTuple):
    """Per topic, how many messages became files or rows (and as what), and why any were skipped."""

    written: dict[str, int]
    formats: dict[str, str]
    skipped: dict[str, str]


def topic_path(output: Path, topic: str) -> Path:
    """``/rgb/image_raw`` -> ``OUTPUT/rgb/image_raw``."""
    return output.joinpath(*topic.strip('/').split('/'))


def check_output(output: Path) -> None:
    """Raise BagError unless ``output`` is a new or empty folder that can be written."""
    if output.exists() and (not output.is_dir() or any(output.iterdir())):
        raise BagError(f"Output '{output}' exists and is not an empty folder; choose another --output.")
    try:
        output.mkdir(parents=True, exist_ok=True)
        (output / '.write-test').touch()
        (output / '.write-test').unlink()
    except OSError as exc:
        raise BagError(f"Cannot write to '{output}': {exc.strerror}.") from None


def message_fields(message: object) -> list[str]:
    """A decoded message's field names, less rosbags' type name and the constants (ROS field names are lower case)."""
    return [f.name for f in dataclasses.fields(message) if not f.name.startswith('__') and not f.name.isupper()]


def plain(value: object) -> object:
    """A decoded message as JSON-ready dicts, lists and numbers."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if dataclasses.is_dataclass(value):
        return {name: plain(getattr(value, name)) for name in message_fields(value)}
    return value


def flatten(value: object, prefix: str = '') -> dict[str, object]:
    """Nested message fields as one row: ``header.stamp.sec``; lists and arrays as JSON text."""
    if dataclasses.is_dataclass(value):  # a message: its fields, not its constants (class variables)
        row: dict[str, object] = {}
        for name in message_fields(value):
            row.update(flatten(getattr(value, name), f'{prefix}{name}.'))
        return row
    if isinstance(value, (np.ndarray, list, tuple)):
        return {prefix[:-1]: json.dumps(plain(value))}
    return {prefix[:-1]: value}


def cloud_columns(cloud) -> dict[str, np.ndarray]:
    """The single float32 fields of a PointCloud2 as columns, by name."""
    count = cloud.width * cloud.height
    rows = np.frombuffer(bytes(cloud.data), dtype=np.uint8).reshape(count, cloud.point_step)
    return {f.name: rows[:, f.offset:f.offset + 4].copy().view('<f4')[:, 0]
            for f in cloud.fields if f.datatype == FLOAT32 and f.count == 1}


def write_cloud(cloud, path: Path) -> str:
    """A Gaussians cloud as a 3DGS PLY, any other cloud as a PLY of its float32 fields; returns which."""
    c = cloud_columns(cloud)
    path.parent.mkdir(parents=True, exist_ok=True)
    if all(name in c for name in GAUSSIAN_FIELDS):
        write_splat_ply(path, means=np.stack([c['x'], c['y'], c['z']], 1),
                        quaternions=np.stack([c['qw'], c['qx'], c['qy'], c['qz']], 1),
                        scales=np.stack([c['scale_u'], c['scale_v']], 1),
                        colours=np.stack([c['r'], c['g'], c['b']], 1), opacities=c['opacity'])
        return '3DGS PLY'
    write_point_ply(path, c)
    return 'point PLY'



class _TopicExport:
    """Writes one topic's messages."""

    def __init__(self, options: ExportOptions, topic: str, msgtype: str, rate_hz: float) -> None:
        self.folder = topic_path(options.output, topic)
        self.msgtype = msgtype
        self.count = 0
        self.kinds: set[str] = set()
        self._rows: list[dict[str, object]] = []
        self._images = ImageWriter(self.folder, video=options.images is ImageFormat.MP4,
                                   fps=options.fps or max(rate_hz, 1.0), depth_max_m=options.depth_max_m)

    def write(self, stamp_ns: int, message) -> None:
        name = f'{self.count:06d}_{stamp_ns}'
        if self.msgtype == 'sensor_msgs/msg/Image':
            self._images.write(message, name)
            self.kinds.add('MP4' if self._images.video else 'PNG')
        elif self.msgtype == 'sensor_msgs/msg/PointCloud2':
            self.kinds.add(write_cloud(message, self.folder / f'{name}.ply'))
        elif self.msgtype in JSON_TYPES:
            self.folder.mkdir(parents=True, exist_ok=True)
            (self.folder / f'{name}.json').write_text(json.dumps(plain(message)))
            self.kinds.add('JSON')
        else:
            self._rows.append({'log_time_ns': stamp_ns, **flatten(message)})
            self.kinds.add('CSV')
        self.count += 1

    def close(self) -> None:
        self._images.close()
        if self._rows:
            self.folder.parent.mkdir(parents=True, exist_ok=True)
            with self.folder.with_suffix('.csv').open('w', newline='') as stream:
                writer = csv.DictWriter(stream, fieldnames=list(self._rows[0]))
                writer.writeheader()
                writer.writerows(self._rows)


def export_bag(bag: Path, options: ExportOptions, *, on_message: Callable[[], None] = lambda: None) -> ExportSummary:
    """Export the selected topics of ``bag`` (every ``options.every``-th message of each) under ``options.output``."""
    if options.every < 1:
        raise BagError(f'--every must be at least 1, not {options.every}.')
    with open_bag(bag) as reader:
        by_topic = {c.topic: c for c in reader.connections}
        chosen = select_topics(sorted(by_topic), TopicFilter(topics=options.topics))
        check_output(options.output)
        span_s = max((reader.end_time - reader.start_time) / 1e9, 1e-9)
        exports = {t: _TopicExport(options, t, by_topic[t].msgtype, max(by_topic[t].msgcount - 1, 0) / span_s)
                   for t in chosen}
        seen = dict.fromkeys(chosen, 0)
        skipped: dict[str, str] = {}
        for connection, stamp, raw in reader.messages(connections=[by_topic[t] for t in chosen]):
            on_message()
            topic = connection.topic
            seen[topic] += 1
            if topic in skipped or (seen[topic] - 1) % options.every:
                continue
            try:
                exports[topic].write(stamp, reader.deserialize(raw, connection.msgtype))
            except (BagError, ImageError) as exc:
                skipped[topic] = str(exc)
        for export in exports.values():
            export.close()
    kept = {t: e for t, e in exports.items() if t not in skipped}
    formats = {t: ', '.join(sorted(e.kinds)) for t, e in kept.items()}
    return ExportSummary({t: e.count for t, e in kept.items()}, formats, skipped)
