"""The paper's BEV-augmented graph network (IV.B-IV.C) over the dense padded ``GraphBatch``.

- Graph encoder (eqs. 9-14): node features and a node-type embedding projected to d; ``gcn_layers`` GCN layers on
  D^-1/2 (A + I) D^-1/2 in parallel with one SGFormer linear global attention layer, the two mixed per node and
  channel by a learned sigmoid gate (the paper's addition to SGFormer's fixed weight), residuals and LayerNorm;
  attention pooling over the real nodes gives the graph embedding h_g.
- BEV injection (eq. 15, ``bev_net``): nodes cross-attend to the U-Net's BEV tokens; ``after`` = ``before`` without it.
- Actor (eq. 16): an ARiADNE pointer, 10 tanh(q k / sqrt(d)), q from [robot, h_g], k from the candidates' ``after``.
- Critic: twin Q heads per candidate on [candidate's before and after (H_t and H_CA, IV.C.1), robot, h_g]; V on
  [robot, h_g] (IQL's V is a function of the state alone, so it is its own head rather than pooled Qs).

Padding never reaches a real node: adjacency, attention keys and pooling are masked per graph, so a graph gives the
same outputs alone or padded into a larger batch. Masked logits are MASKED_LOGIT, not -inf, so that log-softmax of
a graph without any reachable candidate stays finite.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
from torch import nn

from asr_common.graph_layout import FEATURE_DIM, NodeType
from asr_policy.learned.batch import BEV_SIZE, GraphBatch
from asr_policy.learned.bev_net import BevInjection

MASKED_LOGIT = -1e8
POINTER_CLIP = 10.0  # ARiADNE's logit range: 10 tanh(.)
TYPE_WIDTH = 8  # size of the learned node-type embedding
NORM_EPSILON = 1e-12


class NetworkConfig(NamedTuple):
    """Sizes of the network; ``bev_injection`` False is the paper's "no BEV injection" ablation."""

    width: int = 64  # embedding size d
    gcn_layers: int = 2
    heads: int = 4  # cross-attention and BEV bottleneck self-attention heads
    bev_channels: int = 10
    bev_size: int = BEV_SIZE
    bev_injection: bool = True  # False: no U-Net at all, after == before


class Embeddings(NamedTuple):
    """Node embeddings before (H_t) and after (H_CA) the BEV cross-attention, and the pooled graph (h_g)."""

    before: torch.Tensor  # (B, N, d)
    after: torch.Tensor  # (B, N, d), equal to before when bev_injection is False
    graph: torch.Tensor  # (B, d) attention-pooled over the real nodes


class ActorOutput(NamedTuple):
    logits: torch.Tensor  # (B, K), MASKED_LOGIT where candidate_mask is False
    embeddings: Embeddings


class CriticOutput(NamedTuple):
    q1: torch.Tensor  # (B, K), 0 where candidate_mask is False
    q2: torch.Tensor  # (B, K)
    v: torch.Tensor  # (B,)
    embeddings: Embeddings


def parameter_count(module: nn.Module) -> int:
    """Number of trainable parameters of ``module``."""
    return sum(p.numel() for p in module.parameters() if p.requires_grad)


def normalised_adjacency(adjacency: torch.Tensor, node_mask: torch.Tensor) -> torch.Tensor:
    """(B, N, N) D^-1/2 (A + I) D^-1/2 over the real nodes only: padded rows and columns are 0."""
    real = node_mask.to(adjacency.dtype)
    eye = torch.eye(adjacency.shape[-1], dtype=adjacency.dtype, device=adjacency.device)
    looped = (adjacency + eye) * real[:, :, None] * real[:, None, :]
    degree = looped.sum(-1)
    scale = torch.where(degree > 0, degree.clamp_min(1.0).rsqrt(), torch.zeros_like(degree))
    return scale[:, :, None] * looped * scale[:, None, :]


def check_batch(batch: GraphBatch, config: NetworkConfig) -> None:
    """Raise ValueError when the batch's shapes do not fit each other or the network."""
    count, nodes = batch.node_mask.shape
    if batch.features.shape != (count, nodes, FEATURE_DIM):
        raise ValueError(f'features must be (B, N, {FEATURE_DIM}) = {(count, nodes, FEATURE_DIM)}, '
                         f'got {tuple(batch.features.shape)}')
    if batch.types.shape != (count, nodes) or batch.adjacency.shape != (count, nodes, nodes):
        raise ValueError('types must be (B, N) and adjacency (B, N, N) for the node mask\'s B and N')
    if batch.candidates.shape != batch.candidate_mask.shape or batch.candidates.shape[0] != count:
        raise ValueError('candidates and candidate_mask must both be (B, K) for the node mask\'s B')
    if batch.robot.shape != (count,):
        raise ValueError(f'robot must be (B,) = ({count},), got {tuple(batch.robot.shape)}')
    side = config.bev_size
    if config.bev_injection and batch.bev.shape != (count, config.bev_channels, side, side):
        raise ValueError(f'the BEV must be {(count, config.bev_channels, side, side)} for this network, '
                         f'got {tuple(batch.bev.shape)}')


def gather_nodes(nodes: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """(B, N, d) embeddings and (B, K) node indices -> (B, K, d) the indexed nodes' embeddings."""
    return torch.gather(nodes, 1, index[:, :, None].expand(-1, -1, nodes.shape[-1]))


class LinearGlobalAttention(nn.Module):
    """SGFormer's linear attention, one head, with Q and K normalised per graph over its real nodes."""

    def __init__(self, width: int) -> None:
        super().__init__()
        self.query = nn.Linear(width, width)
        self.key = nn.Linear(width, width)
        self.value = nn.Linear(width, width)

    def forward(self, nodes: torch.Tensor, node_mask: torch.Tensor) -> torch.Tensor:
        """(B, N, d) -> (B, N, d): (Q~ (K~^T V) + N V) / (Q~ (K~^T 1) + N), padded keys and values left out."""
        real = node_mask.to(nodes.dtype)[:, :, None]
        query, key, value = (layer(nodes) * real for layer in (self.query, self.key, self.value))
        query = query / query.flatten(1).norm(dim=1).clamp_min(NORM_EPSILON)[:, None, None]
        key = key / key.flatten(1).norm(dim=1).clamp_min(NORM_EPSILON)[:, None, None]
        count = real.sum(1)[:, :, None]  # (B, 1, 1) real nodes per graph
        numerator = query @ (key.transpose(1, 2) @ value) + count * value
        denominator = query @ key.sum(1)[:, :, None] + count
        # |q_i . sum_j k_j| <= sqrt(N) for unit Frobenius norms, so the denominator is at least N - sqrt(N) > 0.5
        # for N >= 2. A lone node's output is exactly v (both sides are (1 + q.k) times it), but 1 + q.k can be 0.
        attended = torch.where(count > 1, numerator / denominator.clamp_min(0.5), value)
        return attended * real


class GraphEncoder(nn.Module):
    """Hybrid GCN + linear global attention encoder, attention pooling and (optionally) BEV injection."""

    def __init__(self, config: NetworkConfig = NetworkConfig(), *, device: torch.device | str = 'cpu') -> None:
        super().__init__()
        if config.width <= 0 or config.gcn_layers < 1 or config.heads < 1:
            raise ValueError(f'the network needs a positive width, GCN layers and heads, got {config}')
        self.config = config
        width = config.width
        self.type_embedding = nn.Embedding(len(NodeType), TYPE_WIDTH)
        self.input = nn.Linear(FEATURE_DIM + TYPE_WIDTH, width)
        self.input_norm = nn.LayerNorm(width)
        self.gcn = nn.ModuleList([nn.Linear(width, width) for _ in range(config.gcn_layers)])
        self.gcn_norms = nn.ModuleList([nn.LayerNorm(width) for _ in range(config.gcn_layers)])
        self.attention = LinearGlobalAttention(width)
        self.attention_norm = nn.LayerNorm(width)
        self.gate = nn.Linear(2 * width, width)
        self.feed_forward = nn.Sequential(nn.Linear(width, 2 * width), nn.SiLU(), nn.Linear(2 * width, width))
        self.output_norm = nn.LayerNorm(width)
        self.pool_score = nn.Sequential(nn.Linear(width, width), nn.Tanh(), nn.Linear(width, 1))
        self.injection = (BevInjection(channels=config.bev_channels, size=config.bev_size, width=width,
                                       heads=config.heads) if config.bev_injection else None)
        self.to(device)

    def _encode(self, batch: GraphBatch) -> torch.Tensor:
        """(B, N, d) H_t: eqs. 9-13, zero at padded nodes."""
        real = batch.node_mask.to(batch.features.dtype)[:, :, None]
        inputs = torch.cat([batch.features, self.type_embedding(batch.types)], -1)
        start = self.input_norm(self.input(inputs)) * real
        propagate = normalised_adjacency(batch.adjacency, batch.node_mask)
        local = start
        for layer, norm in zip(self.gcn, self.gcn_norms):
            local = norm(local + torch.relu(propagate @ layer(local))) * real
        glob = self.attention_norm(start + self.attention(start, batch.node_mask)) * real
        gate = torch.sigmoid(self.gate(torch.cat([glob, local], -1)))
        fused = (1 - gate) * glob + gate * local
        return self.output_norm(fused + self.feed_forward(fused)) * real

    def _pool(self, nodes: torch.Tensor, node_mask: torch.Tensor) -> torch.Tensor:
        """(B, d) h_g: softmax-weighted sum of the real nodes' embeddings (eq. 14)."""
        scores = self.pool_score(nodes).squeeze(-1).masked_fill(~node_mask, MASKED_LOGIT)
        return (torch.softmax(scores, -1)[:, :, None] * nodes).sum(1)

    def forward(self, batch: GraphBatch) -> Embeddings:
        check_batch(batch, self.config)
        before = self._encode(batch)
        graph = self._pool(before, batch.node_mask)
        if self.injection is None:
            return Embeddings(before, before, graph)
        real = batch.node_mask.to(before.dtype)[:, :, None]
        return Embeddings(before, self.injection(before, batch.bev) * real, graph)


def _robot(embeddings: Embeddings, batch: GraphBatch) -> torch.Tensor:
    """(B, d) the robot node's BEV-enhanced embedding."""
    return gather_nodes(embeddings.after, batch.robot[:, None])[:, 0]


def _head(inputs: int, width: int) -> nn.Sequential:
    """A two-layer MLP to one value."""
    return nn.Sequential(nn.Linear(inputs, width), nn.SiLU(), nn.Linear(width, 1))


class Actor(nn.Module):
    """Its own graph encoder and an ARiADNE-style single-head pointer over the candidates."""

    def __init__(self, config: NetworkConfig = NetworkConfig(), *, device: torch.device | str = 'cpu') -> None:
        super().__init__()
        self.config = config
        self.encoder = GraphEncoder(config)
        self.query = nn.Linear(2 * config.width, config.width)
        self.key = nn.Linear(config.width, config.width)
        self.to(device)

    def forward(self, batch: GraphBatch) -> ActorOutput:
        embeddings = self.encoder(batch)
        query = self.query(torch.cat([_robot(embeddings, batch), embeddings.graph], -1))  # (B, d)
        keys = self.key(gather_nodes(embeddings.after, batch.candidates))  # (B, K, d)
        scores = (keys @ query[:, :, None]).squeeze(-1) / math.sqrt(self.config.width)
        logits = (POINTER_CLIP * torch.tanh(scores)).masked_fill(~batch.candidate_mask, MASKED_LOGIT)
        return ActorOutput(logits, embeddings)


class Critic(nn.Module):
    """Its own graph encoder, twin Q heads over the candidates and a V head on the robot and pooled graph."""

    def __init__(self, config: NetworkConfig = NetworkConfig(), *, device: torch.device | str = 'cpu') -> None:
        super().__init__()
        self.config = config
        width = config.width
        self.encoder = GraphEncoder(config)
        self.q1 = _head(4 * width, width)
        self.q2 = _head(4 * width, width)
        self.v = _head(2 * width, width)
        self.to(device)

    def forward(self, batch: GraphBatch) -> CriticOutput:
        embeddings = self.encoder(batch)
        state = torch.cat([_robot(embeddings, batch), embeddings.graph], -1)  # (B, 2d)
        count = batch.candidates.shape[1]
        candidate = torch.cat([gather_nodes(embeddings.before, batch.candidates),
                               gather_nodes(embeddings.after, batch.candidates)], -1)  # (B, K, 2d)
        pairs = torch.cat([candidate, state[:, None, :].expand(-1, count, -1)], -1)
        q1, q2 = (torch.where(batch.candidate_mask, head(pairs).squeeze(-1), 0.0) for head in (self.q1, self.q2))
        return CriticOutput(q1, q2, self.v(state).squeeze(-1), embeddings)
