"""Model files for the tests: an untrained learner written by training's own checkpoint writer."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from asr_policy.learned.network import Actor, NetworkConfig
from asr_policy.learned.training import Rngs, TrainConfig, build_learner, save_checkpoint


def save_model(path: Path, *, injection: bool, graph_kind: str = 'skeleton3d', mmd: bool = True) -> Actor:
    """An untrained width-16 learner written by training's checkpoint writer; its actor, in eval mode."""
    torch.set_num_threads(1)
    config = TrainConfig(network=NetworkConfig(width=16, gcn_layers=1, heads=2, bev_injection=injection), seed=4,
                         mmd=mmd)
    learner = build_learner(config, device='cpu')
    save_checkpoint(path, learner, step=0, config=config, graph_kind=graph_kind,
                    rngs=Rngs(np.random.default_rng(0), torch.Generator().manual_seed(0)))
    return learner.actor.eval()
