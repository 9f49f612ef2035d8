"""Node features (paper IV.A.3): a 10-D vector per node, every entry in [0, 1] whatever the scene's size.

[x, y, z, dx, dy, dz, visited, frontiers, confidence, opacity]:

- position relative to the known map's bounding box (0 at its low corner, 1 at its
  high one): a large house and a small flat span the same range;
- direction, the camera's viewing direction for candidates and the robot's heading for
  the robot node, mapped from [-1, 1] to [0, 1]; 0.5 (no direction) for skeleton nodes;
- visited: 1 within ``visit_radius`` of a position the robot has been at;
- visible frontier voxels over the most any candidate of this step sees;
- rendered confidence and opacity sums over the pixel count (the share of the image);
  zeros for nodes that are not candidates.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from asr_common.graph_layout import FEATURE_DIM, NodeType


class CandidateScores(NamedTuple):
    """What the mapping node's scoring service said of the candidates, in their order."""

    visible_frontiers: np.ndarray
    confidence_sum: np.ndarray
    opacity_sum: np.ndarray
    pixels: int  # pixels of the scoring image
    unexplored_share: np.ndarray | None = None  # ActiveGS's exploration term, per candidate
    exploitation: np.ndarray | None = None  # ActiveGS's exploitation term, per candidate
    information_gain: np.ndarray | None = None  # FisherRF's, per candidate, when the scoring was asked for it


def node_features(positions: np.ndarray, types: np.ndarray, directions: np.ndarray, *,
                  bounds: tuple[np.ndarray, np.ndarray],
                  trajectory: np.ndarray, scores: CandidateScores, visit_radius: float = 0.5) -> np.ndarray:
    """(N, 10) features; ``directions`` are unit vectors (zero for skeleton nodes), scores per viewpoint node."""
    low, high = bounds
    span = np.maximum(high - low, 1e-9)
    features = np.zeros((len(positions), FEATURE_DIM))
    features[:, 0:3] = np.clip((positions - low) / span, 0.0, 1.0)
    features[:, 3:6] = (np.clip(directions, -1.0, 1.0) + 1.0) / 2.0
    if len(trajectory) and len(positions):
        nearest = np.min(np.linalg.norm(positions[:, None, :] - trajectory[None, :, :], axis=2), axis=1)
        features[:, 6] = nearest <= visit_radius
    viewpoints = np.flatnonzero(types == NodeType.VIEWPOINT)
    if len(viewpoints):
        frontiers = np.asarray(scores.visible_frontiers, dtype=float)
        features[viewpoints, 7] = frontiers / frontiers.max() if frontiers.max() > 0 else 0.0
        features[viewpoints, 8] = np.clip(np.asarray(scores.confidence_sum) / scores.pixels, 0.0, 1.0)
        features[viewpoints, 9] = np.clip(np.asarray(scores.opacity_sum) / scores.pixels, 0.0, 1.0)
    return features
