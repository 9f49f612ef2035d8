"""The offline-RL dataset: (s, a, r, s', done) transitions from recorded episode bags (the file: ``dataset_file``).

Pairing goes by step id, never by message order: the DecisionRecord of step s takes the graph (and BEV) of step s
as its state, the graph with the next larger step id as its next state. BEVs are kept at the network's input size
(``batch.BEV_SIZE``, area-averaged) in float16, in memory as on disk: at the published 128 x 128 in float32, 500
episodes of about 35 decisions would take some 11 GB. Each episode keeps its source, ``scene:seed`` from the
bag's episode status, so that a model can say which scenes it was trained on (and a test that none was a test scene).
"""

from __future__ import annotations

import bisect
from collections.abc import Iterator, Mapping, Sequence
from functools import cached_property
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch
from rosbags.highlevel import AnyReader
from tqdm import tqdm

from asr_common.errors import DataFileError
from asr_policy.choice import Observation
from asr_policy.decision import bev_array, graph_observation
from asr_policy.learned.batch import BEV_CHANNELS, GraphBatch, bev_tensor, collate

GRAPH_KINDS = ('skeleton3d', 'voronoi2d')
TOPICS = ('/graph', '/bev', '/decision_record')
STATUS_TOPIC = '/episode_status'  # its scene and seed name the episode's source
UNKNOWN_SOURCE = ''  # a bag without episode status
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
    sources: tuple[str, ...]  # the distinct scene:seed of the episodes, sorted


class TransitionBatch(NamedTuple):
    states: GraphBatch
    actions: torch.Tensor  # (B,) int64
    rewards: torch.Tensor  # (B,) float32, divided by the reward scale
    next_states: GraphBatch  # the state itself as a placeholder for a terminal transition
    dones: torch.Tensor  # (B,) float32, 1 for a terminal transition


class TransitionSet:
    """Transitions of whole episodes that share one graph kind.

    ``dropped``: decisions left out per episode; ``sources``: each episode's ``scene:seed``.
    """

    def __init__(self, transitions: Sequence[Transition], *, graph_kind: str,
                 dropped: Mapping[str, int] | None = None, sources: Mapping[str, str] | None = None) -> None:
        if graph_kind not in GRAPH_KINDS:
            raise DatasetError(f"Unknown graph kind '{graph_kind}'; a dataset holds one of {', '.join(GRAPH_KINDS)}.")
        self._transitions = tuple(transitions)
        self.graph_kind = graph_kind
        self.dropped = dict(dropped or {})
        self.sources = {episode: (sources or {}).get(episode, UNKNOWN_SOURCE) for episode in self.episodes}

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
                            sum(self.dropped.values()), tuple(sorted(set(self.sources.values()))))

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
            parts.append(TransitionSet(part, graph_kind=self.graph_kind, dropped=drops, sources=self.sources))
        return parts[0], parts[1]


class _BagContent(NamedTuple):
    transitions: list[Transition]
    graph_kind: str
    dropped: int
    source: str  # scene:seed


def _read_messages(bag: Path) -> dict[str, list]:
    topics: dict[str, list] = {name: [] for name in (*TOPICS, STATUS_TOPIC)}
    try:
        with AnyReader([Path(bag)]) as reader:
            wanted = [c for c in reader.connections if c.topic in topics]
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
    statuses = topics[STATUS_TOPIC]
    source = f'{statuses[0].scene}:{statuses[0].seed}' if statuses else UNKNOWN_SOURCE
    return _BagContent(transitions, kind, dropped, source)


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
    sources: dict[str, str] = {}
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
        sources[episode] = content.source
    if not transitions:
        raise DatasetError(f"The {len(bags)} bag(s) from '{bags[0]}' on hold no complete transition.")
    return TransitionSet(transitions, graph_kind=kind, dropped=dropped, sources=sources)


def format_stats(stats: DatasetStats) -> str:
    """A few lines on the dataset: its size, returns, path lengths, completed episodes and what was left out."""
    def spread(values: np.ndarray) -> str:
        return f'mean {values.mean():.2f}, min {values.min():.2f}, max {values.max():.2f}' if len(values) else 'none'
    share = 100.0 * stats.terminal_episodes / stats.episodes if stats.episodes else 0.0
    lines = [f'{stats.transitions} transitions from {stats.episodes} episode(s) of {stats.graph_kind} graphs; '
             f'{stats.terminal_episodes} of them end complete ({share:.0f} %)',
             f'return per episode (eq. 1): {spread(stats.returns)}',
             f'path length per episode: {spread(stats.path_lengths)} m',
             f'decisions left out: {stats.dropped}' + (f' ({DROP_REASONS})' if stats.dropped else ''),
             f'scenes: {describe_sources(stats.sources)}']
    return '\n'.join(lines)


def describe_sources(sources: Sequence[str]) -> str:
    """e.g. 'two_room seeds 0-7, 12; unknown 1' for the distinct scene:seed sources."""
    seeds: dict[str, list[int]] = {}
    unknown = 0
    for source in sources:
        scene, _, seed = source.rpartition(':')
        if scene and seed.isdigit():
            seeds.setdefault(scene, []).append(int(seed))
        else:
            unknown += 1
    parts = [f'{scene} seeds {_ranges(sorted(values))}' for scene, values in seeds.items()]
    return '; '.join(parts + ([f'unknown {unknown}'] if unknown else [])) or 'none'


def _ranges(values: list[int]) -> str:
    runs: list[list[int]] = []
    for value in values:
        if runs and value == runs[-1][1] + 1:
            runs[-1][1] = value
        else:
            runs.append([value, value])
    return ', '.join(f'{a}-{b}' if b > a else str(a) for a, b in runs)
