"""The dataset file: a ``TransitionSet`` in one compressed npz, each observation once, with a format version.

Version 2 adds each episode's source (``scene:seed``); version 1 files are refused with their version,
since a model trained on them could not say which scenes it saw.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from asr_common.graph_layout import FEATURE_DIM
from asr_policy.choice import Observation
from asr_policy.learned.batch import BEV_CHANNELS, BEV_SIZE
from asr_policy.learned.dataset import DatasetError, Transition, TransitionSet, small_bev
from asr_policy.observation import observation

FORMAT_VERSION = 2
# The saved observation fields: (name, dtype on disk, the counts that split them per graph, row shape).
_FIELDS = (('positions', np.float64, 'node_counts', (3,)), ('features', np.float32, 'node_counts', (FEATURE_DIM,)),
           ('types', np.uint8, 'node_counts', ()), ('edges', np.int32, 'edge_counts', (2,)),
           ('lengths', np.float32, 'edge_counts', ()), ('candidate_nodes', np.int32, 'candidate_counts', ()),
           ('exploration', np.float32, 'candidate_counts', ()), ('exploitation', np.float32, 'candidate_counts', ()))
_COUNTS = {'node_counts': 'positions', 'edge_counts': 'edges', 'candidate_counts': 'candidate_nodes'}


def _pack(observations: list[Observation]) -> dict[str, np.ndarray]:
    """Each field of the observations concatenated, with the counts that split them again."""
    out = {counts: np.array([len(getattr(o, field)) for o in observations], np.int64)
           for counts, field in _COUNTS.items()}
    for name, dtype, _, row in _FIELDS:
        out[name] = np.concatenate([np.reshape(getattr(o, name), (-1, *row)) for o in observations]).astype(dtype)
    with_bev = [small_bev(o.bev) for o in observations if o.bev is not None]
    out['bev'] = np.stack(with_bev) if with_bev else np.zeros((0, BEV_CHANNELS, BEV_SIZE, BEV_SIZE), np.float16)
    out['has_bev'] = np.array([o.bev is not None for o in observations], bool)
    out['robot'] = np.array([o.robot_node for o in observations], np.int32)
    return out


def save_dataset(dataset: TransitionSet, path: Path) -> None:
    """Write ``dataset`` to one compressed npz file; each observation once, however many transitions share it."""
    path = Path(path)
    if not len(dataset):
        raise DatasetError(f"Refusing to write the empty dataset to '{path}'.")
    slots: dict[int, int] = {}
    observations: list[Observation] = []

    def slot(seen: Observation) -> int:
        if id(seen) not in slots:
            slots[id(seen)] = len(observations)
            observations.append(seen)
        return slots[id(seen)]
    states = np.array([slot(t.state) for t in dataset], np.int32)
    nexts = np.array([-1 if t.next_state is None else slot(t.next_state) for t in dataset], np.int32)
    episodes = {name: k for k, name in enumerate(dataset.episodes)}
    arrays = {'format_version': np.array(FORMAT_VERSION), 'graph_kind': np.array(dataset.graph_kind),
              'state': states, 'next_state': nexts, 'action': np.array([t.action for t in dataset], np.int32),
              'reward': np.array([t.reward for t in dataset], np.float64),
              'travel_cost': np.array([t.travel_cost for t in dataset], np.float64),
              'terminal': np.array([t.terminal for t in dataset], bool),
              'episode': np.array([episodes[t.episode] for t in dataset], np.int32),
              'step': np.array([t.step for t in dataset], np.int64), 'episodes': np.array(list(episodes), str),
              'sources': np.array([dataset.sources[e] for e in episodes], str),
              'dropped_episodes': np.array(list(dataset.dropped), str),
              'dropped_counts': np.array(list(dataset.dropped.values()), np.int64), **_pack(observations)}
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + '.partial')
    with open(partial, 'wb') as file:
        np.savez_compressed(file, **arrays)
    os.replace(partial, path)


def _check_layout(a: dict[str, np.ndarray]) -> None:
    """ValueError unless the arrays' lengths and indices fit together."""
    for name, _, counts, _ in (*_FIELDS, ('bev', None, 'has_bev', None)):
        if len(a[name]) != int(a[counts].sum()) or (a[counts] < 0).any():
            raise ValueError(f'the {name} do not fit the {counts}')
    graphs = len(a['robot'])
    per_transition = {len(a[k]) for k in ('state', 'next_state', 'action', 'reward', 'travel_cost', 'terminal',
                                          'episode', 'step')}
    if {len(a[k]) for k in (*_COUNTS, 'has_bev')} != {graphs} or len(per_transition) != 1:
        raise ValueError('the arrays of the graphs or of the transitions differ in length')
    inside = ((0 <= a['state']) & (a['state'] < graphs) & (-1 <= a['next_state']) & (a['next_state'] < graphs)
              & (0 <= a['episode']) & (a['episode'] < len(a['episodes'])))
    if not inside.all() or not ((0 <= a['action']) & (a['action'] < a['candidate_counts'][a['state']])).all():
        raise ValueError('a transition names a graph, an episode or a candidate that is not there')


def _unpack(a: dict[str, np.ndarray]) -> list[Observation]:
    parts = {name: np.split(a[name], np.cumsum(a[counts])[:-1]) for name, _, counts, _ in _FIELDS}
    bevs = iter(a['bev'])
    return [observation(**{name: part[k] for name, part in parts.items()}, robot_node=int(robot))._replace(
            bev=next(bevs) if has_bev else None) for k, (robot, has_bev) in enumerate(zip(a['robot'], a['has_bev']))]


def load_dataset(path: Path) -> TransitionSet:
    """The dataset ``save_dataset`` wrote; DatasetError for a missing, empty, corrupt or unknown file."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"The dataset file '{path}' does not exist.")
    if path.stat().st_size == 0:
        raise DatasetError(f"The dataset file '{path}' is empty.")
    try:
        with np.load(path, allow_pickle=False) as archive:
            a = {name: archive[name] for name in archive.files}
    except Exception as exc:  # zipfile, zlib and numpy each raise their own kind for a damaged file
        raise DatasetError(f"The dataset file '{path}' is truncated or corrupt: {exc}.") from None
    if 'format_version' not in a:
        raise DatasetError(f"'{path}' is no dataset file: it has no format version.")
    if int(a['format_version']) != FORMAT_VERSION:
        raise DatasetError(f"The dataset file '{path}' has format version {int(a['format_version'])}; "
                           f'this code reads version {FORMAT_VERSION}.')
    try:
        _check_layout(a)
        observations = _unpack(a)
        transitions = [Transition(observations[s], int(act), float(r), float(c), bool(done),
                                  None if n < 0 else observations[n], str(a['episodes'][e]), int(step))
                       for s, n, act, r, c, done, e, step in zip(a['state'], a['next_state'], a['action'],
                                                                 a['reward'], a['travel_cost'], a['terminal'],
                                                                 a['episode'], a['step'])]
        dropped = {str(e): int(n) for e, n in zip(a['dropped_episodes'], a['dropped_counts'], strict=True)}
        kind = str(a['graph_kind'])
        sources = {str(e): str(s) for e, s in zip(a['episodes'], a['sources'], strict=True)}
    except (KeyError, ValueError, IndexError) as exc:
        raise DatasetError(f"The dataset file '{path}' is corrupt: {exc}.") from None
    if not transitions:
        raise DatasetError(f"The dataset file '{path}' holds no transitions.")
    return TransitionSet(transitions, graph_kind=kind, dropped=dropped, sources=sources)
