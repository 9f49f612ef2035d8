"""The trained actor as a policy (``learned``): one decision graph in, the argmax of its pointer out.

The model file (by default the shipped full model) is read once, when the policy is made
(``LearnedPolicy.load``), so that a missing, damaged or mismatched file stops the node or the run at
start-up, never at its first decision.
Each decision batches the one observation the way training did (``batch.collate``: NaN features
become 0, the BEV is area-averaged to the network's input size) and runs the actor without
gradients. A graph that came without its BEV (a partial graph, or one whose BEV timed out), or
with a BEV of another channel count, is given an all-zero BEV: that is what ``collate`` gives a
graph without one, in training as here, and the loop has already said so where it dropped the BEV.
The candidates the robot cannot reach along the graph score -inf and are never chosen; with none
reachable the choice is candidate -1, as for every other policy.

Thread counts are the process's (``asr_common.threads.limit_threads``, from the node's ``threads``
parameter or the runner's ``--threads``): torch reads them when it is first imported, here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from asr_common.errors import ConfigError
from asr_policy.choice import Choice, Observation, pick, reachable_lengths
from asr_policy.learned.batch import collate
from asr_policy.learned.model_file import Checkpoint, load_actor
from asr_policy.learned.network import Actor
from asr_policy.learned.shipped import SHIPPED_MODEL, shipped_checkpoints

DEVICES = ('cpu', 'cuda', 'auto')


def resolve_device(name: str) -> str:
    """``auto`` as cuda when torch sees a CUDA device, else cpu; ConfigError for cuda without one or another name."""
    if name not in DEVICES:
        raise ConfigError(f"Unknown device '{name}' for the learned policy; choose one of {', '.join(DEVICES)}.")
    if name == 'auto':
        return 'cuda' if torch.cuda.is_available() else 'cpu'
    if name == 'cuda' and not torch.cuda.is_available():
        raise ConfigError('The learned policy was asked to run on cuda, but torch sees no CUDA device.')
    return name


class LearnedPolicy:
    """The actor of an asr_train model file, on ``device``; ``graph_kind`` is what it was trained on."""

    name = 'learned'

    def __init__(self, actor: Actor, checkpoint: Checkpoint, *, device: torch.device | str = 'cpu') -> None:
        self.actor = actor.eval()
        self.checkpoint = checkpoint
        self.device = torch.device(device)
        self.graph_kind: str = checkpoint.graph_kind
        self.source: str = str(checkpoint.path)

    @classmethod
    def load(cls, path: str | Path, *, device: str = 'cpu') -> LearnedPolicy:
        """The policy of the model file ``path`` (empty: the shipped full model); ConfigError or CheckpointError
        with one sentence if unusable."""
        if not str(path).strip():
            path = shipped_checkpoints() / SHIPPED_MODEL
        where = resolve_device(device)
        actor, checkpoint = load_actor(Path(path), device=where)
        return cls(actor, checkpoint, device=where)

    def describe(self) -> str:
        """One line for the log: which model, trained how far, on which graphs, where it runs."""
        network = self.checkpoint.network
        return (f"model '{self.source}' (step {self.checkpoint.step}, {self.graph_kind} graphs of "
                f"{len(self.checkpoint.sources)} training episodes, width {network.width}, "
                f"BEV injection {'on' if network.bev_injection else 'off'}) on {self.device}")

    def logits(self, observation: Observation) -> np.ndarray:
        """(K,) the actor's pointer logits for the candidates of ``observation`` (masked ones very negative)."""
        if observation.types is None or len(observation.types) != len(observation.positions):
            raise ValueError('The learned policy needs one node type per node of the graph.')
        network = self.actor.config
        bev = observation.bev
        if not network.bev_injection or (bev is not None and np.shape(bev)[0] != network.bev_channels):
            bev = None  # not looked at, or unusable: the zero BEV (module docstring)
        batch = collate([observation._replace(bev=bev)], bev_size=network.bev_size, device=self.device)
        with torch.no_grad():
            logits = self.actor(batch).logits[0]
        return logits[:len(observation.candidate_nodes)].double().cpu().numpy()

    def choose(self, observation: Observation, *, rng: np.random.Generator) -> Choice:
        lengths = reachable_lengths(observation)
        reachable = np.isfinite(lengths)
        if not reachable.any():
            return Choice(-1, -1, float('nan'), np.full(len(lengths), -np.inf))
        scores = np.where(reachable, self.logits(observation), -np.inf)
        return pick(observation, scores, lengths)
