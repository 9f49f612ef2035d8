"""Default names of what several nodes share: topics, services and the map clouds (each is a node parameter too)."""

from __future__ import annotations

COLOUR = 'rgb/image_raw'
COLOUR_INFO = 'rgb/camera_info'
DEPTH = 'depth_to_rgb/image_raw'
DEPTH_INFO = 'depth_to_rgb/camera_info'
CAMERA_POSE = 'camera_pose'
EPISODE_STATUS = 'episode_status'
GOAL_POSE = 'goal_pose'
PLAN = 'plan'

MAP_UPDATED = 'map_updated'
CLOUDS = ('occupancy', 'free_space', 'frontiers', 'rois', 'gaussians')  # the mapping node's PointCloud2 topics
SCORE_VIEWPOINTS = 'score_viewpoints'
SAVE_MAP = 'save_map'

DECISION_REQUEST = 'decision_request'
GRAPH = 'graph'
BEV = 'bev'
GRAPH_MARKERS = 'graph_markers'
DECISION_RECORD = 'decision_record'
EPISODE_RESULT = 'episode_result'

MAP_FRAME = 'map'
