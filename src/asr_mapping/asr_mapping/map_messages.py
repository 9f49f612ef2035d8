"""Between the mapping node's messages and the core: frames in, clouds, map_updated and scores out.

Message classes only, no Node: the headless runner goes through the same conversions.
"""

from __future__ import annotations

import numpy as np
from asr_msgs.msg import MapUpdated
from asr_msgs.srv import ScoreViewpoints
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from asr_mapping.clouds import FLOAT32, Cloud, MapClouds
from asr_mapping.scoring import ViewScores


def map_header(stamp: int | None, frame_id: str) -> Header:
    header = Header(frame_id=frame_id)
    header.stamp.sec, header.stamp.nanosec = divmod(stamp or 0, 1_000_000_000)
    return header


def cloud_msg(cloud: Cloud, header: Header) -> PointCloud2:
    fields = [PointField(name=n, offset=o, datatype=FLOAT32, count=1) for n, o in cloud.fields]
    return PointCloud2(header=header, height=1, width=cloud.count, fields=fields, is_bigendian=False,
                       point_step=cloud.point_step, row_step=cloud.point_step * cloud.count, data=cloud.data,
                       is_dense=True)


def map_messages(maps: MapClouds, *, header: Header, frames: int, dropped: int, seconds: float,
                 with_gaussians: bool) -> tuple[dict[str, PointCloud2], MapUpdated]:
    """The clouds to publish for one update (the Gaussians only ``with_gaussians``) and its map_updated."""
    clouds = {name: cloud_msg(cloud, header) for name, cloud in maps.clouds.items()
              if name != 'gaussians' or with_gaussians}
    updated = MapUpdated(header=header, frames_integrated=frames, frames_dropped=dropped,
                         num_gaussians=maps.num_gaussians, num_occupied=maps.num_occupied, num_free=maps.num_free,
                         num_frontiers=maps.num_frontiers, num_rois=maps.num_rois, update_time=seconds)
    return clouds, updated


def fill_scores(response: ScoreViewpoints.Response, scores: ViewScores, *, pixels: int,
                seconds: float) -> ScoreViewpoints.Response:
    """A successful score_viewpoints answer."""
    response.visible_frontiers = scores.visible_frontiers.astype(np.uint32).tolist()
    response.unexplored_share = scores.unexplored_share.astype(np.float32).tolist()
    response.confidence_sum = scores.confidence_sum.astype(np.float32).tolist()
    response.opacity_sum = scores.opacity_sum.astype(np.float32).tolist()
    response.exploitation = scores.exploitation.astype(np.float32).tolist()
    response.information_gain = np.asarray(scores.information_gain, np.float32).tolist()
    response.roi_ids = np.concatenate([np.zeros(0, np.uint32), *scores.roi_ids]).astype(np.uint32).tolist()
    response.roi_offsets = np.cumsum([0] + [len(ids) for ids in scores.roi_ids]).astype(np.uint32).tolist()
    response.image_pixels = pixels
    response.scoring_time = seconds
    response.success, response.message = True, f'scored {len(scores.visible_frontiers)} candidates'
    return response
