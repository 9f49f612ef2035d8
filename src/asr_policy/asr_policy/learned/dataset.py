"""The offline-RL dataset: (s, a, r, s', done) transitions from recorded episode bags, kept in one file.

Pairing goes by step id, never by message order: the DecisionRecord of step s takes the graph (and BEV) of step s
as its state, the graph with the next larger step id as its next state. BEVs are kept at the network's input size
(``batch.BEV_SIZE``, area-averaged) in float16, in memory as on disk: at the published 128 x 128 in float32, 500
episodes of about 35 decisions would take some 11 GB.
"""

from __future__ import annotations

import bisect
import os
from collections.abc import Iterator, Mapping, Sequence
from functools import cached_property
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch
from rosbags.highlevel import AnyReader
from tqdm import tqdm

from asr_common.errors import DataFileError
from asr_common.graph_layout import FEATURE_DIM
from asr_policy.decision import bev_array, graph_observation
from asr_policy.learned.batch import BEV_CHANNELS, BEV_SIZE, GraphBatch, bev_tensor, collate
from asr_policy.observation import observation
from asr_policy.policies import Observation

FORMAT_VERSION = 1
GRAPH_KINDS = ('skeleton3d', 'voronoi2d')
TOPICS = ('/graph', '/bev', '/decision_record')
# The saved observation fields: (name, dtype on disk, the counts that split them per graph, row shape).
_FIELDS = (('positions', np.float64, 'node_counts', (3,)), ('features', np.float32, 'node_counts', (FEATURE_DIM,)),
           ('types', np.uint8, 'node_counts', ()), ('edges', np.int32, 'edge_counts', (2,)),
           ('lengths', np.float32, 'edge_counts', ()), ('candidate_nodes', np.int32, 'candidate_counts', ()),
           ('exploration', np.float32, 'candidate_counts', ()), ('exploitation', np.float32, 'candidate_counts', ()))
_COUNTS = {'node_counts': 'positions', 'edge_counts': 'edges', 'candidate_counts': 'candidate_nodes'}
DROP_REASONS = 'last decisions without a next graph, where the frame budget cut the episode, or without a candidate'


class DatasetError(DataFileError):
    """An episode bag or a dataset file that cannot give transitions; one sentence naming it."""


class Transition(NamedTuple):
    """One decision of an episode with its outcome."""

    state: Observation  # graph + BEV of step ``step`` (bev None when the bag had none for that step)
    action: int  # chosen candidate index in state's candidates
    reward: float  # DecisionRecord.reward as recorded (eq. 1: -lambda travel + R_f at completion)
    travel_cost: float
    terminal: bool
    next_state: Observation | None  # graph of the next step; None when terminal
    episode: str
    step: int


class DatasetStats(NamedTuple):
    episodes: int
    transitions: int
    terminal_episodes: int
    returns: np.ndarray  # per episode, sum of the kept transitions' rewards
    path_lengths: np.ndarray  # per episode, sum of the kept transitions' travel_cost
    graph_kind: str  # "skeleton3d" or "voronoi2d"
    dropped: int  # decisions left out (see DROP_REASONS)


class TransitionBatch(NamedTuple):
    states: GraphBatch
    actions: torch.Tensor  # (B,) int64
    rewards: torch.Tensor  # (B,) float32, divided by the reward scale
    next_states: GraphBatch  # the state itself as a placeholder for a terminal transition
    dones: torch.Tensor  # (B,) float32, 1 for a terminal transition


class TransitionSet:
    """Transitions of whole episodes that share one graph kind; ``dropped``: decisions left out per episode."""

    def __init__(self, transitions: Sequence[Transition], *, graph_kind: str,
                 dropped: Mapping[str, int] | None = None) -> None:
        if graph_kind not in GRAPH_KINDS:
            raise DatasetError(f"Unknown graph kind '{graph_kind}'; a dataset holds one of {', '.join(GRAPH_KINDS)}.")
        self._transitions = tuple(transitions)
        self.graph_kind = graph_kind
        self.dropped = dict(dropped or {})

    def __len__(self) -> int:
        return len(self._transitions)

    def __getitem__(self, index: int) -> Transition:
        return self._transitions[index]

    def __iter__(self) -> Iterator[Transition]:
        return iter(self._transitions)

    @cached_property
    def episodes(self) -> list[str]:
        """The episodes' names in the order of their first transition."""
        return list(dict.fromkeys(t.episode for t in self._transitions))

    @cached_property
    def stats(self) -> DatasetStats:
        index = {name: k for k, name in enumerate(self.episodes)}
        returns, paths = np.zeros(len(index)), np.zeros(len(index))
        terminal = np.zeros(len(index), bool)
        for t in self._transitions:
            k = index[t.episode]
            returns[k] += t.reward
            paths[k] += t.travel_cost
            terminal[k] |= t.terminal
        return DatasetStats(len(index), len(self), int(terminal.sum()), returns, paths, self.graph_kind,
                            sum(self.dropped.values()))

    def sample(self, batch_size: int, *, rng: np.random.Generator, reward_scale: float = 100.0,
               device: torch.device | str = 'cpu') -> TransitionBatch:
        """``batch_size`` transitions drawn uniformly with replacement, rewards divided by ``reward_scale``."""
        if not len(self) or batch_size < 1 or not reward_scale > 0:
            raise ValueError(f'Cannot sample {batch_size} of {len(self)} transitions with reward scale {reward_scale}: '
                             'the batch size must be at least 1, the set not empty and the scale positive.')
        chosen = [self._transitions[k] for k in rng.integers(len(self), size=batch_size)]
        states = collate([t.state for t in chosen], device=device)
        nexts = collate([t.state if t.next_state is None else t.next_state for t in chosen], device=device)
        actions = torch.tensor([t.action for t in chosen], dtype=torch.int64, device=device)
        rewards = torch.tensor([t.reward / reward_scale for t in chosen], dtype=torch.float32, device=device)
        dones = torch.tensor([float(t.terminal) for t in chosen], dtype=torch.float32, device=device)
        return TransitionBatch(states, actions, rewards, nexts, dones)

    def split(self, *, validation: float, rng: np.random.Generator) -> tuple[TransitionSet, TransitionSet]:
        """(training, validation) sets of whole episodes, about ``validation`` of the episodes in the second."""
        if not 0.0 <= validation < 1.0:
            raise ValueError(f'The validation share must lie in [0, 1), not {validation}.')
        names = self.episodes
        count = round(validation * len(names))
        if validation > 0:
            if len(names) < 2:
                raise ValueError(f'Cannot split {len(names)} episode(s) into training and validation episodes.')
            count = min(max(count, 1), len(names) - 1)
        held = {names[k] for k in rng.permutation(len(names))[:count]}
        parts = []
        for side in (False, True):
            part = [t for t in self._transitions if (t.episode in held) is side]
            drops = {e: n for e, n in self.dropped.items() if (e in held) is side}
            parts.append(TransitionSet(part, graph_kind=self.graph_kind, dropped=drops))
        return parts[0], parts[1]


class _BagContent(NamedTuple):
    transitions: list[Transition]
    graph_kind: str
    dropped: int


def _read_messages(bag: Path) -> dict[str, list]:
    topics: dict[str, list] = {name: [] for name in TOPICS}
    try:
        with AnyReader([Path(bag)]) as reader:
            wanted = [c for c in reader.connections if c.topic in TOPICS]
            for connection, _, raw in reader.messages(connections=wanted):
                topics[connection.topic].append(reader.deserialize(raw, connection.msgtype))
    except Exception as exc:  # rosbags raises many kinds for a bad bag; the user needs one sentence
        raise DatasetError(f"Cannot read the episode bag '{bag}': {exc}") from None
    return topics


def _by_step(messages: list, what: str, bag: Path) -> dict[int, object]:
    out: dict[int, object] = {}
    for message in messages:
        if int(message.step_id) in out:
            raise DatasetError(f"The episode bag '{bag}' holds two {what} of step {message.step_id}.")
        out[int(message.step_id)] = message
    return out


def _graphs(graphs: list, bag: Path) -> tuple[dict[int, object], str]:
    """The graphs by step id (increasing in the bag's order) and their one graph kind."""
    steps = [int(g.step_id) for g in graphs]
    for before, after in zip(steps, steps[1:]):
        if after <= before:
            raise DatasetError(f"The step ids of the graphs in '{bag}' do not increase: {after} follows {before}.")
    kinds = sorted({g.graph_kind for g in graphs})
    if len(kinds) != 1 or kinds[0] not in GRAPH_KINDS:
        raise DatasetError(f"The graphs in '{bag}' are of kind(s) {kinds}, not of one of {', '.join(GRAPH_KINDS)}.")
    return dict(zip(steps, graphs)), kinds[0]


def small_bev(bev: np.ndarray) -> np.ndarray:
    """(BEV_CHANNELS, BEV_SIZE, BEV_SIZE) float16: the BEV as the dataset keeps it."""
    return bev_tensor(bev).numpy().astype(np.float16)


def _observation(graph: object, bev: object | None, bag: Path) -> Observation:
    try:
        if bev is not None and len(bev.channels) != BEV_CHANNELS:
            raise ValueError(f'the BEV has {len(bev.channels)} channels, not {BEV_CHANNELS}')
        image = None if bev is None else small_bev(bev_array(bev).copy())  # the message's buffer is read-only
        seen = graph_observation(graph, None)
        if seen.types is None or len(seen.types) != len(seen.positions):
            raise ValueError('the node types do not match the nodes')
    except ValueError as exc:
        raise DatasetError(f"The graph or BEV of step {graph.step_id} in '{bag}' is malformed: {exc}.") from None
    return seen._replace(bev=image)


def _read_bag(bag: Path, *, episode: str) -> _BagContent:
    topics = _read_messages(bag)
    for topic in ('/graph', '/decision_record'):
        if not topics[topic]:
            raise DatasetError(f"The episode bag '{bag}' has no {topic} messages, so it holds no decisions.")
    graphs, kind = _graphs(topics['/graph'], bag)
    bevs = _by_step(topics['/bev'], 'BEV images', bag)
    records = _by_step(topics['/decision_record'], 'decision records', bag)
    steps = sorted(graphs)
    seen: dict[int, Observation] = {}

    def state(step: int) -> Observation:
        if step not in seen:
            seen[step] = _observation(graphs[step], bevs.get(step), bag)
        return seen[step]
    transitions, dropped = [], 0
    for step in sorted(records):
        record = records[step]
        if step not in graphs:
            raise DatasetError(f"The decision record of step {step} in '{bag}' has no graph of that step.")
        action, later = int(record.chosen_candidate), bisect.bisect_right(steps, step)
        if action >= len(state(step).candidate_nodes):
            raise DatasetError(f"The decision record of step {step} in '{bag}' chose candidate {action} of "
                               f'{len(state(step).candidate_nodes)}.')
        terminal = bool(record.terminal)
        if action < 0 or (not terminal and later == len(steps)):
            dropped += 1
            continue
        following = None if terminal else state(steps[later])
        transitions.append(Transition(state(step), action, float(record.reward), float(record.travel_cost), terminal,
                                      following, episode, step))
    return _BagContent(transitions, kind, dropped)


def transitions_from_bag(path: Path) -> list[Transition]:
    """The transitions of one episode bag, its folder's name as their episode; DatasetError naming the bag."""
    return _read_bag(Path(path), episode=Path(path).name).transitions


def find_bags(paths: Sequence[Path]) -> list[Path]:
    """The bags ``paths`` name: each a bag folder (with metadata.yaml) or a folder of bag folders."""
    if not paths:
        raise DatasetError('No episode bags given: name at least one bag folder or folder of bags.')
    bags: list[Path] = []
    for path in map(Path, paths):
        if (path / 'metadata.yaml').is_file():
            bags.append(path)
        elif path.is_dir():
            inside = sorted(p for p in path.iterdir() if (p / 'metadata.yaml').is_file())
            if not inside:
                raise DatasetError(f"'{path}' is no bag folder and holds none: no metadata.yaml in it or its folders.")
            bags += inside
        else:
            why = 'does not exist' if not path.exists() else 'is not a bag folder (a folder with metadata.yaml)'
            raise DatasetError(f"'{path}' {why}.")
    resolved = [b.resolve() for b in bags]
    twice = next((b for k, b in enumerate(bags) if resolved[k] in resolved[:k]), None)
    if twice is not None:
        raise DatasetError(f"The bag '{twice}' is named twice.")
    return bags


def build_dataset(paths: Sequence[Path], *, progress: bool = True) -> TransitionSet:
    """The transitions of every bag ``paths`` name (folders of bags expand to the bags inside)."""
    bags = find_bags(paths)
    names = [b.name for b in bags]
    transitions: list[Transition] = []
    dropped: dict[str, int] = {}
    kind = None
    for bag in tqdm(bags, desc='bags', unit='bag', disable=not progress):
        episode = bag.name if names.count(bag.name) == 1 else str(bag)
        content = _read_bag(bag, episode=episode)
        if kind is not None and content.graph_kind != kind:
            raise DatasetError(f"The episode bag '{bag}' holds {content.graph_kind} graphs where the bags before it "
                               f'hold {kind} ones; a dataset takes one graph kind.')
        kind = content.graph_kind
        transitions += content.transitions
        dropped[episode] = content.dropped
    if not transitions:
        raise DatasetError(f"The {len(bags)} bag(s) from '{bags[0]}' on hold no complete transition.")
    return TransitionSet(transitions, graph_kind=kind, dropped=dropped)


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
    except (KeyError, ValueError, IndexError) as exc:
        raise DatasetError(f"The dataset file '{path}' is corrupt: {exc}.") from None
    if not transitions:
        raise DatasetError(f"The dataset file '{path}' holds no transitions.")
    return TransitionSet(transitions, graph_kind=kind, dropped=dropped)


def format_stats(stats: DatasetStats) -> str:
    """A few lines on the dataset: its size, returns, path lengths, completed episodes and what was left out."""
    def spread(values: np.ndarray) -> str:
        return f'mean {values.mean():.2f}, min {values.min():.2f}, max {values.max():.2f}' if len(values) else 'none'
    share = 100.0 * stats.terminal_episodes / stats.episodes if stats.episodes else 0.0
    lines = [f'{stats.transitions} transitions from {stats.episodes} episode(s) of {stats.graph_kind} graphs; '
             f'{stats.terminal_episodes} of them end complete ({share:.0f} %)',
             f'return per episode (eq. 1): {spread(stats.returns)}',
             f'path length per episode: {spread(stats.path_lengths)} m',
             f'decisions left out: {stats.dropped}' + (f' ({DROP_REASONS})' if stats.dropped else '')]
    return '\n'.join(lines)
