"""The layout of a TopoGraph's nodes: the 10-D feature vector and the node types, as the skeleton writes them
and the policy reads them (paper IV.A.3). asr_msgs/TopoGraph carries FEATURE_DIM and NODE_* with the same values."""

from __future__ import annotations

from enum import IntEnum

FEATURES = ('x', 'y', 'z', 'dx', 'dy', 'dz', 'visited', 'frontiers', 'confidence', 'opacity')
FEATURE_DIM = len(FEATURES)
Feature = IntEnum('Feature', {name.upper(): index for index, name in enumerate(FEATURES)})
Feature.__doc__ = 'Column of each feature in a node feature row.'


class NodeType(IntEnum):
    """A node's kind (TopoGraph's NODE_* constants)."""

    SKELETON = 0
    VIEWPOINT = 1
    ROBOT = 2
