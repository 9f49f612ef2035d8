"""Model files: the training state asr_train resumes from, and the actor-only policy file that is shipped.

Both are one ``torch.save`` dict read with ``weights_only=True``. A training state
(``model.pt``, ``checkpoint_<step>.pt``) holds the actor, both critics, both optimisers and the
RNG states; a policy file (``policy.pt``) holds only what inference needs (the actor, its
network configuration, graph kind, the MMD flag, the training episodes' scenes and, once asr_select
chose its step, the validation result and why), a sixth of the size, which is why the shipped
checkpoints are policy files. Every reader checks the format version and the feature
layout first, so a mismatched file fails at start-up with one sentence.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import NamedTuple

import torch

from asr_common.errors import DataFileError
from asr_common.graph_layout import FEATURE_DIM
from asr_policy.learned.network import Actor, NetworkConfig

FORMAT_VERSION = 1
POLICY_KEYS = ('version', 'feature_dim', 'network', 'graph_kind', 'step', 'actor')
TRAINING_KEYS = (*POLICY_KEYS, 'critic', 'target', 'actor_optimizer', 'critic_optimizer', 'rng')


class CheckpointError(DataFileError):
    """A model file is missing, damaged, of another format version or for another feature layout."""


class Checkpoint(NamedTuple):
    """What a model file says about itself."""

    path: Path
    step: int
    network: NetworkConfig
    graph_kind: str  # the dataset's graph kind: a policy must refuse graphs of another kind
    feature_dim: int
    mmd: bool  # trained with the MMD term
    resumable: bool  # a whole training state, not a policy file
    sources: tuple[str, ...] = ()  # the scene:seed of every training episode (the dataset's, validation included)
    selection: dict | None = None  # why this step was shipped: asr_select's validation episodes and rule


def write_state(path: Path, state: dict) -> None:
    """``torch.save`` through a temporary file, so that a kill leaves the old file whole."""
    partial = path.with_name(path.name + '.partial')
    torch.save(state, partial)
    os.replace(partial, path)


def policy_state(state: dict) -> dict:
    """The policy file's content of a training state (or of a policy file)."""
    return {key: state[key] for key in (*POLICY_KEYS, 'mmd', 'sources', 'selection') if key in state}


def read_checkpoint(path: Path, *, device: torch.device | str = 'cpu') -> tuple[dict, Checkpoint]:
    """The raw state and the description of a model file; CheckpointError with one sentence if unusable."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"The model file '{path}' does not exist.")
    try:
        state = torch.load(path, map_location=device, weights_only=True)
    except Exception as exc:  # torch.load's error type depends on how the file is damaged
        raise CheckpointError(f"The model file '{path}' is damaged or not a model ({type(exc).__name__}).") from None
    if not isinstance(state, dict) or any(key not in state for key in POLICY_KEYS):
        raise CheckpointError(f"The model file '{path}' is not a checkpoint of asr_train.")
    if state['version'] != FORMAT_VERSION:
        raise CheckpointError(f"The model file '{path}' has format version {state['version']}; "
                              f'this code reads version {FORMAT_VERSION}.')
    if state['feature_dim'] != FEATURE_DIM:
        raise CheckpointError(f"The model file '{path}' expects {state['feature_dim']} node features, "
                              f'not the {FEATURE_DIM} of this graph layout.')
    try:
        network = NetworkConfig(**state['network'])
    except TypeError:
        raise CheckpointError(f"The model file '{path}' has a network configuration this code does not know.") from None
    resumable = all(key in state for key in TRAINING_KEYS)
    sources = tuple(str(source) for source in state.get('sources', ()))
    selection = state.get('selection')
    return state, Checkpoint(path, int(state['step']), network, str(state['graph_kind']), int(state['feature_dim']),
                             bool(state.get('mmd', True)), resumable, sources,
                             selection if isinstance(selection, dict) else None)


def load_into(module: torch.nn.Module | torch.optim.Optimizer, weights: dict, path: Path) -> None:
    """``load_state_dict``, with a mismatch as CheckpointError."""
    try:
        module.load_state_dict(weights)
    except (RuntimeError, KeyError, ValueError) as exc:
        raise CheckpointError(f"The model file '{path}' does not fit its own network configuration "
                              f'({str(exc).splitlines()[0]}).') from None


def load_actor(path: Path, *, device: torch.device | str = 'cpu') -> tuple[Actor, Checkpoint]:
    """The trained actor of a model file, in eval mode, and the file's description (its graph kind included)."""
    state, checkpoint = read_checkpoint(path, device=device)
    actor = Actor(checkpoint.network, device=device)
    load_into(actor, state['actor'], checkpoint.path)
    return actor.eval(), checkpoint
