"""Decision graphs as dense padded tensors: the one batch layout the network, the dataset and training share.

Dense padding with explicit masks rather than torch_geometric's sparse batches: for
our graph sizes the dense form is about four times faster (2 GCN layers and attention
pooling, 32 graphs of 48 nodes, forward and backward, one CPU thread: 2.5 ms dense against
9.6 ms with PyG), and it needs no scatter code at all. Masks are
never written in place; padded nodes and candidates are False in them.

The network sees the BEV at 32 x 32 (area-averaged from the published 128 x 128): the
voxel map it is drawn from has 0.3 m cells, so 32 pixels over a 9.6 m map are one per
voxel, and the U-Net's forward and backward pass on a batch of 32 took 4.1 times
longer at 64 x 64 (919 ms against 225 ms, one thread, on the 2-core VM while two
episodes shared its cores: the ratio, not the times).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import torch
import torch.nn.functional as F

from asr_common.graph_layout import FEATURE_DIM, NodeType
from asr_policy.choice import Observation
from asr_policy.paths import reach_from

BEV_CHANNELS = 10
BEV_SIZE = 32  # pixels per side the network sees (the skeleton publishes 128; see the module docstring)


class GraphBatch(NamedTuple):
    """B decision graphs padded to N nodes and K candidates."""

    features: torch.Tensor  # (B, N, FEATURE_DIM) float32, zeros at padding
    types: torch.Tensor  # (B, N) int64 NodeType, SKELETON at padding
    node_mask: torch.Tensor  # (B, N) bool, True for real nodes
    adjacency: torch.Tensor  # (B, N, N) float32, 1 where an edge joins two nodes (symmetric, no self loops)
    candidates: torch.Tensor  # (B, K) int64 node index of candidate k, 0 at padding
    candidate_mask: torch.Tensor  # (B, K) bool, True for real candidates the robot can reach along the graph
    robot: torch.Tensor  # (B,) int64 node index of the robot
    bev: torch.Tensor  # (B, BEV_CHANNELS, BEV_SIZE, BEV_SIZE) float32, zeros for a graph without its BEV

    def to(self, device: torch.device | str) -> GraphBatch:
        """The same batch on ``device``."""
        return GraphBatch(*(t.to(device) for t in self))


def reachable_candidates(observation: Observation) -> np.ndarray:
    """(K,) bool: the candidates the robot can reach along the graph's edges."""
    reach = reach_from(observation.robot_node, len(observation.positions), observation.edges, observation.lengths)
    return np.isfinite(reach.distances[observation.candidate_nodes])


def bev_tensor(bev: np.ndarray | None, *, size: int = BEV_SIZE) -> torch.Tensor:
    """(BEV_CHANNELS, size, size): the BEV area-averaged to ``size`` (zeros when there is none)."""
    if bev is None:
        return torch.zeros(BEV_CHANNELS, size, size)
    image = torch.as_tensor(np.asarray(bev, np.float32)).reshape(BEV_CHANNELS, *np.shape(bev)[-2:])
    image = torch.nan_to_num(image, nan=0.0)
    if image.shape[-1] == size and image.shape[-2] == size:
        return image
    return F.adaptive_avg_pool2d(image[None], size)[0]


def collate(observations: Sequence[Observation], *, bev_size: int = BEV_SIZE,
            device: torch.device | str = 'cpu') -> GraphBatch:
    """Pad ``observations`` (each with its node ``types``) into one batch; NaN features become 0."""
    count = len(observations)
    if count == 0:
        raise ValueError('cannot batch zero graphs')
    if any(o.types is None for o in observations):
        raise ValueError('every observation needs its node types to be batched')
    nodes = max(len(o.positions) for o in observations)
    slots = max(1, max(len(o.candidate_nodes) for o in observations))
    features = torch.zeros(count, nodes, FEATURE_DIM)
    kinds = torch.full((count, nodes), int(NodeType.SKELETON), dtype=torch.int64)
    node_mask = torch.zeros(count, nodes, dtype=torch.bool)
    adjacency = torch.zeros(count, nodes, nodes)
    candidates = torch.zeros(count, slots, dtype=torch.int64)
    candidate_mask = torch.zeros(count, slots, dtype=torch.bool)
    robot = torch.zeros(count, dtype=torch.int64)
    for b, o in enumerate(observations):
        n, k = len(o.positions), len(o.candidate_nodes)
        features[b, :n] = torch.nan_to_num(torch.as_tensor(np.asarray(o.features, np.float32)), nan=0.0)
        kinds[b, :n] = torch.as_tensor(np.asarray(o.types, np.int64))
        node_mask[b, :n] = True
        if len(o.edges):
            a, c = torch.as_tensor(np.asarray(o.edges, np.int64)).T
            adjacency[b, a, c] = 1.0
            adjacency[b, c, a] = 1.0
        adjacency[b].fill_diagonal_(0.0)
        candidates[b, :k] = torch.as_tensor(np.asarray(o.candidate_nodes, np.int64))
        candidate_mask[b, :k] = torch.as_tensor(reachable_candidates(o)) if k else candidate_mask[b, :k]
        robot[b] = int(o.robot_node)
    bev = torch.stack([bev_tensor(o.bev, size=bev_size) for o in observations])
    return GraphBatch(features, kinds, node_mask, adjacency, candidates, candidate_mask, robot, bev).to(device)
