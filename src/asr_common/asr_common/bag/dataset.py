"""An episode's frames as a capture that GPU 3DGS and NeRF tools read (nerfstudio's format), with a TUM trajectory.

The frames are the mapping node's own (``asr_common.bag.frames``): rectified, so the camera is
a pinhole with the frames' K. Written under the output folder:

- ``images/STAMP.png``: colour, 8-bit RGB, named by the frame's stamp (nanoseconds, 19 digits);
- ``depth/STAMP.png``: depth in millimetres, 16-bit, 0 where invalid (nerfstudio's default
  ``depth_unit_scale_factor`` of 1e-3 reads it as metres);
- ``transforms.json``: nerfstudio's ``OPENCV`` camera without distortion, and per frame (in
  stamp order) its camera-to-world matrix in nerfstudio's camera axes (x right, y up, z back;
  OpenCV's y and z flipped), world = the bag's ``map``;
- ``trajectory.tum``: one line per frame, ``stamp tx ty tz qx qy qz qw`` (TUM RGB-D's format),
  the optical frame in ``map``, the stamp in seconds.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import NamedTuple

import numpy as np

from asr_common.bag.export import check_output
from asr_common.bag.export_images import write_png
from asr_common.bag.frames import FrameTopics, bag_frames
from asr_common.errors import BagError
from asr_common.geometry import Intrinsics, quaternion_xyzw
from asr_common.rgbd_frames import Frame, FrameError

OPENCV_TO_NERFSTUDIO = np.diag([1.0, -1.0, -1.0])  # camera axes: y down, z forward -> y up, z back
MAX_MILLIMETRES = np.iinfo(np.uint16).max


class _Written(NamedTuple):
    entry: dict[str, object]
    intrinsics: Intrinsics
    tum: str


class DatasetSummary(NamedTuple):
    """How many frames were written, and why any were dropped."""

    frames: int
    dropped: list[str]


def camera_to_world(frame: Frame) -> np.ndarray:
    """The frame's 4x4 camera-to-world matrix in nerfstudio's camera axes."""
    matrix = np.eye(4)
    matrix[:3, :3] = frame.rotation @ OPENCV_TO_NERFSTUDIO
    matrix[:3, 3] = frame.position
    return matrix


def depth_millimetres(depth: np.ndarray) -> np.ndarray:
    """Metres as 16-bit millimetres; 0 where invalid or beyond what 16 bits hold (65.5 m)."""
    millimetres = np.rint(np.where(np.isfinite(depth), depth, 0.0) * 1000.0)
    return np.where((millimetres > 0) & (millimetres <= MAX_MILLIMETRES), millimetres, 0).astype(np.uint16)


def tum_line(frame: Frame) -> str:
    """``stamp tx ty tz qx qy qz qw`` of the frame's optical frame."""
    x, y, z, w = quaternion_xyzw(frame.rotation)
    values = [*frame.position, x, y, z, w]
    return f'{frame.stamp_ns / 1e9:.9f} ' + ' '.join(f'{v:.9g}' for v in values)


def intrinsics_entry(k: Intrinsics) -> dict[str, object]:
    return {'camera_model': 'OPENCV', 'fl_x': k.fx, 'fl_y': k.fy, 'cx': k.cx, 'cy': k.cy, 'w': k.width, 'h': k.height,
            'k1': 0.0, 'k2': 0.0, 'p1': 0.0, 'p2': 0.0}


class DatasetWriter:
    """Writes frames one by one; ``close`` writes transforms.json and the trajectory."""

    def __init__(self, output: Path) -> None:
        self.output = output
        for folder in ('images', 'depth'):
            (output / folder).mkdir(parents=True, exist_ok=True)
        self._written: dict[int, _Written] = {}  # by stamp: frames may be decided out of stamp order

    def write(self, frame: Frame) -> None:
        name = f'{frame.stamp_ns:019d}.png'
        write_png(self.output / 'images' / name, np.ascontiguousarray(frame.rgb[..., ::-1]))
        write_png(self.output / 'depth' / name, depth_millimetres(frame.depth))
        entry = {'file_path': f'images/{name}', 'depth_file_path': f'depth/{name}',
                 'transform_matrix': camera_to_world(frame).tolist()}
        self._written[frame.stamp_ns] = _Written(entry, frame.intrinsics, tum_line(frame))

    def close(self) -> int:
        """Write transforms.json (one camera at the top when every frame shares it) and trajectory.tum."""
        written = [self._written[stamp] for stamp in sorted(self._written)]
        if len({w.intrinsics for w in written}) <= 1:
            top = intrinsics_entry(written[0].intrinsics) if written else {}
            frames = [w.entry for w in written]
        else:
            top = {'camera_model': 'OPENCV'}
            frames = [{**w.entry, **intrinsics_entry(w.intrinsics)} for w in written]
        (self.output / 'transforms.json').write_text(json.dumps({**top, 'frames': frames}, indent=1) + '\n')
        (self.output / 'trajectory.tum').write_text('# stamp tx ty tz qx qy qz qw: the camera optical frame in map\n'
                                                    + ''.join(f'{w.tum}\n' for w in written))
        return len(written)


def write_dataset(frames: Iterable[Frame | FrameError], output: Path, *, every: int = 1,
                  on_frame: Callable[[], None] = lambda: None) -> DatasetSummary:
    """Write every ``every``-th of ``frames`` under ``output`` (nothing at all if none is complete)."""
    writer, dropped, seen = None, [], 0
    for result in frames:
        on_frame()
        if isinstance(result, FrameError):
            dropped.append(str(result))
            continue
        if seen % every == 0:
            writer = writer or DatasetWriter(output)
            writer.write(result)
        seen += 1
    return DatasetSummary(writer.close() if writer else 0, dropped)


def export_dataset(bag: Path, output: Path, *, topics: FrameTopics = FrameTopics(), every: int = 1,
                   on_frame: Callable[[], None] = lambda: None) -> DatasetSummary:
    """The frames of ``bag`` as a dataset under ``output`` (a new or empty folder); BagError, before anything is
    written, for a bad ``every``, output or bag, and if the bag holds no complete frame."""
    if every < 1:
        raise BagError(f'--every must be at least 1, not {every}.')
    frames = bag_frames(bag, topics=topics)
    check_output(output)
    summary = write_dataset(frames, output, every=every, on_frame=on_frame)
    if not summary.frames:
        reason = f' ({summary.dropped[0]})' if summary.dropped else ''
        raise BagError(f"Bag '{bag}' holds no complete frame{reason}.")
    return summary

