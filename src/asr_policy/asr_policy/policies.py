"""Policies behind one interface: a decision graph in, the chosen candidate out.

- ``activegs``: ActiveGS's utility on our maps: U = 1000 x
  the share of pixels that see unexplored space + the mean of (1 - confidence) x depth
  / d_max; score = U / sum(U) - 0.5 x L / sum(L) over the reachable candidates, L the
  path length on the graph; the argmax, or a random reachable candidate when every
  utility is 0. No ground truth enters: the terms come from the mapping node's scoring.
  With ``path_term`` RATE the score is the utility per frame the trip spends instead,
  U / (1 + L / step): the robot takes a frame every ``step`` metres and one at the goal.
- ``fisherrf``: FisherRF's view selection in the same loop and candidate set: U the candidate's expected
  information gain about the Gaussian map's parameters (the mapping node's ``asr_mapping.fisher``,
  asked for with the skeleton's ``information_gain``), traded against the path as the expert's
  ``path_term`` does; space without Gaussians yet is worth nothing to it, as to FisherRF.
- ``nearest_frontier``: the reachable candidate that sees frontier voxels and is
  nearest along the graph (any nearest one when none sees a frontier).
- ``random``: a reachable candidate, uniformly.
- ``learned``: the paper's trained network (``learned.inference``), the argmax of its pointer
  over the reachable candidates; it runs a model file (by default the shipped full model) and refuses
  graphs of another kind than the one it was trained on (``check_graph_kind``).
"""

from __future__ import annotations

from enum import Enum

import numpy as np

from asr_common.errors import ConfigError
from asr_policy.choice import Choice, Observation, Policy, pick, reachable_lengths

EXPLORATION_WEIGHT = 1000.0
PATH_WEIGHT = 0.5


class PathTerm(Enum):
    """How the expert weighs a candidate's path length L against its utility U."""

    SUM = 'sum'  # ActiveGS: U / sum(U) - 0.5 x L / sum(L)
    RATE = 'rate'  # utility per frame spent: U / (1 + L / step)


class ActiveGsPolicy:
    """ActiveGS's next-best-view utility with its path-length trade-off (``path_term``).

    SUM is ActiveGS's. Its sum(L) grows with every far candidate, so with candidates across
    a large map a metre weighs less than among ActiveGS's local ones. RATE divides by the
    frames a trip takes (one every ``step`` metres, one at the goal), whatever the others'.
    """

    name = 'activegs'

    def __init__(self, *, path_term: PathTerm = PathTerm.SUM, step: float = 0.3) -> None:
        if step <= 0:
            raise ConfigError(f'The step must be positive metres, not {step}.')
        self.path_term, self.step = path_term, step

    def choose(self, observation: Observation, *, rng: np.random.Generator) -> Choice:
        lengths = reachable_lengths(observation)
        reachable = np.isfinite(lengths)
        scores = np.full(len(lengths), -np.inf)
        if not reachable.any():
            return Choice(-1, -1, float('nan'), scores)
        utility = self.utility(observation)
        if not (utility[reachable] > 0).any():
            scores[reachable] = 0.0
            scores[rng.choice(np.flatnonzero(reachable))] = 1.0
            return pick(observation, scores, lengths)
        if self.path_term is PathTerm.RATE:
            per_frame = utility[reachable] / (1.0 + lengths[reachable] / self.step)
            scores[reachable] = per_frame / per_frame.sum()
        else:
            total_u, total_l = utility[reachable].sum(), lengths[reachable].sum()
            scores[reachable] = utility[reachable] / total_u - PATH_WEIGHT * lengths[reachable] / max(total_l, 1e-9)
        return pick(observation, scores, lengths)

    def utility(self, observation: Observation) -> np.ndarray:
        """ActiveGS's utility U of each candidate."""
        return EXPLORATION_WEIGHT * np.asarray(observation.exploration) + np.asarray(observation.exploitation)


class FisherRfPolicy(ActiveGsPolicy):
    """FisherRF's expected information gain as the utility, with the expert's path-length trade-off."""

    name = 'fisherrf'
    needs_information_gain = True

    def utility(self, observation: Observation) -> np.ndarray:
        gain = observation.information_gain
        return np.zeros(len(observation.candidate_nodes)) if gain is None else np.asarray(gain, float)


class NearestFrontierPolicy:
    """The classic frontier baseline, on the same graph."""

    name = 'nearest_frontier'

    def choose(self, observation: Observation, *, rng: np.random.Generator) -> Choice:
        lengths = reachable_lengths(observation)
        sees = np.asarray(observation.visible_frontiers) > 0
        pool = np.isfinite(lengths) & sees if (np.isfinite(lengths) & sees).any() else np.isfinite(lengths)
        scores = np.where(pool, -lengths, -np.inf)
        return pick(observation, scores, lengths)


class RandomPolicy:
    name = 'random'

    def choose(self, observation: Observation, *, rng: np.random.Generator) -> Choice:
        lengths = reachable_lengths(observation)
        scores = np.where(np.isfinite(lengths), rng.uniform(size=len(lengths)), -np.inf)
        return pick(observation, scores, lengths)


class WithExplorationNoise:
    """Another policy that, with probability ``epsilon``, takes a uniformly random reachable candidate instead.

    For data collection: the expert's trajectories then also cover actions it would not take.
    """

    def __init__(self, policy: Policy, epsilon: float) -> None:
        self.inner, self.epsilon = policy, epsilon
        self.name = policy.name
        self.graph_kind: str | None = getattr(policy, 'graph_kind', None)
        self.source: str = getattr(policy, 'source', policy.name)
        self.needs_information_gain: bool = getattr(policy, 'needs_information_gain', False)

    def choose(self, observation: Observation, *, rng: np.random.Generator) -> Choice:
        choice = self.inner.choose(observation, rng=rng)
        if choice.candidate < 0 or rng.uniform() >= self.epsilon:
            return choice
        return RandomPolicy().choose(observation, rng=rng)


class PolicyName(Enum):
    """The policies that need nothing but the graph (the learned one, LEARNED, a model file too)."""

    ACTIVEGS = 'activegs'
    FISHERRF = 'fisherrf'
    NEAREST_FRONTIER = 'nearest_frontier'
    RANDOM = 'random'


LEARNED = 'learned'
POLICY_NAMES = (*(p.value for p in PolicyName), LEARNED)


class GraphKindError(ConfigError):
    """A learned policy was given graphs of another kind than those it was trained on."""


def make_policy(name: str, *, epsilon: float = 0.0, checkpoint: str = '', device: str = 'cpu',
                path_term: str = PathTerm.SUM.value, step: float = 0.3) -> Policy:
    """The policy of that name, with exploration noise ``epsilon`` if positive; ConfigError names the choices.

    ``path_term`` (sum or rate) and ``step`` (metres per frame on the way): the expert's, and fisherrf's.
    ``learned`` loads its network from the model file ``checkpoint`` onto ``device`` (cpu, cuda or auto) now,
    so that a missing or unusable file is refused where the policy is made (ConfigError, CheckpointError).
    """
    if not 0.0 <= epsilon <= 1.0:
        raise ConfigError(f'The exploration noise must lie in [0, 1], not {epsilon}.')
    if name not in POLICY_NAMES:
        raise ConfigError(f"Unknown policy '{name}'; choose one of {', '.join(POLICY_NAMES)}.")
    if name == LEARNED:
        from asr_policy.learned.inference import LearnedPolicy  # noqa: PLC0415 - torch only for this policy

        policy: Policy = LearnedPolicy.load(checkpoint, device=device)
    elif name in (PolicyName.ACTIVEGS.value, PolicyName.FISHERRF.value):
        if path_term not in {t.value for t in PathTerm}:
            raise ConfigError(f"Unknown path term '{path_term}'; choose one of {', '.join(t.value for t in PathTerm)}.")
        kind = ActiveGsPolicy if name == PolicyName.ACTIVEGS.value else FisherRfPolicy
        policy = kind(path_term=PathTerm(path_term), step=step)
    else:
        others = {PolicyName.NEAREST_FRONTIER: NearestFrontierPolicy, PolicyName.RANDOM: RandomPolicy}
        policy = others[PolicyName(name)]()
    return WithExplorationNoise(policy, epsilon) if epsilon > 0 else policy


def check_graph_kind(policy: Policy, kind: str) -> None:
    """GraphKindError when ``policy`` was trained on graphs of another kind than ``kind`` (others take any)."""
    trained = getattr(policy, 'graph_kind', None)
    if trained is None or not kind or kind == trained:
        return
    source = getattr(policy, 'source', policy.name)
    raise GraphKindError(f"The model '{source}' was trained on {trained} graphs, but the skeleton makes {kind} "
                         f"graphs; set skeleton:graph_kind:={trained} (and the policy node's graph_kind) or give a "
                         f'model trained on {kind} graphs.')


def check_information_gain(policy: Policy, *, carried: bool) -> None:
    """GraphKindError when ``policy`` scores by FisherRF's information gain and the graphs do not carry it."""
    if carried or not getattr(policy, 'needs_information_gain', False):
        return
    raise GraphKindError(f"The {policy.name} policy scores candidates by FisherRF's information gain, but the "
                         "skeleton's graphs carry none; set skeleton:information_gain:=true.")
